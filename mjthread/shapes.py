"""Random initial thread shapes: smooth random walks that lie entirely inside the field."""

from __future__ import annotations

import numpy as np

from mjthread.geometry import FIELD_HALF

TURN_MEMORY = 0.8
"""AR(1) coefficient of the turning angle from one node to the next (how smooth a walk is)."""
TURN_SPREAD = 0.5
"""Standard deviation of the turning angle as a fraction of the angle limit (before clipping)."""


def random_walks(count: int, n_nodes: int, spacing: float, max_angle: float, rng: np.random.Generator) -> np.ndarray:
    """Random thread shapes: (count, n_nodes, 2) float64.

    Each is a walk of n_nodes - 1 steps of length `spacing` whose turning angle (radians)
    follows a clipped AR(1) process, so it varies smoothly and never exceeds `max_angle`.
    The heading starts uniform on the circle, and each walk is translated to a uniformly
    drawn position among those that keep its bounding box inside the field (no rejection:
    a walk of length < 2 always fits). The number of draws from `rng` depends only on the
    arguments, so shapes are reproducible from the seed.
    """
    heading0 = rng.uniform(0.0, 2.0 * np.pi, size=(count, 1))
    noise = rng.standard_normal(size=(count, max(n_nodes - 2, 0)))
    turns = np.empty_like(noise)
    prev = np.zeros(count)
    innovation = np.sqrt(1.0 - TURN_MEMORY ** 2) * TURN_SPREAD * max_angle
    for k in range(noise.shape[1]):
        prev = np.clip(TURN_MEMORY * prev + innovation * noise[:, k], -max_angle, max_angle)
        turns[:, k] = prev
    headings = heading0 + np.concatenate([np.zeros((count, 1)), np.cumsum(turns, axis=1)], axis=1)
    steps = spacing * np.stack([np.cos(headings), np.sin(headings)], axis=-1)
    walks = np.concatenate([np.zeros((count, 1, 2)), np.cumsum(steps, axis=1)], axis=1)
    low, high = walks.min(axis=1), walks.max(axis=1)
    slack = np.clip(2.0 * FIELD_HALF - (high - low), 0.0, None)
    offset = -FIELD_HALF - low + rng.uniform(size=(count, 2)) * slack
    return np.clip(walks + offset[:, None, :], -FIELD_HALF, FIELD_HALF)
