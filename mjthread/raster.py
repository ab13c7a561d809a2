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
    resolution = validate.positive_int(resolution, "resolution")
    arr = np.asarray(states, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-1] != 2:
        raise ValueError(f"states must have shape (..., n, 2), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("states contains NaN or infinite values")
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
