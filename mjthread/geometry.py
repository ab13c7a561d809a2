"""The field, its grid, and the distance metric between thread states.

The table is the square [-1, 1]^2 ("the field"). A grid of R x R cells covers it; cell
(row, col) spans x in [-1 + col*c, -1 + (col+1)*c) and y in (1 - (row+1)*c, 1 - row*c]
with c = 2/R, so that an image of the grid shows the table seen from above with +y up
(row 0 is the top edge y = +1, column 0 the left edge x = -1). Points on the far edges
are clamped into the last row or column. A cell's coordinate is its centre.

A thread state is an array of node positions, shape (n, 2), in field units; batches are
(..., n, 2).
"""

from __future__ import annotations

import numpy as np

FIELD_HALF = 1.0
"""The field is [-FIELD_HALF, FIELD_HALF]^2."""
RESOLUTION = 48
"""Cells per side of the paper's grid (the CNN's input and output maps)."""
MAX_DISTANCE = 2.0 * np.sqrt(2.0) * FIELD_HALF
"""The field's diagonal: no D between two states in the field reaches beyond it."""
MAX_RESOLUTION = 1024
"""The finest raster, cells per side."""
SNAP_RADIUS = 0.1
"""A pick snaps to the nearest node within this distance (1/20 of the field's side), else nothing is picked."""


def cell_size(resolution: int = RESOLUTION) -> float:
    """Side length of one cell of an R x R grid over the field: 2 / R (R an integer in 1..MAX_RESOLUTION)."""
    if isinstance(resolution, (bool, np.bool_)) or not isinstance(resolution, (int, np.integer)) or not 1 <= resolution <= MAX_RESOLUTION:
        raise ValueError(f"resolution must be an integer in 1..{MAX_RESOLUTION}, got {resolution!r}")
    return 2.0 * FIELD_HALF / resolution


def point_to_cell(points: np.ndarray, resolution: int = RESOLUTION) -> tuple[np.ndarray, np.ndarray]:
    """Grid cell of each point: points (..., 2) -> (row, col), each (...,) int64 in [0, R)."""
    points = np.asarray(points, dtype=np.float64)
    c = cell_size(resolution)
    col = np.floor((points[..., 0] + FIELD_HALF) / c).astype(np.int64)
    row = np.floor((FIELD_HALF - points[..., 1]) / c).astype(np.int64)
    return np.clip(row, 0, resolution - 1), np.clip(col, 0, resolution - 1)


def cell_to_point(row: np.ndarray, col: np.ndarray, resolution: int = RESOLUTION) -> np.ndarray:
    """Centre of each cell: row, col (...,) int -> points (..., 2) float64."""
    c = cell_size(resolution)
    x = -FIELD_HALF + (np.asarray(col, dtype=np.float64) + 0.5) * c
    y = FIELD_HALF - (np.asarray(row, dtype=np.float64) + 0.5) * c
    return np.stack([x, y], axis=-1)


def snap_pick(states: np.ndarray, points: np.ndarray, snap: float = SNAP_RADIUS) -> np.ndarray:
    """The node a pick at `points` grasps: the nearest one, or -1 if it is farther than `snap`.

    states (..., n, 2), points (..., 2) -> node (...,) int64. The one pick rule of the
    project: the CNN's decoder, the baselines and ThreadEnv all go through it.
    """
    states = np.asarray(states, dtype=np.float64)
    gap = np.sqrt(((states - np.asarray(points, dtype=np.float64)[..., None, :]) ** 2).sum(axis=-1))
    node = gap.argmin(axis=-1)
    nearest = np.take_along_axis(gap, node[..., None], axis=-1)[..., 0]
    return np.where(nearest <= snap, node, -1).astype(np.int64)


def distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Mean Euclidean distance between corresponding nodes: (..., n, 2) x2 -> (...,)."""
    a, b = _states(a, "distance: a"), _states(b, "distance: b")
    if a.shape[-2:] != b.shape[-2:]:
        raise ValueError(f"distance: a {a.shape} and b {b.shape} must both be (..., n, 2) with the same n")
    try:
        np.broadcast_shapes(a.shape, b.shape)
    except ValueError:
        raise ValueError(f"distance: the batches of a {a.shape[:-2]} and b {b.shape[:-2]} do not match") from None
    return np.sqrt(((a - b) ** 2).sum(axis=-1)).mean(axis=-1)


def order_free_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smaller of D(a, b) and D(a, b with its nodes in reverse order): (..., n, 2) x2 -> (...,).

    A binary raster does not show which end of a thread is which; this distance does not either.
    """
    return np.minimum(distance(a, b), distance(a, np.flip(np.asarray(b), axis=-2)))


def task_score(final: np.ndarray, start: np.ndarray, goal: np.ndarray, *, order_free: bool = False) -> np.ndarray:
    """The paper's score D(final, goal) / D(start, goal): 0 perfect, 1 no improvement, >1 worse.

    All three are (..., n, 2); returns (...,). Not clipped. `order_free`: with
    `order_free_distance` for D (the score of goals not made by moves from the start). A task
    whose start and goal are identical (D(start, goal) = 0) has no score: ValueError.
    """
    final, start, goal = (_states(x, name) for x, name in ((final, "final"), (start, "start"), (goal, "goal")))
    for name, arr in (("start", start), ("goal", goal)):
        if arr.shape[-2] != final.shape[-2]:
            raise ValueError(f"{name} has {arr.shape[-2]} nodes per thread but final has {final.shape[-2]}")
        try:
            np.broadcast_shapes(final.shape[:-2], start.shape[:-2], arr.shape[:-2])
        except ValueError:
            raise ValueError(f"{name} batch {arr.shape[:-2]} does not match final's {final.shape[:-2]} "
                             f"and start's {start.shape[:-2]}") from None
    if not isinstance(order_free, (bool, np.bool_)):
        raise ValueError(f"order_free must be true or false, got {order_free!r}")
    d = order_free_distance if order_free else distance
    initial = d(start, goal)
    if (initial == 0).any():
        raise ValueError("start and goal are identical (D(start, goal) = 0) in some task: its score is undefined")
    return d(final, goal) / initial


def _states(value, name: str) -> np.ndarray:
    """Real, finite (..., n, 2) node positions as float64, or one ValueError naming the argument."""
    if np.iscomplexobj(value):
        raise ValueError(f"{name} must hold real numbers, got complex values")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array of node positions (..., n, 2)") from None
    if arr.ndim < 2 or arr.shape[-1] != 2 or arr.shape[-2] < 2:
        raise ValueError(f"{name} must have shape (..., n, 2) with n >= 2, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def segment_lengths(states: np.ndarray) -> np.ndarray:
    """Distance between neighbouring nodes: (..., n, 2) -> (..., n-1)."""
    d = np.diff(np.asarray(states, dtype=np.float64), axis=-2)
    return np.sqrt((d ** 2).sum(axis=-1))


def turning_angles(states: np.ndarray) -> np.ndarray:
    """Angle (radians, in [0, pi]) between adjacent segments at each interior node.

    (..., n, 2) -> (..., n-2). A zero-length segment has no direction: the angles at its
    two ends are 0.
    """
    d = np.diff(np.asarray(states, dtype=np.float64), axis=-2)
    a, b = d[..., :-1, :], d[..., 1:, :]
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    dot = (a * b).sum(axis=-1)
    return np.arctan2(np.abs(cross), dot)
