"""Writing and reading back videos (MP4 through mediapy and the ffmpeg of imageio-ffmpeg, or GIF)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import numpy as np

from mjthread import validate
from mjthread.files import atomic_path

FORMATS = (".mp4", ".gif")
"""File extensions `write_video` understands."""
FPS = (0.1, 1000.0)
"""The frame rates `write_video` writes, frames per second (ffmpeg refuses rates near 0)."""


def _ffmpeg():
    import imageio_ffmpeg
    import mediapy

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    return mediapy


def write_video(path: str | os.PathLike, frames: Sequence[np.ndarray], *, fps: float = 20.0) -> int:
    """Write RGB frames (each (H, W, 3) uint8, all the same size) as MP4 (H.264) or GIF.

    The format follows the extension. Written atomically. Returns the number of frames.
    H.264 needs even sides: odd frames are padded by one black row or column.
    """
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"video file {path} must end in {' or '.join(FORMATS)}")
    if not frames:
        raise ValueError("write_video needs at least one frame")
    validate.number(fps, "fps", *FPS)
    stack = np.stack([np.asarray(f, dtype=np.uint8) for f in frames])
    if stack.ndim != 4 or stack.shape[-1] != 3:
        raise ValueError(f"frames must be (H, W, 3) RGB images, got {stack.shape[1:]}")
    if path.suffix.lower() == ".mp4":
        pad = ((0, 0), (0, stack.shape[1] % 2), (0, stack.shape[2] % 2), (0, 0))
        stack = np.pad(stack, pad)
    mediapy = _ffmpeg()
    codec = "gif" if path.suffix.lower() == ".gif" else "h264"
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path, suffix=path.suffix.lower()) as tmp:
        mediapy.write_video(tmp, stack, fps=fps, codec=codec)
    return len(stack)


def video_info(path: str | os.PathLike) -> tuple[int, int, int]:
    """(frames, width, height) of a video file, read back with imageio-ffmpeg."""
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    count = sum(1 for _ in reader)
    width, height = meta["size"]
    return count, width, height
