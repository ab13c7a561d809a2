"""Random initial thread shapes: smooth random walks that lie entirely inside the field."""

from __future__ import annotations

import numpy as np

from mjthread.geometry import FIELD_HALF

TURN_MEMORY = 0.8
"""AR(1) coefficient of the turning angle from one node to the next (how smooth a walk is)."""
TURN_SPREAD = 0.5
"""Standard deviation of the turning angle as a fraction of the angle limit (before clipping)."""


def random_walks(count: int, n_nodes: int, spacing: float, limit: float, rng: np.random.Generator) -> np.ndarray:
    """Random thread shapes: (count, n_nodes, 2) float64.

    Each is a walk of n_nodes - 1 steps of length `spacing` whose turning angle (radians)
    follows a clipped AR(1) process, so it varies smoothly and never exceeds `limit`.
    The heading starts uniform on the circle, and each walk is translated to a uniformly
    drawn position among those that keep its bounding box inside the field (no rejection:
    a walk of length < 2 always fits). The number of draws from `rng` depends only on the
    arguments, so shapes are reproducible from the seed.
    """
    heading0 = rng.uniform(0.0, 2.0 * np.pi, size=(count, 1))
    noise = rng.standard_normal(size=(count, max(n_nodes - 2, 0)))
    turns = np.empty_like(noise)
    prev = np.zeros(count)
    innovation = np.sqrt(1.0 - TURN_MEMORY ** 2) * TURN_SPREAD * limit
    for k in range(noise.shape[1]):
        prev = np.clip(TURN_MEMORY * prev + innovation * noise[:, k], -limit, limit)
        turns[:, k] = prev
    return place_threads(heading0, turns, spacing, rng)


SHAPES = ("line", "arc", "u", "s", "zigzag", "loop")
"""Every named shape (`shape_turns`); a new one is added at the end."""
GOAL_SHAPES = ("line", "arc", "u", "s", "zigzag", "loop")
"""The shapes `make_tasks(goals="shapes")` draws from by default, in this order: fixed, so that a shape added to
SHAPES redraws no recorded task (it joins a distribution only when named in `shapes=`)."""


def check_shapes(shapes) -> tuple[str, ...]:
    """`shapes` as a tuple if it names one or more distinct shapes of SHAPES (a list or a comma-separated text)."""
    names = tuple(s.strip() for s in shapes.split(",")) if isinstance(shapes, str) else shapes
    if not isinstance(names, (tuple, list)) or not names or any(not isinstance(n, str) or n not in SHAPES for n in names) \
            or len(set(names)) != len(names):
        raise ValueError(f"shapes must name one or more distinct shapes of {', '.join(SHAPES)}, got {shapes!r}")
    return tuple(names)


def shape_turns(name: str, turns: int, limit: float) -> np.ndarray:
    """The turning angle (radians) at each of `turns` interior nodes of a named shape, each
    within [-limit, limit]: line (straight), arc (a third of a circle), u (half a circle between
    straight legs), s (two opposite arcs), zigzag (alternating bends), loop (a full circle)."""
    j = np.arange(turns)
    bend = lambda total, count: np.full(count, np.sign(total) * min(limit, abs(total) / max(count, 1)))
    if name == "line":
        return np.zeros(turns)
    if name == "arc":
        return bend(2 * np.pi / 3, turns)
    if name == "u":
        middle = min(turns, max(int(np.ceil(np.pi / limit)), turns // 3))
        out = np.zeros(turns)
        lo = (turns - middle) // 2
        out[lo:lo + middle] = bend(np.pi, middle)
        return out
    if name == "s":
        half = turns // 2
        return np.concatenate([bend(0.75 * np.pi, half), bend(-0.75 * np.pi, turns - half)])
    if name == "zigzag":
        return 0.9 * limit * np.where((j // 3) % 2 == 0, 1.0, -1.0)
    if name == "loop":
        return bend(2 * np.pi, turns)
    raise ValueError(f"shape must be one of {', '.join(SHAPES)}, got {name!r}")


def named_shapes(count: int, n_nodes: int, spacing: float, limit: float, rng: np.random.Generator,
                 shapes: tuple[str, ...] = GOAL_SHAPES) -> np.ndarray:
    """`count` goal shapes (count, n_nodes, 2): each a uniformly drawn name of `shapes`, mirrored
    with probability 1/2, turned uniformly and placed uniformly where its bounding box fits in
    the field, its turning angles within `limit` radians and its steps `spacing` long."""
    shapes = check_shapes(shapes)
    names = rng.integers(len(shapes), size=count)
    mirror = np.where(rng.uniform(size=count) < 0.5, -1.0, 1.0)
    heading0 = rng.uniform(0.0, 2.0 * np.pi, size=(count, 1))
    turns = np.stack([shape_turns(shapes[k], max(n_nodes - 2, 0), limit) for k in names]) * mirror[:, None]
    return place_threads(heading0, turns, spacing, rng)


def named_shape(name: str, n_nodes: int, spacing: float, limit: float, *, pose=None,
                rng: np.random.Generator | None = None) -> np.ndarray:
    """One named shape (SHAPES), (n_nodes, 2): at `pose` (x, y, degrees: its nodes' centroid and the
    heading of its first segment), else turned, mirrored and placed at random by `rng` as in
    `named_shapes`. ValueError when the shape at that pose leaves the field."""
    turns = shape_turns(name, max(n_nodes - 2, 0), limit)[None]
    if pose is None:
        rng = np.random.default_rng() if rng is None else rng
        mirror = -1.0 if rng.uniform() < 0.5 else 1.0
        return place_threads(rng.uniform(0.0, 2.0 * np.pi, size=(1, 1)), turns * mirror, spacing, rng)[0]
    x, y, degrees = pose
    headings = np.radians(degrees) + np.concatenate([[0.0], np.cumsum(turns[0])])
    walk = np.concatenate([[[0.0, 0.0]], np.cumsum(spacing * np.stack([np.cos(headings), np.sin(headings)], axis=-1), axis=0)])
    state = walk - walk.mean(axis=0) + np.array([x, y])
    if np.abs(state).max() > FIELD_HALF:
        raise ValueError(f"shape {name} at {x:g},{y:g},{degrees:g} leaves the field [-1, 1]^2 (it spans "
                         f"{np.ptp(state[:, 0]):.2f} x {np.ptp(state[:, 1]):.2f}; move its centre inwards)")
    return state


def draw_threads(goals: str, count: int, n_nodes: int, spacing: float, limit: float, rng: np.random.Generator,
                 shapes: tuple[str, ...] = GOAL_SHAPES) -> np.ndarray:
    """`random_walks` (goals "random") or `named_shapes` of `shapes` (goals "shapes"), turning at most `limit`
    radians: (count, n_nodes, 2)."""
    if goals not in DRAWN_GOALS:
        raise ValueError(f"goals must be one of {', '.join(DRAWN_GOALS)}, got {goals!r}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy Generator such as np.random.default_rng(seed), got {rng!r}")
    if goals == "shapes":
        return named_shapes(count, n_nodes, spacing, limit, rng, shapes)
    return random_walks(count, n_nodes, spacing, limit, rng)


def place_threads(heading0: np.ndarray, turns: np.ndarray, spacing: float, rng: np.random.Generator) -> np.ndarray:
    """Threads (count, n, 2) from their first headings (count, 1) and turning angles (count, n - 2),
    steps `spacing` long, each translated to a uniformly drawn position among those that keep
    its bounding box inside the field."""
    count = turns.shape[0]
    headings = heading0 + np.concatenate([np.zeros((count, 1)), np.cumsum(turns, axis=1)], axis=1)
    steps = spacing * np.stack([np.cos(headings), np.sin(headings)], axis=-1)
    walks = np.concatenate([np.zeros((count, 1, 2)), np.cumsum(steps, axis=1)], axis=1)
    low, high = walks.min(axis=1), walks.max(axis=1)
    slack = np.clip(2.0 * FIELD_HALF - (high - low), 0.0, None)
    offset = -FIELD_HALF - low + rng.uniform(size=(count, 2)) * slack
    return np.clip(walks + offset[:, None, :], -FIELD_HALF, FIELD_HALF)


DRAWN_GOALS = ("random", "shapes")
"""The goals a backend draws (`Backend.draw`); "moves" goals are made by moves instead."""
