"""The rules every score is compared with: random, heuristic, oracle and oracle in cells.

Each baseline plays the same tasks as the policy it is reported beside and returns the
task scores (T,). Their rules, in one sentence each, are in DESCRIPTIONS.
"""

from __future__ import annotations

import numpy as np

from evolve.policy import decode
from mjthread import Backend, Tasks, task_score
from mjthread.geometry import cell_to_point, distance, point_to_cell
from mjthread.raster import raster_mismatch

DESCRIPTIONS = {
    "random": "pick a uniformly random node and place it at the centre of a uniformly random cell",
    "heuristic": "pick the thread cell farthest from every goal cell, place on the goal cell farthest from every thread cell "
                 "(Euclidean distances between the cells of the two rasters)",
    "oracle": "replay the moves that made the goal (one-step: the moved node to its goal position)",
    "oracle_cells": "the oracle's moves through the CNN's action space: pick the cell of the moved node, place at the centre "
                    "of the target's cell",
}
"""One sentence per baseline, for every place a score is reported."""
CLOSED_LOOP_DESCRIPTIONS = {
    "heuristic": "the heuristic's move after every action, stopping as the policy's observed rule does (when the "
                 "last move did not shrink the raster mismatch)",
    "random": "a random node to a random cell, every action",
    "greedy_oracle": "privileged: move the node farthest from its goal position onto it, every action (node positions "
                     "known; for order-free goals in the better of the two node orders)",
    "envelope": "privileged: the policy's best score so far after each action, as if an oracle stopped it at its best",
}
"""The closed-loop baselines (episodes of K actions): the privileged two are never a policy's score."""


def baselines(backend: Backend, tasks: Tasks, *, seed: int, resolution: int = 48) -> dict[str, np.ndarray]:
    """Every baseline's task scores on `tasks`: name -> (T,)."""
    return {
        "random": random_policy(backend, tasks, seed=seed, resolution=resolution),
        "heuristic": heuristic(backend, tasks, resolution=resolution),
        "oracle": oracle(backend, tasks),
        "oracle_cells": oracle_in_cells(backend, tasks, resolution=resolution),
    }


def heuristic_action(current: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The heuristic's pick and place cells from rasters: current, goal (B, R, R) -> (B,), (B,) flat cells.

    Pick: the current cell whose distance to the nearest goal cell is largest; place: the
    goal cell whose distance to the nearest current cell is largest (first in row-major
    order on ties). A raster with no cells gives -1 for both.
    """
    current, goal = np.asarray(current) != 0, np.asarray(goal) != 0
    B, R = current.shape[0], current.shape[-1]
    pick, place = np.full(B, -1, np.int64), np.full(B, -1, np.int64)
    a, g = current.reshape(B, -1), goal.reshape(B, -1)
    ok = a.any(axis=1) & g.any(axis=1)
    if not ok.any():
        return pick, place
    a_cells, a_valid = _cells(a[ok])
    g_cells, g_valid = _cells(g[ok])
    rows, cols = np.divmod(np.arange(R * R), R)
    xy = np.stack([cols, rows], axis=-1).astype(np.float64)
    pa, pg = xy[a_cells], xy[g_cells]  # (b, Ka, 2), (b, Kg, 2)
    d = np.sqrt(((pa[:, :, None] - pg[:, None, :]) ** 2).sum(axis=-1))  # (b, Ka, Kg)
    valid = a_valid[:, :, None] & g_valid[:, None, :]
    near_goal = np.where(valid, d, np.inf).min(axis=2)  # per current cell
    near_thread = np.where(valid, d, np.inf).min(axis=1)  # per goal cell
    b = np.arange(ok.sum())
    pick[ok] = a_cells[b, np.where(a_valid, near_goal, -np.inf).argmax(axis=1)]
    place[ok] = g_cells[b, np.where(g_valid, near_thread, -np.inf).argmax(axis=1)]
    return pick, place


def heuristic_move(current: np.ndarray, goal: np.ndarray, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The heuristic's move as a CNN's would be decoded: rasters current, goal (B, R, R) and
    states (B, n, 2) -> node (B,) (-1: nothing to pick) and target (B, 2)."""
    pick, place = heuristic_action(current, goal)
    B, R = len(states), np.shape(current)[-1]
    maps = np.zeros((B, 2, R * R))
    rows = np.flatnonzero(pick >= 0)
    maps[rows, 0, pick[rows]] = maps[rows, 1, place[rows]] = 1.0
    node, target = decode(maps.reshape(B, 2, R, R), states)
    node[pick < 0] = -1
    return node, target


def heuristic(backend: Backend, tasks: Tasks, *, resolution: int = 48) -> np.ndarray:
    """Scores (T,) of the heuristic (`heuristic_move`) playing every move on the backend's views."""
    state, goal_view = tasks.start, backend.observe(tasks.goal, resolution)
    for _ in range(tasks.moves):
        state = backend.apply(state, *heuristic_move(backend.observe(state, resolution), goal_view, state))
    return task_score(state, tasks.start, tasks.goal)


def _cells(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices of each row's nonzero cells, padded: mask (b, C) -> (b, K) int64, (b, K) bool."""
    counts = mask.sum(axis=1)
    K = int(counts.max())
    order = np.argsort(~mask, axis=1, kind="stable")[:, :K]
    return order, np.arange(K)[None, :] < counts[:, None]


def random_policy(backend: Backend, tasks: Tasks, *, seed: int, resolution: int = 48, index=None) -> np.ndarray:
    """Scores (T,) of a policy that picks a random node and places it at a random cell centre.

    Task t draws from its own generator seeded by (seed, index[t]) (index defaults to
    0..T-1), so a split of the tasks that passes their indices gives the same scores.
    """
    T, n = len(tasks), backend.n_nodes
    index = np.arange(T) if index is None else np.asarray(index)
    draws = [np.random.default_rng([seed, int(t)]) for t in index]
    state = tasks.start
    for _ in range(tasks.moves):
        state = backend.apply(state, *_random_action(draws, n, resolution))
    return task_score(state, tasks.start, tasks.goal)


def _random_action(draws: list[np.random.Generator], n: int, resolution: int) -> tuple[np.ndarray, np.ndarray]:
    """Per task generator: a uniformly random node (B,) and the centre of a uniformly random cell (B, 2)."""
    node = np.array([g.integers(n) for g in draws])
    cells = np.array([g.integers(resolution, size=2) for g in draws])
    return node, cell_to_point(cells[:, 0], cells[:, 1], resolution)


def oracle(backend: Backend, tasks: Tasks) -> np.ndarray:
    """Scores (T,) of replaying the moves that made each goal.

    For one-move tasks: pick the moved node and place it at its position in the goal.
    """
    if tasks.moves == 1:
        rows = np.arange(len(tasks))
        node = tasks.nodes[:, 0]
        return task_score(backend.apply(tasks.start, node, tasks.goal[rows, node]), tasks.start, tasks.goal)
    state = tasks.start
    for k in range(tasks.moves):
        state = backend.apply(state, tasks.nodes[:, k], tasks.targets[:, k])
    return task_score(state, tasks.start, tasks.goal)


def oracle_in_cells(backend: Backend, tasks: Tasks, *, resolution: int = 48) -> np.ndarray:
    """Scores (T,) of the generating moves pushed through the CNN's action space.

    Each pick is the centre of the cell holding the moved node (snapped to the nearest
    node, as a CNN's pick is) and each place is the centre of the target's cell: the best
    a policy can do by imitating how the goal was made.
    """
    state = tasks.start
    rows = np.arange(len(tasks))
    for k in range(tasks.moves):
        node = tasks.nodes[:, k]
        target = tasks.goal[rows, node] if tasks.moves == 1 else tasks.targets[:, k]
        pick_maps = np.zeros((len(tasks), 2, resolution, resolution))
        pr, pc = point_to_cell(state[rows, node], resolution)
        tr, tc = point_to_cell(target, resolution)
        pick_maps[rows, 0, pr, pc] = 1.0
        pick_maps[rows, 1, tr, tc] = 1.0
        picked, placed = decode(pick_maps, state)
        state = backend.apply(state, picked, placed)
    return task_score(state, tasks.start, tasks.goal)


def closed_loop_baselines(backend: Backend, tasks: Tasks, *, actions: int, seed: int, resolution: int = 48,
                          stop_below: float = 0.0) -> dict[str, np.ndarray]:
    """Per-action task scores (T, K) of the closed-loop baselines but the policy's envelope, on
    episodes of K = `actions` actions: name -> (T, K)."""
    T, n, rows = len(tasks), backend.n_nodes, np.arange(len(tasks))
    score = lambda state: task_score(state, tasks.start, tasks.goal, order_free=tasks.order_free)
    goal_view = backend.observe(tasks.goal, resolution)
    draws = [np.random.default_rng([seed, t]) for t in range(T)]
    goal = tasks.goal
    if tasks.order_free:  # the greedy oracle's node order: the one nearer the start
        flipped = np.flip(goal, axis=1)
        goal = np.where((distance(tasks.start, flipped) < distance(tasks.start, goal))[:, None, None], flipped, goal)
    states = {"heuristic": tasks.start, "random": tasks.start, "greedy_oracle": tasks.start}
    out = {name: np.empty((T, actions)) for name in states}
    active, mismatch = np.ones(T, bool), None
    for k in range(actions):
        view = backend.observe(states["heuristic"], resolution)
        seen = raster_mismatch(view, goal_view)
        active &= (seen > stop_below) & (True if mismatch is None else seen < mismatch)
        mismatch = seen
        node, target = heuristic_move(view, goal_view, states["heuristic"])
        states["heuristic"] = backend.apply(states["heuristic"], np.where(active, node, -1), target)
        states["random"] = backend.apply(states["random"], *_random_action(draws, n, resolution))
        far = np.sqrt(((states["greedy_oracle"] - goal) ** 2).sum(axis=-1)).argmax(axis=1)
        states["greedy_oracle"] = backend.apply(states["greedy_oracle"], far, goal[rows, far])
        for name, state in states.items():
            out[name][:, k] = score(state)
    return out
