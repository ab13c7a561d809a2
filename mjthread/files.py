"""Atomic file output: write to a temporary file beside the target, then rename over it.

A crash or a full disk leaves either the old file or the new one, never half of either.
Input: `regular_file` checks that a path is a regular file before it is opened (a FIFO or a device would
hang the read); `read_json`, whose errors are one line naming the file.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import stat
import tempfile
from pathlib import Path

import numpy as np


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None):
    """Yield a temporary path in the target's folder; rename it onto `path` if the block succeeds.

    `suffix` (default: the target's) matters to writers that pick a format by extension.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise OSError(f"cannot write {path}: folder {folder} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix if suffix is not None else path.suffix, dir=folder)
    except OSError as exc:
        raise OSError(f"cannot write {path}: {exc.strerror or exc}") from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual permissions
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except OSError as exc:  # named by the file asked for, not the temporary one
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise OSError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def regular_file(path: str | os.PathLike, what: str = "", error: type = ValueError) -> Path:
    """`path` as a Path once it is known to be a regular file; else `error` in one line naming it after
    `what` (e.g. "policy file "): missing, unreadable, or a folder, FIFO or device."""
    try:
        mode = Path(path).stat().st_mode
    except OSError as exc:
        raise error(f"cannot read {what}{path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        raise error(f"cannot read {what}{path}: not a regular file")
    return Path(path)


def read_json(path: str | os.PathLike, what: str = "", error: type = ValueError):
    """The JSON document in `path`; `error` (a ValueError) in one line naming the file, after
    `what` (e.g. "policy file "), when it cannot be read, is not a regular file (`regular_file`),
    is not JSON or is nested too deeply to parse."""
    try:
        return json.loads(regular_file(path, what, error).read_text())
    except OSError as exc:
        raise error(f"cannot read {what}{path}: {exc.strerror or exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise error(f"{what}{path} is corrupt (not JSON): {exc}") from None
    except RecursionError:
        raise error(f"{what}{path} is corrupt: nested too deeply to be read") from None


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Atomically write bytes."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())


def write_text(path: str | os.PathLike, text: str) -> None:
    """Atomically write UTF-8 text."""
    write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike, value) -> None:
    """Atomically write a JSON document (indented, keys in insertion order; numpy scalars as numbers)."""
    write_text(path, json.dumps(value, indent=2, default=_plain) + "\n")


def _plain(value):
    """A numpy scalar as the Python number it holds (json.dumps' fallback)."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


def write_npz(path: str | os.PathLike, **arrays: np.ndarray) -> None:
    """Atomically write numpy arrays as .npz (no pickled objects: load with allow_pickle=False)."""
    buffer = io.BytesIO()
    np.savez(buffer, **{k: np.asarray(v) for k, v in arrays.items()})
    write_bytes(path, buffer.getvalue())


def write_image(path: str | os.PathLike, image: np.ndarray) -> None:
    """Atomically write an (H, W, 3) uint8 image; the format follows the extension (PNG, ...)."""
    import mediapy

    path = Path(path)
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        mediapy.write_image(tmp, image)
