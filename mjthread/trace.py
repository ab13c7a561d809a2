"""Tracing a raster: its thread cells put in order along the thread, from one end to the other.

A binary raster shows where the thread lies but not which of its cells came from which node.
`Trace` walks a raster's cells from an end, going as straight as the cells allow, and gives
each cell its fraction of the way along; `trace` does that for a batch, resampling each walk
into a line of n evenly spaced points. Two traced lines then correspond point by point, one
way round or the other: the traced policy (`evolve.actors.TracedActor`) acts on that
correspondence. Pure Python per raster (under a millisecond for a 48 x 48 one); `trace` traces each
distinct raster once. `register` instead fits lines already in the nodes' order (a prediction of where
a thread went) to rasters, batched, and `fractions_along` reads each thread cell's fraction off such a line.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from mjthread import validate
from mjthread.geometry import cell_size, cell_to_point, point_to_cell

NEIGHBOURS = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]
RING2 = [(dr, dc) for dr in range(-2, 3) for dc in range(-2, 3) if max(abs(dr), abs(dc)) == 2]
UNIT = {(a, b): tuple((np.array([a, b], dtype=np.float64) / np.hypot(a, b)).tolist()) for a, b in NEIGHBOURS + RING2}
"""Each step's unit vector."""


class Trace:
    """A raster's thread cells in walking order: cells (m, 2) row, col and fraction (m,) in [0, 1] from one end."""

    def __init__(self, raster: np.ndarray):
        raster = validate.rasters(raster, "raster", batched=False)
        if not raster.any():
            raise ValueError("raster holds no thread cells: there is nothing to trace")
        self.resolution = raster.shape[-1]
        self.cells = [tuple(c) for c in np.argwhere(raster).tolist()]
        self.index = {c: k for k, c in enumerate(self.cells)}
        self._near = [self._around(cell, NEIGHBOURS) for cell in self.cells]  # (cell, unit step) one cell away
        self._far = [self._around(cell, RING2) for cell in self.cells]  # and two cells away
        far = int(np.argmax(self._hops(0)))
        starts = dict.fromkeys([k for k, near in enumerate(self._near) if len(near) <= 1] + [far, int(np.argmax(self._hops(far)))])
        # the walk that leaves the fewest cells unvisited, then the longest
        walks = [self._walk(s) for s in starts]
        order = min(walks, key=lambda w: (np.isnan(w).sum(), -np.nanmax(w)))
        xy = np.array(self.cells, dtype=np.float64)
        seen = ~np.isnan(order)
        for k in np.flatnonzero(~seen):  # a cell the walk passed by takes its nearest visited cell's place
            order[k] = order[seen][np.argmin(np.linalg.norm(xy[seen] - xy[k], axis=1))]
        self.xy, self.fraction = xy, order / max(order.max(), 1.0)
        self.ends = (int(np.argmin(order)), int(np.argmax(order)))

    def _around(self, cell: tuple, ring: list) -> list:
        """The thread cells of `ring` around `cell`: [(index, unit step (x, y))]."""
        return [(self.index[(cell[0] + a, cell[1] + b)], UNIT[a, b]) for a, b in ring if (cell[0] + a, cell[1] + b) in self.index]

    def _hops(self, source: int) -> np.ndarray:
        """Steps from cell `source` to every cell over 8-neighbours, (m,)."""
        hops = np.full(len(self.cells), -1.0)
        hops[source], todo = 0.0, deque([source])
        while todo:
            k = todo.popleft()
            for j, _ in self._near[k]:
                if hops[j] < 0:
                    hops[j] = hops[k] + 1
                    todo.append(j)
        return hops

    def _walk(self, start: int) -> np.ndarray:
        """Visit order from `start`, (m,) (NaN: not visited): each step to the unvisited cell one
        (else two) cells away that turns least and leaves fewest unvisited neighbours."""
        m = len(self.cells)
        visited, free = [False] * m, [len(near) for near in self._near]  # unvisited neighbours of each cell
        order = np.full(m, np.nan)

        def visit(k, step):
            order[k], visited[k] = step, True
            for i, _ in self._near[k]:
                free[i] -= 1

        k, heading = start, None
        visit(k, 0.0)
        for step in range(1, m):
            best = None
            for ring, cost0 in ((self._near, 0.0), (self._far, 1.0)):
                for j, v in ring[k]:
                    if visited[j]:
                        continue
                    cost = cost0 + (0.0 if heading is None else 1.0 - (v[0] * heading[0] + v[1] * heading[1])) + 0.15 * free[j]
                    if best is None or cost < best[0]:
                        best = (cost, j, v)
                if best is not None:
                    break
            if best is None:
                break
            _, k, v = best
            visit(k, step)
            turned = v if heading is None else (heading[0] + v[0], heading[1] + v[1])
            length = math.sqrt(turned[0] * turned[0] + turned[1] * turned[1])
            heading = v if length < 1e-9 else (turned[0] / length, turned[1] / length)  # a U-turn restarts the heading
        return order

    def at(self, point: np.ndarray) -> float:
        """Fraction of the thread cell holding `point` (x, y); ValueError off the thread."""
        point = validate.in_field(validate.real(point, "point"), "point")
        if point.shape != (2,):
            raise ValueError(f"point must be one (x, y), got shape {point.shape}")
        cell = tuple(int(v) for v in point_to_cell(point, self.resolution))
        if cell not in self.index:
            raise ValueError(f"point {point.tolist()} is not on the traced thread (cell {cell})")
        return float(self.fraction[self.index[cell]])

    def line(self, nodes: int, smooth: int = 0) -> np.ndarray:
        """`nodes` points (x, y) spaced evenly along the walk, (nodes, 2); with `smooth`, along the walk's cell
        centres after that many passes of a (1, 2, 1) / 4 filter (its ends kept), which cuts the staircase's corners."""
        nodes, smooth = validate.integer(nodes, "nodes", 2, validate.MAX_BATCH), validate.integer(smooth, "smooth", 0, 64)
        order = np.argsort(self.fraction, kind="stable")
        points = cell_to_point(self.xy[order, 0].astype(int), self.xy[order, 1].astype(int), self.resolution)
        for _ in range(smooth):
            points[1:-1] = 0.25 * points[:-2] + 0.5 * points[1:-1] + 0.25 * points[2:]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        u = np.linspace(0.0, s[-1], nodes)
        return np.stack([np.interp(u, s, points[:, 0]), np.interp(u, s, points[:, 1])], axis=1)


def trace(rasters: np.ndarray, n: int, smooth: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Each raster traced: rasters (B, R, R) -> lines (B, n, 2) of n points evenly spaced along
    the walk (`smooth` as in `Trace.line`) and fractions (B, R, R), each thread cell's fraction of the
    way along, -1 off the thread. An empty raster gives a line of zeros and no fractions."""
    rasters = validate.rasters(rasters)
    n = validate.integer(n, "n", 2, validate.MAX_BATCH)
    B, R = rasters.shape[0], rasters.shape[-1]
    slot: dict = {}  # each distinct raster's number, in order of first appearance
    index = np.array([slot.setdefault(key.tobytes(), len(slot)) for key in np.packbits(rasters.reshape(B, -1), axis=1)])
    distinct = rasters.reshape(B, -1)[np.unique(index, return_index=True)[1]]
    lines, fractions = np.zeros((len(distinct), n, 2)), np.full((len(distinct), R, R), -1.0)
    for k, raster in enumerate(distinct.reshape(-1, R, R)):
        if raster.any():
            walk = Trace(raster)
            lines[k] = walk.line(n, smooth)
            fractions[k][tuple(walk.xy.astype(int).T)] = walk.fraction
    return lines[index], fractions[index]


def register(rasters: np.ndarray, lines: np.ndarray, spacing: float, rounds: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Lines moved to agree with rasters, by alternating projections from the lines given (a prediction of
    where the thread went): neighbours `spacing` apart, every point into its nearest thread cell, every
    thread cell without a point given its nearest one. rasters (B, R, R), lines (B, n, 2) -> lines (B, n, 2)
    and the share of each raster's thread cells still without a point (B,) (1 for an empty raster)."""
    rasters, lines = validate.rasters(rasters), validate.real(lines, "lines")
    if lines.ndim != 3 or lines.shape[0] != rasters.shape[0] or lines.shape[-1] != 2:
        raise ValueError(f"lines must be (B, n, 2) for {rasters.shape[0]} rasters, got {lines.shape}")
    spacing, rounds = validate.number(spacing, "spacing", 1e-6, 2.0), validate.integer(rounds, "rounds", 0, 1000)
    B, R = rasters.shape[:2]
    p, uncovered = lines.astype(np.float64, copy=True), np.ones(B)
    some = np.flatnonzero(rasters.reshape(B, R * R).any(axis=1))  # an empty raster keeps its line
    if some.size:
        p[some], uncovered[some] = _register(rasters[some], p[some], spacing, rounds)
    return p, uncovered


def _register(rasters: np.ndarray, p: np.ndarray, spacing: float, rounds: int) -> tuple[np.ndarray, np.ndarray]:
    """`register` of rasters (B, R, R) that each show some thread; p (B, n, 2) float64 is changed."""
    B, R = rasters.shape[:2]
    half, on = cell_size(R) / 2 * (1 - 1e-9), rasters.reshape(B, R * R).astype(bool)
    count = on.sum(axis=1)
    rank = np.cumsum(on, axis=1) - 1
    which, flat = np.nonzero(on)
    centre = np.full((B, int(count.max()), 2), np.inf)
    centre[which, rank[which, flat]] = cell_to_point(flat // R, flat % R, R)
    rows = np.arange(B)[:, None]
    for _ in range(rounds):
        _keep_spacing(p, spacing)
        gap = np.abs(p[:, :, None] - centre[:, None]).max(axis=-1)  # (B, n, m) Chebyshev; inf for padding
        j = gap.argmin(axis=2)
        out = np.take_along_axis(gap, j[..., None], 2)[..., 0] > half
        box = centre[rows, j]
        p = np.where(out[..., None], np.clip(p, box - half, box + half), p)
        gap = np.abs(p[:, :, None] - centre[:, None]).max(axis=-1)
        empty = np.isfinite(centre[..., 0]) & (gap.min(axis=1) > half)  # (B, m)
        b, k = np.nonzero(empty)
        i = gap[b, :, k].argmin(axis=1)
        p[b, i] = np.clip(p[b, i], centre[b, k] - half, centre[b, k] + half)
    gap = np.abs(p[:, :, None] - centre[:, None]).max(axis=-1)
    uncovered = (np.isfinite(centre[..., 0]) & (gap.min(axis=1) > half)).sum(axis=1)
    return p, uncovered / count


def _keep_spacing(p: np.ndarray, spacing: float, sweeps: int = 4) -> None:
    """Neighbouring points of lines p (B, n, 2) moved towards `spacing` apart, in place (Jacobi sweeps over the
    even, then the odd links)."""
    for _ in range(sweeps):
        for first in (0, 1):
            a, b = p[:, first:-1:2], p[:, first + 1::2]
            k = min(a.shape[1], b.shape[1])
            d = b[:, :k] - a[:, :k]
            length = np.linalg.norm(d, axis=-1, keepdims=True)
            fix = (length - spacing) / np.maximum(length, 1e-12) * d / 2
            p[:, first:first + 2 * k:2] += fix
            p[:, first + 1:first + 2 * k:2] -= fix


def fractions_along(lines: np.ndarray, on: np.ndarray) -> np.ndarray:
    """Each thread cell's fraction of the way along a line, that of the line's point nearest the cell's centre:
    lines (B, n, 2), on (B, R, R) bool the thread cells -> fractions (B, R, R), -1 off the thread (as `trace`)."""
    lines, on = validate.real(lines, "lines"), np.asarray(on, bool)
    if lines.ndim != 3 or lines.shape[-1] != 2 or lines.shape[1] < 2 or on.ndim != 3 or on.shape[0] != lines.shape[0] \
            or on.shape[1] != on.shape[2]:
        raise ValueError(f"fractions_along: lines must be (B, n, 2) and on (B, R, R), got {lines.shape} and {on.shape}")
    B, n, R = lines.shape[0], lines.shape[1], on.shape[-1]
    b, flat = np.nonzero(on.reshape(B, R * R))
    nearest = np.linalg.norm(lines[b] - cell_to_point(flat // R, flat % R, R)[:, None], axis=-1).argmin(axis=1)
    fractions = np.full((B, R * R), -1.0)
    fractions[b, flat] = nearest / (n - 1)
    return fractions.reshape(B, R, R)
