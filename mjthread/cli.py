"""The `python -m mjthread` command line: thread-world utilities that need no trained policy.

    python -m mjthread tasks --moves 2 --count 8 --seed 0 --out tasks.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from mjthread import make_backend, make_tasks, validate
from mjthread.tasks import GOALS
from mjthread.files import write_image
from mjthread.render import grid, task_panel


def tasks_command(args: argparse.Namespace) -> None:
    if args.out.suffix.lower() not in (".png", ".jpg", ".jpeg"):
        raise ValueError(f"--out {args.out}: the picture must end in .png or .jpg")
    if args.count * args.size**2 * 3 > validate.MAX_PICTURE_BYTES:
        raise ValueError(f"--count {args.count} panels of --size {args.size} would make a picture of "
                         f"{args.count * args.size**2 * 3 / 2**30:.1f} GiB, past the limit of "
                         f"{validate.MAX_PICTURE_BYTES // 2**30} GiB; ask for fewer or smaller panels")
    backend = make_backend(args.backend)
    tasks = make_tasks(backend, args.count, moves=args.moves, rng=np.random.default_rng(args.seed), threshold=args.threshold,
                       goals=args.goals)
    panels = [task_panel(s, g, size=args.size) for s, g in zip(tasks.start, tasks.goal)]
    image = grid(panels, columns=min(args.columns, len(panels)))
    write_image(args.out, image)
    d = tasks.initial_distance
    kind = f"{args.moves}-move" if args.goals == "moves" else f"{args.goals}-goal"
    print(f"wrote {args.out}: {len(tasks)} {kind} tasks on {args.backend} (seed {args.seed}); "
          f"D(start, goal) mean {d.mean():.3f}, min {d.min():.3f}")


def _bounded(cast, kind: str, low, high, span: str):
    """An argparse type: a `cast` of the text in [low, high]; `kind` and `span` word its errors."""
    def parse(text: str):
        try:
            value = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {'an' if kind[0] in 'aeiou' else 'a'} {kind}, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be {span}, got {value if cast is int else text}")
        return value
    parse.__name__ = kind
    return parse


def bounded_int(low: int, high: int):
    """An argparse type: an integer in [low, high]."""
    return _bounded(int, "integer", low, high, f"in {low}..{high}")


def bounded_float(low: float, high: float):
    """An argparse type: a number in [low, high]."""
    return _bounded(float, "number", low, high, f"a number in [{low:g}, {high:g}]")


def output_path(text: str) -> Path:
    """An argparse type: a path that is not empty."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path names nothing: give a file or folder")
    return Path(text)


def text(value: str) -> str:
    """An argparse type: text that is not empty."""
    if not value.strip():
        raise argparse.ArgumentTypeError("an empty value names nothing")
    return value


RAY_WORDS = ("auto", "local")
"""The addresses Ray takes as words, beside [ray://]HOST:PORT."""


def ray_address(value: str) -> str:
    """An argparse type: a Ray cluster address, auto, local or [ray://]HOST:PORT with a port in 1..65535."""
    host, _, port = value.removeprefix("ray://").rpartition(":")
    if value not in RAY_WORDS and not (host.strip() and port.isdigit() and 1 <= int(port) <= 65535):
        raise argparse.ArgumentTypeError(f"expected {', '.join(RAY_WORDS)} or HOST:PORT with an integer port in 1..65535, got {value!r}")
    return value


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line ("prog: error: ..."), exit 2; `evolve` uses it too."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m mjthread", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    t = sub.add_parser("tasks", help="write a PNG of example tasks (start white, goal green)")
    t.add_argument("--backend", default="kinematic", help="thread backend (default kinematic)")
    t.add_argument("--moves", type=bounded_int(1, 100), default=1, help="random moves from start to goal (default 1)")
    t.add_argument("--goals", choices=GOALS, default="moves", help="goals: moves from the start (default), random or shapes")
    t.add_argument("--count", type=bounded_int(1, 10_000), default=8, help="tasks to draw (default 8)")
    t.add_argument("--seed", type=bounded_int(0, 2**63), default=0, help="random seed (default 0)")
    t.add_argument("--threshold", type=float, default=0.1, help="viability threshold on D(start, goal) (default 0.1)")
    t.add_argument("--size", type=bounded_int(16, 4096), default=192, help="pixels per panel side (default 192)")
    t.add_argument("--columns", type=bounded_int(1, 1000), default=4, help="panels per row (default 4)")
    t.add_argument("--out", type=output_path, default=Path("tasks.png"), help="output PNG (default tasks.png)")
    t.set_defaults(run=tasks_command)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = parser().parse_args(argv)
    except SystemExit as exc:  # argparse: --help, --version, or a one-line usage error
        return exc.code if isinstance(exc.code, int) else 2
    try:
        args.run(args)
    except (ValueError, OSError) as exc:
        print(f"python -m mjthread {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
