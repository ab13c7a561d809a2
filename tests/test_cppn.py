import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evolve.cppn import CPPN, INPUTS, OPS, CPPNConfig, _paths, _removable, _replace, modify, random_cppn

seeds = st.integers(0, 2**32 - 1)


def assert_valid(cppn: CPPN, config=CPPNConfig()):
    assert not isinstance(cppn.tree, int), "root must be hidden"
    for _, node in _paths(cppn.tree):
        if isinstance(node, int):
            assert 0 <= node < len(INPUTS)
        else:
            assert len(node) == 5 and 0 <= node[0] < len(OPS)
            assert all(math.isfinite(w) for w in node[1:3])
    assert len(cppn.scale) == len(cppn.shift) == 4
    assert all(math.isfinite(v) for v in cppn.scale + cppn.shift)
    assert cppn.hidden_count <= max(config.max_hidden, 2 ** config.max_depth - 1)


def leaves(tree):
    return [n for _, n in _paths(tree) if isinstance(n, int)]


def ops(tree):
    return [n[0] for _, n in _paths(tree) if not isinstance(n, int)]


@given(seeds)
def test_random_cppns_are_valid_and_sized_as_documented(seed):
    rng = np.random.default_rng(seed)
    config = CPPNConfig()
    for _ in range(20):
        cppn = random_cppn(rng, config)
        assert_valid(cppn)
        assert 1 <= cppn.hidden_count <= 2 ** config.max_depth - 1


@settings(max_examples=40)
@given(seeds, st.booleans())
def test_thousands_of_mutations_keep_genomes_valid_and_serialisable(seed, weights):
    rng = np.random.default_rng(seed)
    config = CPPNConfig(perturb_weights=weights, max_hidden=8)
    cppn = random_cppn(rng, config)
    for _ in range(100):
        child = modify(cppn, rng, config)
        assert_valid(child, config)
        assert child != cppn or child.to_dict() == cppn.to_dict()
        assert CPPN.from_dict(json.loads(json.dumps(child.to_dict()))) == child
        cppn = child


def test_each_operator_does_what_it_says():
    rng = np.random.default_rng(1)
    config = CPPNConfig()
    seen = set()
    for _ in range(2000):
        cppn = random_cppn(rng, config)
        child = modify(cppn, rng, config)
        dh = child.hidden_count - cppn.hidden_count
        values_changed = sum(a != b for a, b in zip(cppn.scale + cppn.shift, child.scale + child.shift))
        if dh == 1:
            kind = "insert"
            assert len(leaves(child.tree)) == len(leaves(cppn.tree)) + 1
        elif dh < 0:  # a hidden node replaced by one of its children (its other subtree goes too)
            kind = "remove"
            assert child.tree in {_replace(cppn.tree, path, kept) for path, kept in _removable(cppn.tree)}
            assert (child.scale, child.shift) == (cppn.scale, cppn.shift) and not isinstance(child.tree, int)
        elif values_changed:
            kind = "value"
            assert values_changed == 1 and child.tree == cppn.tree
        elif leaves(child.tree) != leaves(cppn.tree):
            kind = "input"
            assert sum(a != b for a, b in zip(leaves(child.tree), leaves(cppn.tree))) == 1
            assert ops(child.tree) == ops(cppn.tree)
        else:
            kind = "op"
            assert sum(a != b for a, b in zip(ops(child.tree), ops(cppn.tree))) == 1
        seen.add(kind)
    assert seen == {"insert", "remove", "value", "input", "op"}


def test_operators_are_chosen_uniformly_among_those_that_apply():
    rng = np.random.default_rng(2)
    base = random_cppn(rng)
    while base.hidden_count < 3:
        base = random_cppn(rng)
    counts = {"grow": 0, "shrink": 0, "same": 0}
    for _ in range(5000):
        dh = modify(base, rng).hidden_count - base.hidden_count
        counts["grow" if dh > 0 else "shrink" if dh < 0 else "same"] += 1
    assert abs(counts["grow"] / 5000 - 0.2) < 0.03 and abs(counts["shrink"] / 5000 - 0.2) < 0.03


def test_insertion_stops_at_max_hidden():
    rng = np.random.default_rng(3)
    config = CPPNConfig(max_hidden=3, max_depth=2)
    cppn = random_cppn(rng, config)
    for _ in range(500):
        cppn = modify(cppn, rng, config)
        assert cppn.hidden_count <= 3


def test_root_stays_hidden_when_it_is_the_only_hidden_node():
    cppn = CPPN((0, 1.0, -1.0, 0, 2), (1.0,) * 4, (0.0,) * 4)
    rng = np.random.default_rng(0)
    for _ in range(200):
        assert not isinstance(modify(cppn, rng).tree, int)


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda d: d.pop("scale"), "cppn"),
        (lambda d: d["tree"].update(op="sqrt"), "cppn.tree: op must be one of"),
        (lambda d: d["tree"]["children"][0].update(input="z"), r"children\[0\]: input must be one of"),
        (lambda d: d.__setitem__("shift", [0, 0, 0]), "shift"),
        (lambda d: d["tree"].__setitem__("weights", [1.0, "a"]), "weights"),
        (lambda d: d.__setitem__("tree", {"input": "x"}), "root"),
        (lambda d: d["tree"].__setitem__("children", [{"input": "x"}]), "children"),
    ],
)
def test_malformed_genomes_are_rejected_with_their_location(mutate, match):
    data = random_cppn(np.random.default_rng(0)).to_dict()
    mutate(data)
    with pytest.raises(ValueError, match=match):
        CPPN.from_dict(data)


@pytest.mark.parametrize("field, value", [("grow", 1.0), ("max_depth", 0), ("weight_range", -1.0)])
def test_bad_config(field, value):
    with pytest.raises(ValueError, match=field):
        CPPNConfig(**{field: value})


def test_json_round_trip_is_exact_for_awkward_floats():
    cppn = CPPN((2, 0.1 + 0.2, -1e-300, 3, (1, 1 / 3, 2.5e17, 0, 1)), (math.pi, -0.0, 1e-9, 7.0), (0.3, 0.0, -2.0, 1e10))
    back = CPPN.from_dict(json.loads(json.dumps(cppn.to_dict())))
    assert back == cppn and dataclasses.astuple(back) == dataclasses.astuple(cppn)
