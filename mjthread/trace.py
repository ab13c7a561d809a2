"""Tracing a raster: its thread cells put in order along the thread, from one end to the other.

A binary raster shows where the thread lies but not which of its cells came from which node.
`Trace` walks a raster's cells from an end, going as straight as the cells allow, and gives
each cell its fraction of the way along; `trace` does that for a batch, resampling each walk
into a line of n evenly spaced points. Two traced lines then correspond point by point, one
way round or the other: the traced policy (`evolve.actors.TracedActor`) acts on that
correspondence. Pure Python per raster (under a millisecond for a 48 x 48 one); `trace` traces each
distinct raster once.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from mjthread import validate
from mjthread.geometry import cell_to_point, point_to_cell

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

    def line(self, nodes: int) -> np.ndarray:
        """`nodes` points (x, y) spaced evenly along the walk, (nodes, 2)."""
        nodes = validate.integer(nodes, "nodes", 2, validate.MAX_BATCH)
        order = np.argsort(self.fraction, kind="stable")
        points = cell_to_point(self.xy[order, 0].astype(int), self.xy[order, 1].astype(int), self.resolution)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        u = np.linspace(0.0, s[-1], nodes)
        return np.stack([np.interp(u, s, points[:, 0]), np.interp(u, s, points[:, 1])], axis=1)


def trace(rasters: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Each raster traced: rasters (B, R, R) -> lines (B, n, 2) of n points evenly spaced along
    the walk and fractions (B, R, R), each thread cell's fraction of the way along, -1 off the
    thread. An empty raster gives a line of zeros and no fractions."""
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
            lines[k] = walk.line(n)
            fractions[k][tuple(walk.xy.astype(int).T)] = walk.fraction
    return lines[index], fractions[index]
