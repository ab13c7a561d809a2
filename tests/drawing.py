"""One-stroke line drawings of threads, as a user's picture of a goal would be."""

import numpy as np

from mjthread.files import write_image
from mjthread.render import blank, draw_thread


def drawing(points: np.ndarray, size: int, width: float, *, ink=(0, 0, 0), paper=(255, 255, 255)) -> np.ndarray:
    """A (size, size, 3) uint8 picture of the polyline `points` (m, 2) in field coordinates, `width` pixels wide."""
    return draw_thread(blank(size, paper), points, ink, width)


def write_drawing(path, points: np.ndarray, size: int = 480, width: float = 6.0, **colours) -> str:
    write_image(path, drawing(points, size, width, **colours))
    return str(path)
