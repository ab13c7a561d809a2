"""A plain per-state Python implementation of the kinematic manipulation (test-only).

It follows the description in `mjthread.backends.kinematic` line by line, with scalar
floats and no numpy on the hot path. It is the slow, readable reference that the tests
compare the vectorised backend against, and the baseline of `bench/bench_kinematic.py`.
"""

from __future__ import annotations

import math

import numpy as np

from mjthread.backends.kinematic import DEGENERATE, KinematicConfig
from mjthread.geometry import FIELD_HALF


def manipulate_one(config: KinematicConfig, state: np.ndarray, node: int, target) -> np.ndarray:
    """Drag `node` of one state (n, 2) to `target` (2,), inside the field. Returns (n, 2)."""
    pts = [[float(x), float(y)] for x, y in state]
    if node < 0:
        return np.array(pts)
    n = len(pts)
    sx, sy = pts[node]
    tgt_x, tgt_y = float(target[0]), float(target[1])
    dx, dy = tgt_x - sx, tgt_y - sy
    steps = int(config.substeps(np.array(math.sqrt(dx * dx + dy * dy))))
    tx, ty = _tangent(pts, node)
    half = 0.5 * math.radians(config.max_angle)
    for s in range(1, steps + 1):
        frac = s / steps
        pts[node] = [tgt_x, tgt_y] if frac == 1.0 else [sx + dx * frac, sy + dy * frac]
        for direction, (ux, uy) in ((1, (tx, ty)), (-1, (-tx, -ty))):
            limit = half
            i = node + direction
            while 0 <= i < n:
                anchor = pts[i - direction]
                pts[i], (ux, uy) = _follow(anchor, pts[i], (ux, uy), limit, config.spacing, config.extensible)
                limit = math.radians(config.max_angle)
                i += direction
    return np.array(pts)


def manipulate(config: KinematicConfig, states: np.ndarray, node: np.ndarray, target: np.ndarray) -> np.ndarray:
    """`manipulate_one` over a batch: (B, n, 2), (B,), (B, 2) -> (B, n, 2)."""
    return np.stack([manipulate_one(config, s, int(g), t) for s, g, t in zip(states, node, target)])


def _unit(x, y):
    norm = math.sqrt(x * x + y * y)
    return (x / norm, y / norm) if norm > DEGENERATE else (0.0, 0.0)


def _tangent(pts, node):
    n = len(pts)
    here = pts[node]
    bx, by = _unit(here[0] - pts[max(node - 1, 0)][0], here[1] - pts[max(node - 1, 0)][1])
    ax, ay = _unit(pts[min(node + 1, n - 1)][0] - here[0], pts[min(node + 1, n - 1)][1] - here[1])
    tx, ty = bx + ax, by + ay
    if abs(tx) + abs(ty) <= DEGENERATE:
        tx, ty = 1.0, 0.0
    return _unit(tx, ty)


def _follow(anchor, point, u, limit, spacing, extensible=False):
    """New position of `point` and the next reference direction."""
    ax, ay = anchor
    ux, uy = u
    cos_lim, sin_lim = math.cos(limit), math.sin(limit)
    vx, vy = point[0] - ax, point[1] - ay
    norm = math.sqrt(vx * vx + vy * vy)
    if norm <= DEGENERATE:
        dx, dy = ux, uy
        if extensible:
            return [ax, ay], (ux, uy)
    else:
        inverse = 1.0 / norm
        along = (vx * ux + vy * uy) * inverse  # cos and sin of the turn from u to v
        across = (ux * vy - uy * vx) * inverse
        if along < cos_lim:  # outside the cone: its edge on v's side
            along, across = cos_lim, math.copysign(sin_lim, across)
        dx, dy = along * ux - across * uy, along * uy + across * ux
    length = spacing
    if extensible:  # at most spacing: the projection of the old segment on the allowed direction
        length = min(max(vx * dx + vy * dy, 0.0), spacing)
        if length <= DEGENERATE:
            return [ax, ay], (ux, uy)
    px, py = ax + length * dx, ay + length * dy
    if abs(px) > FIELD_HALF or abs(py) > FIELD_HALF:
        px, py, dx, dy = stop_at_edge(ax, ay, dx, dy, ux, uy, length)
    return [px, py], (dx, dy)


def stop_at_edge(ax: float, ay: float, dx: float, dy: float, ux: float, uy: float, spacing: float):
    """Shorten a segment that would leave the field so that it ends on the field's edge.

    Anchor a (inside the field), unit segment direction d, reference direction u. Returns
    the new point and the next reference direction (d, or u if the segment shrank to
    nothing) as (px, py, next_x, next_y).
    """
    room = 1.0
    for a, d in ((ax, dx), (ay, dy)):
        if abs(a + spacing * d) > FIELD_HALF:
            room = min(room, (math.copysign(FIELD_HALF, d) - a) / (spacing * d))
    length = spacing * room
    if length <= DEGENERATE:
        return ax, ay, ux, uy
    px = min(max(ax + length * dx, -FIELD_HALF), FIELD_HALF)
    py = min(max(ay + length * dy, -FIELD_HALF), FIELD_HALF)
    return px, py, dx, dy
