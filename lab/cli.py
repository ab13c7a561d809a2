"""The lab commands' contract, the library's: bad input gives one `error:` line and exit 2."""

from __future__ import annotations

import os
import sys
from typing import Callable

from mjthread.cli import OneLineParser


def parser(prog: str, description: str) -> OneLineParser:
    """An argument parser whose errors are one line."""
    return OneLineParser(prog=prog, description=description)


def run(main: Callable[[], int | None], prog: str) -> None:
    """Exit with `main()`'s code; a ValueError or OSError (bad input, a missing file) is one line, exit 2."""
    try:
        code = main()
    except BrokenPipeError:  # a reader that stopped early (`| head`): end quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 0
    except (ValueError, OSError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        code = 2
    sys.exit(code or 0)
