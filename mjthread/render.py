"""Pictures of threads for people (not for the CNN): pure numpy, no OpenGL needed.

Images are (H, W, 3) uint8 RGB. A panel shows the field [-1, 1]^2 seen from above, +y up,
in the same orientation as the rasters (row 0 is y = +1).
"""

from __future__ import annotations

import numpy as np

from mjthread.geometry import FIELD_HALF

BACKGROUND = (24, 24, 32)
"""Panel background colour (the table)."""
START = (235, 235, 235)
"""Colour of a start state (white, as in the paper's Figure 1)."""
GOAL = (60, 200, 90)
"""Colour of a goal state (green)."""
ECHO = (200, 60, 60)
"""Colour of an earlier state shown for reference (red, as in the paper's Figure 4)."""
MARK = (255, 105, 180)
"""Colour of a map's peak and of a pick or place marker (pink, as in Figure 4)."""


def to_pixels(points: np.ndarray, size: int) -> np.ndarray:
    """Field coordinates (..., 2) -> continuous pixel coordinates (..., 2) as (row, col)."""
    points = np.asarray(points, dtype=np.float64)
    scale = size / (2.0 * FIELD_HALF)
    return np.stack([(FIELD_HALF - points[..., 1]) * scale, (points[..., 0] + FIELD_HALF) * scale], axis=-1)


def blank(size: int, color=BACKGROUND) -> np.ndarray:
    """An empty panel, (size, size, 3) uint8."""
    return np.broadcast_to(np.asarray(color, dtype=np.uint8), (size, size, 3)).copy()


def draw_thread(image: np.ndarray, state: np.ndarray, color, width: float = 2.0) -> np.ndarray:
    """Draw one thread state (n, 2) as a polyline of the given pixel width onto a square image, in place."""
    size = image.shape[0]
    pix = to_pixels(state, size)
    seg = np.diff(pix, axis=0)
    samples = max(2, int(np.ceil(np.sqrt((seg ** 2).sum(axis=1)).max(initial=0.0) * 2)) + 1)
    t = np.linspace(0.0, 1.0, samples)[None, :, None]
    points = (pix[:-1, None, :] + t * seg[:, None, :]).reshape(-1, 2) if len(pix) > 1 else pix
    _stamp(image, points, color, width / 2.0)
    return image


def line_drawing(points: np.ndarray, size: int, width: float, *, ink=(0, 0, 0), paper=(255, 255, 255)) -> np.ndarray:
    """A picture of a line drawn on the table, as a user would draw a goal: the polyline `points` (m, 2),
    `width` pixels wide, on a square picture `size` pixels a side: (size, size, 3) uint8."""
    return draw_thread(blank(size, paper), points, ink, width)


def draw_marker(image: np.ndarray, point, color, radius: float = 4.0) -> np.ndarray:
    """Draw a ring (a marked position, e.g. a pick or place) at a field point, in place."""
    size = image.shape[0]
    centre = to_pixels(np.asarray(point, dtype=np.float64), size)
    angles = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
    ring = centre + radius * np.stack([np.sin(angles), np.cos(angles)], axis=1)
    _stamp(image, ring, color, 1.0)
    return image


def task_panel(start: np.ndarray, goal: np.ndarray, size: int = 192, current: np.ndarray | None = None) -> np.ndarray:
    """One task: start (white) and goal (green); with `current`, start is the red echo."""
    image = blank(size)
    width = max(1.5, size / 96)
    draw_thread(image, goal, GOAL, width)
    if current is None:
        draw_thread(image, start, START, width)
    else:
        draw_thread(image, start, ECHO, width * 0.6)
        draw_thread(image, current, START, width)
    return image


def heatmap(values: np.ndarray, size: int, *, mark: bool = True) -> np.ndarray:
    """An output map (R, R) as a panel (size, size, 3): lighter green = higher, ring on the argmax."""
    values = np.asarray(values, dtype=np.float64)
    R = values.shape[0]
    low = values.min()
    level = np.sqrt(np.clip((values - low) / max(values.max() - low, 1e-30), 0.0, 1.0))
    index = np.arange(size) * R // size
    level = level[index][:, index, None]
    dark, light = np.array(BACKGROUND, float), np.array([200, 255, 200], float)
    image = (dark + level * (light - dark)).astype(np.uint8)
    if mark:
        row, col = np.unravel_index(int(values.argmax()), values.shape)
        c = 2.0 / R
        draw_marker(image, (-1.0 + (col + 0.5) * c, 1.0 - (row + 0.5) * c), MARK, radius=max(3.0, size / 40))
    return image


def kernel_image(kernel: np.ndarray, scale: int = 4) -> np.ndarray:
    """A kernel (k, k) with values in [-1, 1]: red for negative, green for positive, black at 0."""
    k = np.clip(np.asarray(kernel, dtype=np.float64), -1.0, 1.0)
    image = np.zeros(k.shape + (3,))
    image[..., 0] = np.clip(-k, 0, 1) * 255
    image[..., 1] = np.clip(k, 0, 1) * 255
    return np.repeat(np.repeat(image.astype(np.uint8), scale, axis=0), scale, axis=1)


def caption(image: np.ndarray, text: str, height: int = 22, color=(230, 230, 230)) -> np.ndarray:
    """The image with a bar of text under it."""
    from PIL import Image, ImageDraw, ImageFont

    bar = Image.new("RGB", (image.shape[1], height), (0, 0, 0))
    try:
        font = ImageFont.load_default(size=max(8, height - 8))
    except TypeError:  # Pillow without FreeType
        font = ImageFont.load_default()
    ImageDraw.Draw(bar).text((4, 2), text, fill=color, font=font)
    return np.concatenate([image, np.asarray(bar)], axis=0)


def grid(panels: list[np.ndarray], columns: int, gap: int = 4, color=(0, 0, 0)) -> np.ndarray:
    """Tile equally sized panels (h, w, 3) into one image, `columns` per row."""
    if not panels:
        raise ValueError("grid needs at least one panel")
    h, w = panels[0].shape[:2]
    rows = -(-len(panels) // columns)
    out = np.empty((rows * h + (rows + 1) * gap, columns * w + (columns + 1) * gap, 3), dtype=np.uint8)
    out[:] = color
    for i, panel in enumerate(panels):
        r, c = divmod(i, columns)
        y, x = gap + r * (h + gap), gap + c * (w + gap)
        out[y:y + h, x:x + w] = panel
    return out


def _stamp(image: np.ndarray, points: np.ndarray, color, radius: float) -> None:
    """Paint discs of `radius` pixels centred on continuous pixel coordinates (P, 2)."""
    h, w = image.shape[:2]
    reach = int(np.ceil(radius))
    offsets = np.stack(np.meshgrid(np.arange(-reach, reach + 1), np.arange(-reach, reach + 1), indexing="ij"), -1).reshape(-1, 2)
    base = np.floor(points).astype(np.int64)
    cells = base[:, None, :] + offsets[None, :, :]
    centres = cells + 0.5
    near = ((centres - points[:, None, :]) ** 2).sum(axis=-1) <= max(radius, 0.75) ** 2  # >= 1/sqrt(2): a point's own pixel
    cells = cells[near]
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
    cells = cells[inside]
    image[cells[:, 0], cells[:, 1]] = np.asarray(color, dtype=np.uint8)
