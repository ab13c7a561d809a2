"""CPPN genomes: small expression trees that paint one convolution kernel each.

A CPPN maps the centre (x, y) of a kernel pixel on [-1, 1]^2 to a value in [-1, 1]. Its
four inputs are x, y, r = sqrt(x^2 + y^2) and theta = atan2(y, x) (radians), each passed
through the CPPN's own scale and shift (input_j = scale_j * coordinate_j + shift_j). A leaf
selects one input; a hidden node takes two weighted children, w1 * a + w2 * b, and applies
sin, cos, gaussian exp(-z^2) or tanh. The root is always a hidden node, so the output lies
in [-1, 1].

Trees are immutable nested tuples, so genomes hash (the painter caches by genome) and
share unchanged subtrees: a leaf is an int (the input index), a hidden node is the tuple
(op index, w1, w2, left, right).
"""

from __future__ import annotations

import dataclasses
from typing import Union

import numpy as np

from mjthread import validate

INPUTS = ("x", "y", "r", "theta")
"""Names of the CPPN inputs, in index order."""
OPS = ("sin", "cos", "gauss", "tanh")
"""Names of the hidden-node functions, in index order."""

Tree = Union[int, tuple]


MAX_DEPTH, MAX_HIDDEN, MAX_RANGE = 16, 1024, 1e6
"""Limits of CPPNConfig's depth, hidden nodes and ranges (beyond them no tree paints in time)."""


@dataclasses.dataclass(frozen=True)
class CPPNConfig:
    """How random CPPNs are drawn and mutated."""

    grow: float = 0.5
    """Probability that a child of a new hidden node is itself hidden (until max_depth)."""
    max_depth: int = 3
    """Deepest hidden node of a random tree (the root has depth 1)."""
    weight_range: float = 2.0
    """Connection weights are drawn uniformly from [-weight_range, weight_range]."""
    scale_range: float = 2.0
    """Input scales are drawn uniformly from [-scale_range, scale_range]."""
    shift_range: float = 1.0
    """Input shifts are drawn uniformly from [-shift_range, shift_range]."""
    value_sigma: float = 0.5
    """Standard deviation of the scale-or-shift mutation (added to the old value)."""
    max_hidden: int = 32
    """Insertion stops applying once a tree has this many hidden nodes."""
    perturb_weights: bool = False
    """Enable a sixth modify operator that perturbs one connection weight (not in the paper)."""
    weight_sigma: float = 0.5
    """Standard deviation of that weight perturbation."""

    def __post_init__(self):
        validate.number(self.grow, "grow", 0.0, 1.0, open_high=True)
        validate.integer(self.max_depth, "max_depth", 1, MAX_DEPTH)
        validate.integer(self.max_hidden, "max_hidden", 1, MAX_HIDDEN)
        for name in ("weight_range", "scale_range", "shift_range", "value_sigma", "weight_sigma"):
            validate.number(getattr(self, name), name, 0.0, MAX_RANGE)
        validate.boolean(self.perturb_weights, "perturb_weights")


@dataclasses.dataclass(frozen=True)
class CPPN:
    """One genome: an expression tree plus a scale and a shift per input."""

    tree: Tree
    """Nested tuples: int leaf (input index) or (op, w1, w2, left, right)."""
    scale: tuple[float, float, float, float]
    """Scale of each input (x, y, r, theta)."""
    shift: tuple[float, float, float, float]
    """Shift of each input."""

    def __post_init__(self):
        if not (isinstance(self.tree, tuple) and len(self.tree) == 5):
            raise ValueError(f"tree must be a hidden node (op, w1, w2, left, right), got {type(self.tree).__name__}")
        for name in ("scale", "shift"):
            object.__setattr__(self, name, _floats(getattr(self, name), 4, name))

    @property
    def hidden_count(self) -> int:
        """Number of hidden nodes."""
        return _count_hidden(self.tree)

    def to_dict(self) -> dict:
        """A JSON-ready description (resolution-free; floats round-trip exactly)."""
        return {"tree": _tree_to_dict(self.tree), "scale": list(self.scale), "shift": list(self.shift)}

    @classmethod
    def from_dict(cls, data, where: str = "cppn") -> "CPPN":
        """Inverse of `to_dict`; a malformed description raises ValueError naming `where`."""
        validate.keys(data, where, ("tree", "scale", "shift"))
        try:
            tree = _tree_from_dict(data["tree"], f"{where}.tree")
        except RecursionError:
            raise ValueError(f"{where}.tree: nested too deep (a genome has at most {MAX_HIDDEN} hidden nodes)") from None
        if isinstance(tree, int):
            raise ValueError(f"{where}.tree: the root must be a hidden node")
        return cls(tree, _floats(data["scale"], 4, f"{where}.scale"), _floats(data["shift"], 4, f"{where}.shift"))


def random_cppn(rng: np.random.Generator, config: CPPNConfig = CPPNConfig()) -> CPPN:
    """A random genome: a hidden root whose subtrees grow with probability `grow` per child."""
    tree = _random_hidden(rng, config, depth=1)
    scale = tuple(float(v) for v in rng.uniform(-config.scale_range, config.scale_range, 4))
    shift = tuple(float(v) for v in rng.uniform(-config.shift_range, config.shift_range, 4))
    return CPPN(tree, scale, shift)


def modify(cppn: CPPN, rng: np.random.Generator, config: CPPNConfig = CPPNConfig()) -> CPPN:
    """Apply one of the paper's modify operators, chosen uniformly among those that apply.

    Operators: change a leaf's input; change a hidden node's function; insert a hidden
    node above a random node (the old node becomes one child, a new random leaf the
    other); remove a hidden node (replaced by one of its children; the root stays
    hidden); change one scale or shift value. The result is always a valid genome.
    """
    operators = [_change_input, _change_op, _change_value]
    if cppn.hidden_count < config.max_hidden:
        operators.append(_insert_node)
    if _removable(cppn.tree):
        operators.append(_remove_node)
    if config.perturb_weights:
        operators.append(_perturb_weight)
    return operators[rng.integers(len(operators))](cppn, rng, config)


def _random_hidden(rng, config, depth) -> tuple:
    children = []
    for _ in range(2):
        if depth < config.max_depth and rng.random() < config.grow:
            children.append(_random_hidden(rng, config, depth + 1))
        else:
            children.append(int(rng.integers(len(INPUTS))))
    w1, w2 = (float(w) for w in rng.uniform(-config.weight_range, config.weight_range, 2))
    return (int(rng.integers(len(OPS))), w1, w2, children[0], children[1])


def _paths(tree: Tree, path=()):
    """Pre-order (path, subtree) pairs; a path is the sequence of child slots (0 or 1)."""
    yield path, tree
    if not isinstance(tree, int):
        yield from _paths(tree[3], path + (0,))
        yield from _paths(tree[4], path + (1,))


def _replace(tree: Tree, path: tuple, new: Tree) -> Tree:
    if not path:
        return new
    op, w1, w2, left, right = tree
    if path[0] == 0:
        return (op, w1, w2, _replace(left, path[1:], new), right)
    return (op, w1, w2, left, _replace(right, path[1:], new))


def _pick(rng, items):
    return items[rng.integers(len(items))]


def _change_input(cppn, rng, config):
    path, leaf = _pick(rng, [(p, t) for p, t in _paths(cppn.tree) if isinstance(t, int)])
    new = int((leaf + 1 + rng.integers(len(INPUTS) - 1)) % len(INPUTS))
    return dataclasses.replace(cppn, tree=_replace(cppn.tree, path, new))


def _change_op(cppn, rng, config):
    path, node = _pick(rng, [(p, t) for p, t in _paths(cppn.tree) if not isinstance(t, int)])
    op = int((node[0] + 1 + rng.integers(len(OPS) - 1)) % len(OPS))
    return dataclasses.replace(cppn, tree=_replace(cppn.tree, path, (op,) + node[1:]))


def _insert_node(cppn, rng, config):
    path, old = _pick(rng, list(_paths(cppn.tree)))
    leaf = int(rng.integers(len(INPUTS)))
    w1, w2 = (float(w) for w in rng.uniform(-config.weight_range, config.weight_range, 2))
    op = int(rng.integers(len(OPS)))
    node = (op, w1, w2, old, leaf) if rng.random() < 0.5 else (op, w1, w2, leaf, old)
    return dataclasses.replace(cppn, tree=_replace(cppn.tree, path, node))


def _removable(tree: Tree) -> list:
    """(path, replacement) pairs that keep the root hidden."""
    options = []
    for path, node in _paths(tree):
        if isinstance(node, int):
            continue
        for child in (node[3], node[4]):
            if path or not isinstance(child, int):
                options.append((path, child))
    return options


def _remove_node(cppn, rng, config):
    path, child = _pick(rng, _removable(cppn.tree))
    return dataclasses.replace(cppn, tree=_replace(cppn.tree, path, child))


def _change_value(cppn, rng, config):
    which, j = int(rng.integers(2)), int(rng.integers(4))
    values = list(cppn.scale if which == 0 else cppn.shift)
    values[j] = float(values[j] + rng.normal(0.0, config.value_sigma))
    return dataclasses.replace(cppn, **{("scale" if which == 0 else "shift"): tuple(values)})


def _perturb_weight(cppn, rng, config):
    path, node = _pick(rng, [(p, t) for p, t in _paths(cppn.tree) if not isinstance(t, int)])
    k = 1 + int(rng.integers(2))
    new = list(node)
    new[k] = float(new[k] + rng.normal(0.0, config.weight_sigma))
    return dataclasses.replace(cppn, tree=_replace(cppn.tree, path, tuple(new)))


def _count_hidden(tree: Tree) -> int:
    return 0 if isinstance(tree, int) else 1 + _count_hidden(tree[3]) + _count_hidden(tree[4])


def _tree_to_dict(tree: Tree):
    if isinstance(tree, int):
        return {"input": INPUTS[tree]}
    op, w1, w2, left, right = tree
    return {"op": OPS[op], "weights": [w1, w2], "children": [_tree_to_dict(left), _tree_to_dict(right)]}


def _tree_from_dict(data, where: str) -> Tree:
    if isinstance(data, dict) and set(data) == {"input"}:
        return INPUTS.index(validate.choice(data["input"], f"{where}: input", INPUTS))
    if not isinstance(data, dict) or set(data) != {"op", "weights", "children"}:
        raise ValueError(f"{where}: expected {{'input': ...}} or {{'op', 'weights', 'children'}}")
    validate.choice(data["op"], f"{where}: op", OPS)
    weights, children = data["weights"], data["children"]
    if not isinstance(children, list) or len(children) != 2:
        raise ValueError(f"{where}.children: expected a list of two nodes")
    w1, w2 = _floats(weights, 2, f"{where}.weights")
    return (OPS.index(data["op"]), w1, w2, _tree_from_dict(children[0], f"{where}.children[0]"),
            _tree_from_dict(children[1], f"{where}.children[1]"))


def _floats(values, count: int, where: str) -> tuple:
    if not isinstance(values, (list, tuple)) or len(values) != count:
        raise ValueError(f"{where}: expected a list of {count} numbers")
    return tuple(validate.number(v, where) for v in values)
