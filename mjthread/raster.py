"""Direct rasterisation: the only place a state becomes a binary grid image."""

from __future__ import annotations

import numpy as np

from mjthread import validate
from mjthread.geometry import RESOLUTION, cell_size, point_to_cell


def rasterize(states: np.ndarray, resolution: int = RESOLUTION, *, segments: bool = False) -> np.ndarray:
    """Binary images of thread states: (..., n, 2) -> (..., R, R) uint8 in {0, 1}.

    A cell is 1 iff at least one node lies in it (grid convention in `mjthread.geometry`).
    With node spacing <= one cell the image of a thread is 8-connected. `segments=True`
    also marks the cells the segments between neighbouring nodes cross (sampled every half
    cell or closer), so that the thread stays connected at resolutions finer than its spacing.
    """
    resolution = validate.integer(resolution, "resolution", 1, validate.MAX_RESOLUTION)
    segments = validate.boolean(segments, "segments")
    if np.iscomplexobj(states):
        raise ValueError("states must hold real numbers, got complex values")
    arr = np.asarray(states, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-1] != 2 or arr.shape[-2] < 1:
        raise ValueError(f"states must have shape (..., n, 2) with n >= 1, got {arr.shape}")
    validate.in_field(arr)
    lead, n = arr.shape[:-2], arr.shape[-2]
    flat = arr.reshape(-1, n, 2)
    if segments and n > 1:
        longest = np.linalg.norm(np.diff(flat, axis=1), axis=-1).max(initial=0.0)
        steps = max(1, int(np.ceil(longest / (cell_size(resolution) / 2))))
        t = np.arange(steps)[:, None] / steps  # points a + t (b - a) along every segment, then the last node
        along = flat[:, :-1, None] + t * (flat[:, 1:, None] - flat[:, :-1, None])
        flat = np.concatenate([along.reshape(flat.shape[0], -1, 2), flat[:, -1:]], axis=1)
    row, col = point_to_cell(flat, resolution)
    images = np.zeros((flat.shape[0], resolution * resolution), dtype=np.uint8)
    images[np.arange(flat.shape[0])[:, None], row * resolution + col] = 1
    return images.reshape(*lead, resolution, resolution)


def distance_map(rasters: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Distance from every cell's centre to the nearest occupied cell's centre, in field units.

    rasters (..., R, R), nonzero = occupied -> (..., R, R) float32; 0 on occupied cells, and
    the field's diagonal (2 sqrt 2) everywhere for a raster with no occupied cell. Exact, by
    the separable squared-distance transform (rows, then columns), `chunk` rasters at a time.
    """
    rasters = np.asarray(rasters)
    R = rasters.shape[-1]
    flat = rasters.reshape(-1, R, R) != 0
    offsets = (np.arange(R)[:, None] - np.arange(R)[None, :]).astype(np.float32) ** 2  # (R, R): (i - a)^2
    out = np.empty(flat.shape, np.float32)
    for start in range(0, len(flat), chunk):
        occupied = flat[start:start + chunk]
        rows = np.where(occupied[:, :, None, :], offsets[None, None], np.inf).min(axis=-1)  # (c, a, j): min_b (j - b)^2
        out[start:start + chunk] = (offsets[None, :, :, None] + rows[:, None, :, :]).min(axis=2)  # min_a (i - a)^2 + rows
    out = np.sqrt(out) * (2.0 / R)
    out[~np.isfinite(out)] = 2.0 * np.sqrt(2.0)
    return out.reshape(rasters.shape)


def raster_mismatch(current: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Cells in exactly one of the two rasters over cells in either: (..., R, R) x2 -> (...,) in
    [0, 1] (0: the rasters agree). What the stop rule sees."""
    a, b = np.asarray(current) != 0, np.asarray(goal) != 0
    either = (a | b).sum(axis=(-2, -1))
    return (a ^ b).sum(axis=(-2, -1)) / np.maximum(either, 1)
