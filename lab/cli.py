"""The lab commands' contract, the library's: bad input gives one `error:` line and exit 2."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Callable

from mjthread import validate
from mjthread.cli import OneLineParser, bounded_int

tasks_type = bounded_int(1, validate.MAX_BATCH)
"""An argparse type: a number of tasks, 1..MAX_BATCH."""
seed_type = bounded_int(0, validate.MAX_SEED)
"""An argparse type: a seed, 0..MAX_SEED."""


def writable(path, what: str = "--out") -> Path:
    """`path` if a file can be written there (not empty, not a folder, in an existing writable
    folder), checked before any work; else a ValueError naming `what` and the path."""
    if not str(path).strip():
        raise ValueError(f"{what} '': an empty path names no file")
    path = Path(path)
    folder = path.parent
    if path.is_dir() or not folder.is_dir() or not os.access(folder, os.W_OK):
        reason = ("is a folder" if path.is_dir() else f"folder {folder} does not exist" if not folder.exists()
                  else f"{folder} is not a folder" if not folder.is_dir() else f"folder {folder} is not writable")
        raise ValueError(f"{what} {path}: cannot write there: {reason}")
    return path


def folder(text: str) -> Path:
    """An argparse type: a folder (not empty, not a file; it may not exist yet)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path names no folder")
    if Path(text).exists() and not Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    return Path(text)


def out_file(text: str) -> Path:
    """An argparse type: a file to write (`writable`)."""
    try:
        return writable(text, "")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).strip()) from None


def parser(prog: str, description: str) -> OneLineParser:
    """An argument parser whose errors are one line."""
    return OneLineParser(prog=prog, description=description)


def status(main: Callable[[], int | None], prog: str) -> int:
    """`main()`'s exit code; a ValueError or OSError (bad input, a missing file) is one line, 2, as is
    an argparse usage error."""
    try:
        return main() or 0
    except SystemExit as exc:  # argparse: --help, or a one-line usage error already printed
        if exc.code is not None and not isinstance(exc.code, int):
            raise
        return exc.code or 0
    except BrokenPipeError:  # a reader that stopped early (`| head`): end quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (ValueError, OSError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2


def run(main: Callable[[], int | None], prog: str) -> None:
    """Exit with `main()`'s code (`status`)."""
    sys.exit(status(main, prog))
