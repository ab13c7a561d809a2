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
from mjthread import make_backend
from mjthread.backends.kinematic import KinematicBackend
from mjthread.geometry import SNAP_RADIUS, cell_to_point, snap_pick
from mjthread.trace import nearness, trace


def thread_model(backend) -> KinematicBackend:
    """The model the checks predict with: the backend itself if kinematic, else the kinematic thread of as many nodes."""
    return backend if isinstance(backend, KinematicBackend) else make_backend("kinematic", n_nodes=backend.n_nodes)


def traced_move(kernels, policy: PolicyConfig, views: np.ndarray, goal_view: np.ndarray, goal_lines: np.ndarray,
                states: np.ndarray, model, device="cpu") -> tuple[np.ndarray, np.ndarray]:
    """The checked move of P policies on T tasks: views (P, T, R, R), or (T, R, R) shared;
    goal_view (T, R, R); goal_lines (T, n, 2) traced; states (P, T, n, 2) -> node (P*T,), target (P*T, 2)."""
    P, T, n = states.shape[:3]
    R, B = goal_view.shape[-1], P * T
    lines, fractions = trace(views.reshape(-1, R, R), n)
    lines = np.broadcast_to(lines.reshape(*views.shape[:-2], n, 2), (P, T, n, 2)).reshape(B, n, 2)
    fractions = fractions.reshape(views.shape)
    goal = np.broadcast_to(goal_lines, (P, T, n, 2)).reshape(B, n, 2)
    on = fractions >= 0
    point = np.where(on, np.rint(fractions * (n - 1)), 0).astype(np.int64)  # (..., R, R) line point of each cell
    centres = cell_to_point(*np.meshgrid(np.arange(R), np.arange(R), indexing="ij"), R)
    best, node, target = nearness(lines, goal), np.full(B, -1), np.zeros((B, 2))
    rows = np.arange(B)
    for way in (goal_lines, goal_lines[:, ::-1]):
        counterpart = np.take_along_axis(np.broadcast_to(way, (*views.shape[:-2], n, 2)).reshape(-1, n, 2),
                                         point.reshape(-1, R * R)[..., None], axis=1).reshape(*views.shape, 2)
        shift = np.where(on, np.linalg.norm(centres - counterpart, axis=-1), 0.0) / 2.0
        maps = cnn_forward(kernels, input_maps(views, goal_view, policy.inputs, shift=shift), device=device,
                           activation=policy.activation)[:, :, 0].cpu().numpy().reshape(B, R * R)
        mask = np.broadcast_to(on, (P, T, R, R)).reshape(B, R * R)
        scores = np.where(mask, maps, -np.inf)
        cells = scores.argmax(axis=1)[:, None] if policy.checks == 1 else np.argsort(-scores, axis=1, kind="stable")[:, :policy.checks]
        way = np.broadcast_to(way, (P, T, n, 2)).reshape(B, n, 2)
        for cell in cells.T:
            k = np.broadcast_to(point, (P, T, R, R)).reshape(B, R * R)[rows, cell]
            place = way[rows, k]
            cost = nearness(model.apply(lines, k, place), goal)
            better = mask[rows, cell] & (cost < best)
            best[better], target[better] = cost[better], place[better]
            node[better] = snap_pick(states.reshape(B, n, 2)[better], cell_to_point(cell[better] // R, cell[better] % R, R),
                                     SNAP_RADIUS)
    return node, target
