"""Tasks: a start state and a goal state, reached from it by N random moves of a backend (the
paper's tasks), or drawn apart from it: an independent random thread, or a named shape."""

from __future__ import annotations

import dataclasses
import hashlib
import math

import numpy as np

from mjthread import validate
from mjthread.backends.base import Backend
from mjthread.geometry import FIELD_HALF, MAX_DISTANCE, distance, order_free_distance
from mjthread.shapes import GOAL_SHAPES, check_shapes

OVERSAMPLE = 1.25
"""Candidate tasks drawn per round, relative to the number still missing."""
MAX_DRAWS_PER_TASK = 50
"""Give up (ValueError) when this many candidates per wanted task yielded no viable task."""
GOALS = ("moves", "random", "shapes")
"""Kinds of goal: N random moves from the start (the paper's), an independent random thread
anywhere on the table, or a named shape (`mjthread.shapes.SHAPES`) at a random pose."""


@dataclasses.dataclass(frozen=True)
class Tasks:
    """A batch of tasks and the moves that made their goals."""

    start: np.ndarray
    """Start states, (count, n, 2)."""
    goal: np.ndarray
    """Goal states, (count, n, 2)."""
    nodes: np.ndarray
    """Node moved at each step of the goal's making, (count, moves) int64; moves = 0 for goals
    not made from the start."""
    targets: np.ndarray
    """Where that node was put down, (count, moves, 2)."""

    def __post_init__(self):
        start = validate.in_field(validate.real(self.start, "start"), "start")
        if start.ndim != 3 or start.shape[-1] != 2 or start.shape[-2] < 2:
            raise ValueError(f"start must have shape (count, n, 2) with n >= 2, got {start.shape}")
        count, n = start.shape[:2]
        goal = validate.in_field(validate.real(self.goal, "goal"), "goal")
        if goal.shape != start.shape:
            raise ValueError(f"goal must have the shape of start {start.shape}, got {goal.shape}")
        nodes = np.asarray(self.nodes)
        if nodes.ndim != 2 or nodes.shape[0] != count or (nodes.size and not np.issubdtype(nodes.dtype, np.integer)):
            raise ValueError(f"nodes must be ({count}, moves) integers, got {nodes.shape} of {nodes.dtype}")
        if nodes.size and (nodes.min() < 0 or nodes.max() >= n):
            raise ValueError(f"nodes must lie in 0..{n - 1}, got {nodes.min()}..{nodes.max()}")
        targets = validate.real(self.targets, "targets")
        if targets.shape != (*nodes.shape, 2):
            raise ValueError(f"targets must have shape {(*nodes.shape, 2)}, got {targets.shape}")
        for name, value in (("start", start), ("goal", goal), ("nodes", nodes.astype(np.int64, copy=False)), ("targets", targets)):
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        return self.start.shape[0]

    @property
    def moves(self) -> int:
        """Moves that made each goal (N)."""
        return self.nodes.shape[1]

    @property
    def order_free(self) -> bool:
        """Goals not made by moves from the start (random, shapes) are scored order-free
        (`mjthread.geometry.task_score`): their node order means nothing."""
        return self.moves == 0

    @property
    def initial_distance(self) -> np.ndarray:
        """D(start, goal), (count,): the denominator of the task score."""
        return (order_free_distance if self.order_free else distance)(self.start, self.goal)

    def subset(self, index) -> "Tasks":
        """The tasks at `index`: a slice, or an array of positions or a boolean mask (count,)."""
        if isinstance(index, (int, np.integer)) or not isinstance(index, slice) and np.ndim(index) != 1:
            raise ValueError(f"index must be a slice, an array of positions or a mask, got {index!r}")
        try:
            return Tasks(self.start[index], self.goal[index], self.nodes[index], self.targets[index])
        except (IndexError, TypeError) as exc:
            raise ValueError(f"index {index!r} does not select among {len(self)} tasks: {exc}") from None


def fingerprint(tasks: Tasks) -> str:
    """16 hex digits of a digest of every drawn number of `tasks` (starts, goals, moved nodes, targets), rounded
    to 1e-9 so that the last bits of a CPU's arithmetic do not count: an evaluation records it, so that tasks a
    later change redraws are told apart from the recorded ones."""
    digest = hashlib.sha256()
    for values in (tasks.start, tasks.goal, tasks.targets):
        digest.update(np.round(np.asarray(values, np.float64), 9).tobytes())
    digest.update(np.asarray(tasks.nodes, np.int64).tobytes())
    return digest.hexdigest()[:16]


def make_tasks(backend: Backend, count: int, *, moves: int, rng: np.random.Generator, threshold: float = 0.1,
               goals: str = "moves", shapes: tuple[str, ...] = GOAL_SHAPES, physics=None) -> Tasks:
    """`count` tasks whose goals lie `moves` random moves from their starts (`goals` "moves").

    Each move picks a node uniformly and a target uniformly in the field and applies it
    with `backend`, so every goal is reachable by that backend. With `goals` "random" each
    goal is an independent random state of the backend, with "shapes" a named shape at a
    random pose (`Backend.shape_states`) drawn uniformly from `shapes` (default GOAL_SHAPES: adding a
    shape to the registry changes no task drawn before), `moves` unused and the tasks order-free. Tasks with
    D(start, goal) <= `threshold` are discarded and re-drawn. Deterministic for a given
    backend and rng state.

    physics: what settles the drawn states and applies the drawn moves, an object with the
    backend's `settle` and `apply` (default the backend itself; an executor passes one that
    runs them on its workers). Every random number is drawn here, and each row's physics
    depends on that row alone, so the tasks are the same whatever runs them.
    """
    if goals not in GOALS:
        raise ValueError(f"goals must be one of {', '.join(GOALS)}, got {goals!r}")
    if not isinstance(backend, Backend):
        raise ValueError(f"backend must be a Backend (see mjthread.make_backend), got {backend!r}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy Generator such as np.random.default_rng(seed), got {rng!r}")
    count = validate.integer(count, "count", 1, validate.MAX_BATCH)
    moves = validate.integer(moves, "moves", 1, 100)
    shapes = check_shapes(shapes)
    threshold = validate.number(threshold, "threshold", 0.0, MAX_DISTANCE, open_high=True)
    n = backend.n_nodes
    physics = backend if physics is None else physics
    validate.has(physics, "physics", ("settle", "apply"), "an object with the backend's settle and apply methods")
    if getattr(physics, "n_nodes", n) != n:
        raise ValueError(f"physics has {physics.n_nodes} nodes per thread, the backend {n}")
    kept: list[Tasks] = []
    have = drawn = 0
    while have < count:
        if drawn >= MAX_DRAWS_PER_TASK * count and have == 0:
            raise ValueError(f"threshold {threshold} is too high: none of {drawn} drawn tasks was viable")
        batch = max(8, math.ceil((count - have) * OVERSAMPLE))
        start = physics.settle(backend.draw(batch, rng))
        state = start
        made = moves if goals == "moves" else 0
        nodes = np.empty((batch, made), dtype=np.int64)
        targets = np.empty((batch, made, 2))
        for k in range(made):
            nodes[:, k] = rng.integers(0, n, size=batch)
            targets[:, k] = rng.uniform(-FIELD_HALF, FIELD_HALF, size=(batch, 2))
            state = physics.apply(state, nodes[:, k], targets[:, k])
        if goals != "moves":
            state = physics.settle(backend.draw(batch, rng, goals, shapes))
        viable = np.flatnonzero((distance if made else order_free_distance)(start, state) > threshold)[: count - have]
        kept.append(Tasks(start[viable], state[viable], nodes[viable], targets[viable]))
        have += viable.size
        drawn += batch
    return Tasks(*(np.concatenate([getattr(t, f.name) for t in kept]) for f in dataclasses.fields(Tasks)))
