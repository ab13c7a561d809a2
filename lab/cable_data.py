"""A data set of cable manipulations: where the MuJoCo cable ends after a pick-and-place.

    python -m lab.cable_data [--count 4096] [--seed 20261224] [--out runs/cable-data.npz]

Starts are settled random threads of the physics backend (default options), drawn from their own
seed, apart from every evaluation's task streams. Each start gets one move of one of four kinds,
a quarter each: a long move (target uniform in the field) or a short one (the grasped node moved
by a normal step of 0.15 per axis, clipped to the field), of an end node (within 3 of an end) or a
middle node. Writes an .npz (no pickle) of starts (N, n, 2), nodes (N,), targets (N, 2), ends
(N, n, 2), kinds (N,) (0 long-end, 1 long-middle, 2 short-end, 3 short-middle) and the split
(N,) (0 train, 1 held out: every fifth), with the command, seed and seconds in a JSON beside it.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from lab.cli import parser, run, seed_type, writable
from mjthread import make_backend
from mjthread.cli import bounded_int
from mjthread.files import write_json, write_npz

KINDS = ("long, end node", "long, middle node", "short, end node", "short, middle node")
"""The kinds of move, by index."""
END = 3
"""Nodes this close to an end count as end nodes."""
SHORT = 0.15
"""Standard deviation of a short move per axis, field units."""


def draw_moves(starts: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes (N,), targets (N, 2) and kinds (N,) for starts (N, n, 2)."""
    N, n = starts.shape[:2]
    kinds = rng.integers(len(KINDS), size=N)
    end = rng.integers(END + 1, size=N)
    end = np.where(rng.uniform(size=N) < 0.5, end, n - 1 - end)
    middle = rng.integers(END + 1, n - END - 1, size=N)
    nodes = np.where(kinds % 2 == 0, end, middle)
    short = np.clip(starts[np.arange(N), nodes] + rng.normal(0, SHORT, size=(N, 2)), -1, 1)
    targets = np.where((kinds < 2)[:, None], rng.uniform(-1, 1, size=(N, 2)), short)
    return nodes, targets, kinds


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.cable_data", __doc__.splitlines()[0])
    p.add_argument("--count", type=bounded_int(8, 10**6), default=4096, help="manipulations (default 4096)")
    p.add_argument("--seed", type=seed_type, default=20261224, help="seed of the starts and moves (default 20261224)")
    p.add_argument("--batch", type=bounded_int(1, 10**5), default=512, help="manipulations simulated together (default 512)")
    p.add_argument("--out", type=Path, default=Path("runs/cable-data.npz"), help="the .npz (default runs/cable-data.npz)")
    args = p.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    writable(args.out)  # before the work
    backend = make_backend("mujoco", observation="raster")
    rng = np.random.default_rng([args.seed, 35])
    began, parts = time.perf_counter(), []
    for done in range(0, args.count, args.batch):
        count = min(args.batch, args.count - done)
        starts = backend.random_states(count, rng)
        nodes, targets, kinds = draw_moves(starts, rng)
        parts.append((starts, nodes, targets, backend.apply(starts, nodes, targets), kinds, backend.last_failed.copy()))
        print(f"{done + count} of {args.count} manipulations, {time.perf_counter() - began:.0f} s", flush=True)
    starts, nodes, targets, ends, kinds, failed = (np.concatenate(x) for x in zip(*parts))
    split = (np.arange(args.count) % 5 == 4).astype(np.int64)
    write_npz(args.out, starts=starts, nodes=nodes, targets=targets, ends=ends, kinds=kinds, split=split, failed=failed)
    seconds = round(time.perf_counter() - began, 1)
    write_json(Path(args.out).with_suffix(".json"), {
        "command": "python -m lab.cable_data " + " ".join(argv if argv is not None else sys.argv[1:]), "count": args.count,
        "seed": args.seed, "seconds": seconds, "failed": int(failed.sum()), "kinds": list(KINDS),
        "backend_options": {"observation": "raster"}, "bytes": Path(args.out).stat().st_size})
    print(f"wrote {args.out}: {args.count} manipulations in {seconds} s ({int(failed.sum())} failed)")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.cable_data")
