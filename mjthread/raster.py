"""Direct rasterisation: the only place a state becomes a binary grid image."""

from __future__ import annotations

import numpy as np

from mjthread import validate
from mjthread.geometry import RESOLUTION, point_to_cell


def rasterize(states: np.ndarray, resolution: int = RESOLUTION) -> np.ndarray:
    """Binary images of thread states: (..., n, 2) -> (..., R, R) uint8 in {0, 1}.

    A cell is 1 iff at least one node lies in it (grid convention in `mjthread.geometry`).
    With node spacing <= one cell the image of a thread is 8-connected.
    """
    resolution = validate.positive_int(resolution, "resolution")
    arr = np.asarray(states, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-1] != 2:
        raise ValueError(f"states must have shape (..., n, 2), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("states contains NaN or infinite values")
    lead, n = arr.shape[:-2], arr.shape[-2]
    flat = arr.reshape(-1, n, 2)
    row, col = point_to_cell(flat, resolution)
    images = np.zeros((flat.shape[0], resolution * resolution), dtype=np.uint8)
    images[np.arange(flat.shape[0])[:, None], row * resolution + col] = 1
    return images.reshape(*lead, resolution, resolution)
