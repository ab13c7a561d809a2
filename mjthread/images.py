"""Pictures of a thread as rasters, and drawn lines as threads.

`read_image` turns a PNG or JPEG of any size, spanning the table, into the binary R x R raster a
policy sees; `write_image` writes a raster back. `image_line` traces a one-stroke drawing into a
thread of n nodes at the backend's spacing (the drawn line thinned to one pixel, walked from end
to end, smoothed and walked again in steps of exactly one spacing), with its fit error and how far
its length is from the thread's.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from mjthread import validate
from mjthread.files import regular_file
from mjthread.geometry import RESOLUTION, cell_to_point, point_to_cell
from mjthread.trace import Trace

MAX_SIDE = 4096
"""The largest image side read, pixels."""
COVER = 0.25
"""A cell is on the thread where its share of thread pixels is at least this fraction of the densest cell's."""
THREAD_SIDES = ("auto", "dark", "bright")
"""Which side of the grey threshold the thread is on: "auto" takes the side covering less of the image."""
LINE_RESOLUTION = 4 * RESOLUTION
"""Cells per side of the raster a drawn line is traced on (finer than the policy's, for a smooth line)."""
MAX_LENGTH_MISMATCH = 0.25
"""A drawn line more than this fraction shorter or longer than the thread is refused."""


class ImageError(ValueError):
    """An image file cannot be used; the message names it."""


def read_image(path: str | os.PathLike, *, resolution: int = RESOLUTION, threshold: float = 0.5,
               thread: str = "auto") -> np.ndarray:
    """The thread in a picture of the table: a PNG or JPEG of any size up to MAX_SIDE a side (the image spans
    the field, stretched if it is not square) -> (R, R) uint8 in {0, 1}.

    Colour becomes grey (transparency: opaque is bright); a pixel is on the thread on `thread`'s side of
    `threshold` (grey in [0, 1]: "dark" below it, "bright" at or above it, "auto" the side covering less);
    a cell is on where its share of thread pixels is at least COVER times the densest cell's. ImageError
    naming the file when it is not an image, too large, or shows no thread (or nothing but thread)."""
    resolution = validate.integer(resolution, "resolution", 8, 1024)
    threshold = validate.number(threshold, "threshold", 0.0, 1.0)
    validate.choice(thread, "thread", THREAD_SIDES)
    ink = _ink(_grey(path), threshold, thread)
    cover = _pool(ink, resolution)
    raster = (cover > 0) & (cover >= COVER * cover.max())
    if not raster.any():
        raise ImageError(f"image {path}: no thread in it (no pixel on the {thread} side of threshold {threshold:g})")
    if raster.all():
        raise ImageError(f"image {path}: the whole image is thread; draw the thread on a plain background")
    return raster.astype(np.uint8)


def write_image(path: str | os.PathLike, raster: np.ndarray) -> None:
    """Write a binary raster (R, R) as a PNG, the thread black on white (atomically); `read_image` reads it back."""
    from mjthread.files import write_image as write_rgb

    arr = np.asarray(raster)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.size == 0 or not np.isin(arr, (0, 1)).all():
        raise ValueError(f"raster must be a square (R, R) array of 0 and 1, got shape {arr.shape}")
    grey = np.where(arr != 0, 0, 255).astype(np.uint8)
    write_rgb(path, np.repeat(grey[:, :, None], 3, axis=2))


@dataclasses.dataclass(frozen=True)
class ImageLine:
    """A drawn line as a thread."""

    state: np.ndarray
    """The thread, (n, 2): nodes one spacing apart along the drawn line, centred on it."""
    fit_error: float
    """Mean distance (field units) from the drawn line's pixels to the thread."""
    length_ratio: float
    """The drawn line's length over the thread's (1: the same length)."""


def image_line(path: str | os.PathLike, n_nodes: int, spacing: float, *, threshold: float = 0.5,
               thread: str = "auto") -> ImageLine:
    """The one-stroke line drawn in an image (see `read_image`) as a thread of `n_nodes` at `spacing`.

    ImageError naming the file when the drawing is not one piece, or is more than MAX_LENGTH_MISMATCH
    shorter or longer than the thread, or the thread laid along it leaves the field."""
    ink = read_image(path, resolution=LINE_RESOLUTION, threshold=threshold, thread=thread)
    raster = _thin(ink)
    pieces = _pieces(raster)
    if pieces != 1:
        raise ImageError(f"image {path}: the drawing is {pieces} separate pieces; draw the thread as one stroke")
    walk = Trace(raster)
    _, first = np.unique(walk.fraction, return_index=True)  # cells the walk passed by share a visited cell's fraction
    cells = walk.xy[first].astype(int)
    drawn = _reach(_smooth(cell_to_point(cells[:, 0], cells[:, 1], LINE_RESOLUTION)), ink, ink.sum() / (2 * len(cells)))
    length, wanted = float(np.linalg.norm(np.diff(drawn, axis=0), axis=1).sum()), (n_nodes - 1) * spacing
    ratio = length / wanted
    if abs(ratio - 1) > MAX_LENGTH_MISMATCH:
        raise ImageError(f"image {path}: the drawn line is {length:.2f} long, the thread {wanted:.2f} "
                         f"({abs(ratio - 1):.0%} {'longer' if ratio > 1 else 'shorter'}; at most {MAX_LENGTH_MISMATCH:.0%} allowed)")
    state = _chords(drawn, n_nodes, spacing)
    if np.abs(state).max() > 1.0:
        raise ImageError(f"image {path}: the thread laid along the drawn line leaves the field (draw it farther from the edge)")
    pixels = cell_to_point(*np.nonzero(raster), LINE_RESOLUTION)
    dense = _densify(state, 8)
    error = float(np.sqrt(((pixels[:, None] - dense[None]) ** 2).sum(-1)).min(1).mean())
    return ImageLine(state, error, ratio)


def _grey(path) -> np.ndarray:
    """The image in `path` as grey levels in [0, 1], (H, W) float64."""
    import mediapy
    from PIL import Image, UnidentifiedImageError

    path = regular_file(path, "image ", ImageError)
    try:
        with Image.open(path) as probe:  # the header only: the size is checked before the pixels are decoded
            width, height = probe.size
        if max(width, height) > MAX_SIDE:
            raise ImageError(f"image {path} is {width} x {height} pixels; at most {MAX_SIDE} a side")
        pixels = np.asarray(mediapy.read_image(path))
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        if isinstance(exc, ImageError):
            raise
        raise ImageError(f"image {path} is not a PNG or JPEG image ({type(exc).__name__})") from None
    top = 1.0 if pixels.dtype.kind == "b" else (np.iinfo(pixels.dtype).max if pixels.dtype.kind in "ui" else 1.0)
    values = pixels.astype(np.float64) / top
    if values.ndim == 2:
        return values
    if values.shape[-1] in (2, 4) and values[..., -1].min() < values[..., -1].max():  # transparency: opaque is bright
        return values[..., -1]
    colour = values[..., :3] if values.shape[-1] >= 3 else values[..., :1]
    return colour @ np.array([0.299, 0.587, 0.114]) if colour.shape[-1] == 3 else colour[..., 0]


def _ink(grey: np.ndarray, threshold: float, thread: str) -> np.ndarray:
    """Thread pixels, (H, W) bool."""
    dark = grey < threshold
    if thread == "auto":
        thread = "dark" if dark.sum() <= dark.size - dark.sum() else "bright"
    return dark if thread == "dark" else ~dark


def _pool(ink: np.ndarray, resolution: int) -> np.ndarray:
    """The share of thread pixels in each cell of an R x R grid over the image, (R, R) (every cell holds
    at least one pixel, so images smaller than the grid work too)."""
    H, W = ink.shape
    total = np.zeros((H + 1, W + 1))
    total[1:, 1:] = ink.cumsum(0).cumsum(1)
    def edges(size):
        low = np.floor(np.arange(resolution) * size / resolution).astype(int)
        return low, np.maximum(low + 1, np.ceil(np.arange(1, resolution + 1) * size / resolution).astype(int))

    (r0, r1), (c0, c1) = edges(H), edges(W)
    area = (r1 - r0)[:, None] * (c1 - c0)[None]
    return (total[r1][:, c1] - total[r0][:, c1] - total[r1][:, c0] + total[r0][:, c0]) / area


def _thin(raster: np.ndarray) -> np.ndarray:
    """Zhang-Suen thinning: a binary raster (R, R) reduced to lines one cell wide, (R, R) uint8."""
    image = np.pad(raster.astype(bool), 1)
    while True:
        changed = False
        for step in (0, 1):
            p = [np.roll(np.roll(image, -dr, 0), -dc, 1) for dr, dc in
                 ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))]  # P2 .. P9, clockwise from north
            neighbours = sum(q.astype(int) for q in p)
            transitions = sum((~p[k] & p[(k + 1) % 8]).astype(int) for k in range(8))
            first = (p[0] & p[2] & p[4]) if step == 0 else (p[0] & p[2] & p[6])
            second = (p[2] & p[4] & p[6]) if step == 0 else (p[0] & p[4] & p[6])
            remove = image & (neighbours >= 2) & (neighbours <= 6) & (transitions == 1) & ~first & ~second
            if remove.any():
                image &= ~remove
                changed = True
        if not changed:
            return image[1:-1, 1:-1].astype(np.uint8)


def _pieces(raster: np.ndarray) -> int:
    """8-connected pieces of a binary raster."""
    on = {tuple(c) for c in np.argwhere(raster).tolist()}
    count = 0
    while on:
        count += 1
        todo = [on.pop()]
        while todo:
            r, c = todo.pop()
            for cell in ((r + a, c + b) for a in (-1, 0, 1) for b in (-1, 0, 1)):
                if cell in on:
                    on.remove(cell)
                    todo.append(cell)
    return count


def _smooth(points: np.ndarray, window: int = 7) -> np.ndarray:
    """A moving average along a polyline (m, 2), shorter windows towards its ends: (m, 2)."""
    half = min(window // 2, (len(points) - 1) // 2)
    reach = np.minimum(np.minimum(np.arange(len(points)), np.arange(len(points))[::-1]), half)
    total = np.concatenate([[[0.0, 0.0]], np.cumsum(points, axis=0)])
    index = np.arange(len(points))
    return (total[index + reach + 1] - total[index - reach]) / (2 * reach + 1)[:, None]


def _reach(line: np.ndarray, ink: np.ndarray, half_width: float) -> np.ndarray:
    """A thinned line (m, 2) lengthened at each end to where the stroke ends, less its half width in
    cells (thinning eats into a stroke's ends): (m + 2, 2)."""
    R, cell = ink.shape[-1], 2.0 / ink.shape[-1]
    ends = []
    for end, inner in ((line[0], line[min(4, len(line) - 1)]), (line[-1], line[max(-5, -len(line))])):
        way = (end - inner) / max(np.linalg.norm(end - inner), 1e-12)
        steps = end + way * (cell / 4) * np.arange(1, 4 * R)[:, None]
        inside = (np.abs(steps) < 1.0).all(axis=1) & (ink[point_to_cell(steps, R)] != 0)
        out = int(np.argmin(inside)) if not inside.all() else len(inside)  # the first step off the stroke
        ends.append(end + way * max(0.0, out * cell / 4 - half_width * cell))
    return np.concatenate([ends[:1], line, ends[1:]])


def _densify(line: np.ndarray, per_segment: int) -> np.ndarray:
    """`per_segment` points along each segment of a polyline (m, 2): ((m - 1) * per_segment + 1, 2)."""
    t = np.linspace(0, 1, per_segment, endpoint=False)[None, :, None]
    inner = (line[:-1, None] * (1 - t) + line[1:, None] * t).reshape(-1, 2)
    return np.concatenate([inner, line[-1:]])


def _chords(line: np.ndarray, n: int, spacing: float) -> np.ndarray:
    """n points along a polyline (m, 2), each exactly `spacing` from the last, centred on it (extended
    straight past its ends where the thread is longer): (n, 2)."""
    ends = [(line[0] - line[min(4, len(line) - 1)]), (line[-1] - line[max(-5, -len(line))])]
    ends = [e / max(np.linalg.norm(e), 1e-12) for e in ends]
    reach = n * spacing
    path = np.concatenate([[line[0] + ends[0] * reach], line, [line[-1] + ends[1] * reach]])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    middle = reach + (arc[-2] - reach) / 2  # the drawn line's middle, along the extended path
    start = middle - (n - 1) * spacing / 2
    point = np.array([np.interp(start, arc, path[:, 0]), np.interp(start, arc, path[:, 1])])
    k = int(np.searchsorted(arc, start, side="right"))  # the next vertex ahead of the point
    out = [point]
    for _ in range(n - 1):
        while np.linalg.norm(path[k] - point) < spacing:
            k += 1
        a, b = path[k - 1], path[k]  # the circle of radius `spacing` round `point` meets segment a-b once, ahead
        d = b - a
        f = a - point
        qa, qb, qc = d @ d, 2 * f @ d, f @ f - spacing ** 2
        t = (-qb + np.sqrt(max(qb * qb - 4 * qa * qc, 0.0))) / (2 * qa)
        point = a + np.clip(t, 0.0, 1.0) * d
        out.append(point)
    return np.array(out)
