"""Tasks: a start state and a goal state reached from it by N random moves of a backend."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from mjthread import validate
from mjthread.backends.base import Backend
from mjthread.geometry import FIELD_HALF, distance

OVERSAMPLE = 1.25
"""Candidate tasks drawn per round, relative to the number still missing."""
MAX_DRAWS_PER_TASK = 50
"""Give up (ValueError) when this many candidates per wanted task yielded no viable task."""


@dataclasses.dataclass(frozen=True)
class Tasks:
    """A batch of tasks and the moves that made their goals."""

    start: np.ndarray
    """Start states, (count, n, 2)."""
    goal: np.ndarray
    """Goal states, (count, n, 2)."""
    nodes: np.ndarray
    """Node moved at each step of the goal's making, (count, moves) int64."""
    targets: np.ndarray
    """Where that node was put down, (count, moves, 2)."""

    def __len__(self) -> int:
        return self.start.shape[0]

    @property
    def moves(self) -> int:
        """Moves that made each goal (N)."""
        return self.nodes.shape[1]

    @property
    def initial_distance(self) -> np.ndarray:
        """D(start, goal), (count,): the denominator of the task score."""
        return distance(self.start, self.goal)

    def subset(self, index) -> "Tasks":
        """The tasks at `index` (any numpy index)."""
        return Tasks(self.start[index], self.goal[index], self.nodes[index], self.targets[index])


def make_tasks(backend: Backend, count: int, *, moves: int, rng: np.random.Generator, threshold: float = 0.1) -> Tasks:
    """`count` tasks whose goals lie `moves` random moves from their starts.

    Each move picks a node uniformly and a target uniformly in the field and applies it
    with `backend`, so every goal is reachable by that backend. Tasks with
    D(start, goal) <= `threshold` are discarded and re-drawn. Deterministic for a given
    backend and rng state.
    """
    if not isinstance(backend, Backend):
        raise ValueError(f"backend must be a Backend (see mjthread.make_backend), got {backend!r}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy Generator such as np.random.default_rng(seed), got {rng!r}")
    count = validate.positive_int(count, "count")
    moves = validate.positive_int(moves, "moves")
    if isinstance(threshold, bool) or not (isinstance(threshold, (int, float)) and math.isfinite(threshold) and threshold >= 0):
        raise ValueError(f"threshold must be a finite number >= 0, got {threshold!r}")
    n = backend.n_nodes
    kept: list[Tasks] = []
    have = drawn = 0
    while have < count:
        if drawn >= MAX_DRAWS_PER_TASK * count and have == 0:
            raise ValueError(f"threshold {threshold} is too high: none of {drawn} drawn tasks was viable")
        batch = max(8, math.ceil((count - have) * OVERSAMPLE))
        start = backend.random_states(batch, rng)
        state = start
        nodes = np.empty((batch, moves), dtype=np.int64)
        targets = np.empty((batch, moves, 2))
        for k in range(moves):
            nodes[:, k] = rng.integers(0, n, size=batch)
            targets[:, k] = rng.uniform(-FIELD_HALF, FIELD_HALF, size=(batch, 2))
            state = backend.apply(state, nodes[:, k], targets[:, k])
        viable = np.flatnonzero(distance(start, state) > threshold)[: count - have]
        kept.append(Tasks(start[viable], state[viable], nodes[viable], targets[viable]))
        have += viable.size
        drawn += batch
    return Tasks(*(np.concatenate([getattr(t, f.name) for t in kept]) for f in dataclasses.fields(Tasks)))
