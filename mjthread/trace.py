"""Tracing a raster: its thread cells put in order along the thread, from one end to the other.

A binary raster shows where the thread lies but not which of its cells came from which node.
`Trace` walks a raster's cells from an end, going as straight as the cells allow, and gives
each cell its fraction of the way along; `trace` does that for a batch, resampling each walk
into a line of n evenly spaced points. Two traced lines then correspond point by point, one
way round or the other (`nearness` takes the better; `counterparts` gives each thread cell its
counterpart on the goal line), and `checked_move` acts on that correspondence: the traced
policy's move (`PolicyConfig.checks`), each candidate checked on a kinematic model of the thread
(`thread_model`). Pure Python per raster (under a millisecond for a 48 x 48 one); `trace` traces each
distinct raster once.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from mjthread.backends import make_backend
from mjthread.backends.base import apply_unique
from mjthread.backends.kinematic import KinematicBackend
from mjthread.geometry import SNAP_RADIUS, cell_to_point, distance, point_to_cell, snap_pick

NEIGHBOURS = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]
RING2 = [(dr, dc) for dr in range(-2, 3) for dc in range(-2, 3) if max(abs(dr), abs(dc)) == 2]
UNIT = {(a, b): tuple((np.array([a, b], dtype=np.float64) / np.hypot(a, b)).tolist()) for a, b in NEIGHBOURS + RING2}
"""Each step's unit vector."""


class Trace:
    """A raster's thread cells in walking order: cells (m, 2) row, col and fraction (m,) in [0, 1] from one end."""

    def __init__(self, raster: np.ndarray):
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
        """Fraction of the cell holding `point` (x, y)."""
        row, col = point_to_cell(point, self.resolution)
        return float(self.fraction[self.index[(int(row), int(col))]])

    def line(self, nodes: int) -> np.ndarray:
        """`nodes` points (x, y) spaced evenly along the walk, (nodes, 2)."""
        order = np.argsort(self.fraction, kind="stable")
        points = cell_to_point(self.xy[order, 0].astype(int), self.xy[order, 1].astype(int), self.resolution)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        u = np.linspace(0.0, s[-1], nodes)
        return np.stack([np.interp(u, s, points[:, 0]), np.interp(u, s, points[:, 1])], axis=1)


def trace(rasters: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Each raster traced: rasters (B, R, R) -> lines (B, n, 2) of n points evenly spaced along
    the walk and fractions (B, R, R), each thread cell's fraction of the way along, -1 off the
    thread. An empty raster gives a line of zeros and no fractions."""
    rasters = np.asarray(rasters) != 0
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


def counterparts(fractions: np.ndarray, goal_lines: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each thread cell's point on its traced line and its distance to that point's counterpart on
    the goal line, each way round: fractions (..., R, R) (-1 off the thread, as `trace` gives them),
    goal_lines (..., n, 2) -> point (..., R, R) int64 and shifts (2, ..., R, R), over 2 (0 off the thread)."""
    R, n, on = fractions.shape[-1], goal_lines.shape[-2], fractions >= 0
    point = np.where(on, np.rint(fractions * (n - 1)), 0).astype(np.int64)
    cells, goal = np.nonzero(on), np.broadcast_to(goal_lines, (*point.shape[:-2], n, 2))
    centres, shifts = cell_to_point(cells[-2], cells[-1], R), np.zeros((2, *point.shape))
    for way, index in enumerate((point[cells], n - 1 - point[cells])):
        shifts[way][cells] = np.linalg.norm(centres - goal[(*cells[:-2], index)], axis=-1) / 2.0
    return point, shifts


def nearness(lines: np.ndarray, goal_lines: np.ndarray) -> np.ndarray:
    """Mean point distance to the goal line in the better of its two point orders: (..., n, 2) x2 -> (...,)."""
    return np.minimum(distance(lines, goal_lines), distance(lines, goal_lines[..., ::-1, :]))


def checked_move(pick_scores, views: np.ndarray, goal_lines: np.ndarray, states: np.ndarray, model,
                 checks: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A move chosen by a pick map over the traced thread and checked on a model (the traced policy's).

    views (P, T, R, R), or (T, R, R) shared by P players; goal_lines (T, n, 2) traced; states
    (P, T, n, 2); pick_scores(shift) maps one way round's shift maps (shaped like views, see
    `counterparts`) to pick scores (P, T, R, R). Each way round, the `checks` best thread cells
    each propose a move of that cell's point onto its counterpart; `model` predicts every one
    from the traced line, and the move predicted nearest the goal line is taken, none if no move
    beats staying. Returns node (P*T,) (-1: none), target (P*T, 2) and the picked cell (P*T,) (row * R + col).
    """
    P, T, n = states.shape[:3]
    R, B, rows = views.shape[-1], P * T, np.arange(P * T)
    states = states.reshape(B, n, 2)
    per_task = lambda a: np.broadcast_to(a, (P, T, *a.shape[-2:])).reshape(B, *a.shape[-2:])  # (P, T) or (T) leading
    lines, fractions = trace(views.reshape(-1, R, R), n)
    point, shifts = counterparts(fractions.reshape(views.shape), goal_lines)
    lines, goal = per_task(lines.reshape(*views.shape[:-2], n, 2)), per_task(goal_lines)
    mask, point = per_task(fractions.reshape(views.shape) >= 0).reshape(B, -1), per_task(point).reshape(B, -1)
    best, node, target, picked = nearness(lines, goal), np.full(B, -1), np.zeros((B, 2)), np.full(B, -1)
    for shift, way in zip(shifts, (goal, goal[:, ::-1])):
        scores = np.where(mask, np.asarray(pick_scores(shift)).reshape(B, R * R), -np.inf)
        for cell in np.argpartition(-scores, checks - 1, axis=1)[:, :checks].T:  # the k best, in no order
            place = way[rows, point[rows, cell]]
            cost = nearness(apply_unique(model, lines, point[rows, cell], place)[0], goal)
            better = mask[rows, cell] & (cost < best)
            best[better], target[better], picked[better] = cost[better], place[better], cell[better]
            pick = cell_to_point(cell[better] // R, cell[better] % R, R)
            node[better] = snap_pick(states[better], pick, SNAP_RADIUS)
    return node, target, picked


def thread_model(backend, kind: str = "kinematic"):
    """What the checks predict `backend`'s moves with: the backend itself for `kind` "world" or when it
    is kinematic; else ("kinematic") the kinematic thread of as many nodes at the same spacing."""
    if kind == "world" or isinstance(backend, KinematicBackend):
        return backend
    return make_backend("kinematic", n_nodes=backend.n_nodes, spacing=backend.config.spacing)
