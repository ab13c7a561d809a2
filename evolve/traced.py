"""The traced policy (`PolicyConfig.checks` = k > 0): CNN picks on the traced thread, checked on a model.

Before each action both rasters are traced into lines of n points (`mjthread.trace`), which
correspond point by point one way round or the other. For each way round the `shift` input map
holds, on every thread cell, the distance from the cell to its counterpart on the goal line;
the CNN's pick map over the thread cells then names its k best cells, each a move of that cell's
point onto its counterpart. A kinematic model of the thread predicts every such move from the
traced line, and the move whose prediction lies nearest the goal line is taken, none if no move
beats staying (the policy's stop). The place map is not used. Everything it sees is the two
rasters; the model is the kinematic thread, which on the kinematic backend is the world itself.
"""

from __future__ import annotations

import numpy as np

from evolve.policy import PolicyConfig, cnn_forward, input_maps
from mjthread.backends.base import apply_unique
from mjthread.geometry import SNAP_RADIUS, cell_to_point, snap_pick
from mjthread.trace import counterparts, nearness, trace


def traced_move(kernels, policy: PolicyConfig, views: np.ndarray, goal_view: np.ndarray, goal_lines: np.ndarray,
                states: np.ndarray, model, device="cpu") -> tuple[np.ndarray, np.ndarray]:
    """The checked move of P policies on T tasks: views (P, T, R, R), or (T, R, R) shared;
    goal_view (T, R, R); goal_lines (T, n, 2) traced; states (P, T, n, 2) -> node (P*T,), target (P*T, 2)."""
    P, T, n = states.shape[:3]
    R, B, rows = goal_view.shape[-1], P * T, np.arange(P * T)
    per_task = lambda a: np.broadcast_to(a, (P, T, *a.shape[-2:])).reshape(B, *a.shape[-2:])  # (P, T) or (T) leading
    lines, fractions = trace(views.reshape(-1, R, R), n)
    point, shifts = counterparts(fractions.reshape(views.shape), goal_lines)
    lines, goal = per_task(lines.reshape(*views.shape[:-2], n, 2)), per_task(goal_lines)
    mask, point = per_task(fractions.reshape(views.shape) >= 0).reshape(B, -1), per_task(point).reshape(B, -1)
    best, node, target = nearness(lines, goal), np.full(B, -1), np.zeros((B, 2))
    for shift, way in zip(shifts, (goal, goal[:, ::-1])):
        maps = cnn_forward(kernels, input_maps(views, goal_view, policy.inputs, shift=shift), device=device,
                           activation=policy.activation)[:, :, 0].cpu().numpy().reshape(B, R * R)
        scores = np.where(mask, maps, -np.inf)
        cells = np.argpartition(-scores, policy.checks - 1, axis=1)[:, :policy.checks]  # the k best, in no order
        for cell in cells.T:
            place = way[rows, point[rows, cell]]
            cost = nearness(apply_unique(model, lines, point[rows, cell], place)[0], goal)
            better = mask[rows, cell] & (cost < best)
            best[better], target[better] = cost[better], place[better]
            pick = cell_to_point(cell[better] // R, cell[better] % R, R)
            node[better] = snap_pick(states.reshape(B, n, 2)[better], pick, SNAP_RADIUS)
    return node, target
