"""How task difficulty depends on what the paper leaves open: the baselines over a grid of
kinematic thread settings (`python -m lab.sweep`, JSON out).

For every point of n_nodes x extensible x max_angle and for one- and two-step tasks, 512
tasks (the same seed everywhere) are scored by the random policy, the heuristic and the
oracle in cells. A point looks like the paper's setting when two-step tasks are harder than
one-step ones and the per-task spread is small; the GA then runs there (lab.study).
"""

from __future__ import annotations

import itertools
import sys
import time

import numpy as np

from evolve.baselines import DESCRIPTIONS, heuristic, oracle_in_cells, random_policy
from lab.cli import out_file, parser, run, seed_type, tasks_type
from mjthread import make_backend, make_tasks
from mjthread.cli import bounded_int
from mjthread.files import write_json

GRID = {"n_nodes": (12, 16, 24, 32), "extensible": (False, True), "max_angle": (30.0, 60.0)}
"""The kinematic options swept, and their values."""


def point(options: dict, *, tasks: int, seed: int) -> dict:
    """Baseline summaries for one- and two-step tasks at one setting."""
    backend = make_backend("kinematic", **options)
    result = {}
    for moves in (1, 2):
        batch = make_tasks(backend, tasks, moves=moves, rng=np.random.default_rng([seed, moves]))
        scores = {"random": random_policy(backend, batch, seed=seed), "heuristic": heuristic(backend, batch),
                  "oracle_cells": oracle_in_cells(backend, batch)}
        result[f"{moves}-step"] = {name: {"mean": float(s.mean()), "std": float(s.std())} for name, s in scores.items()}
        result[f"{moves}-step"]["initial_distance"] = float(batch.initial_distance.mean())
    one, two = result["1-step"]["heuristic"]["mean"], result["2-step"]["heuristic"]["mean"]
    result["two_step_harder"] = bool(two > one)
    return result


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.sweep", __doc__.split("\n\n")[0])
    p.add_argument("--tasks", type=tasks_type, default=512, help="tasks per point and task kind (default 512)")
    p.add_argument("--seed", type=seed_type, default=0, help="seed of the tasks and the random policy (default 0)")
    p.add_argument("--n-nodes", type=bounded_int(2, 1024), nargs="+", default=list(GRID["n_nodes"]), help="n_nodes values, 2..1024")
    p.add_argument("--out", type=out_file, default="results/sweep.json", help="JSON output (default results/sweep.json)")
    args = p.parse_args(argv)
    began = time.time()
    points = []
    for n, extensible, angle in itertools.product(args.n_nodes, GRID["extensible"], GRID["max_angle"]):
        options = {"n_nodes": n, "extensible": extensible, "max_angle": angle}
        points.append({"options": options, **point(options, tasks=args.tasks, seed=args.seed)})
        one, two = points[-1]["1-step"], points[-1]["2-step"]
        print(f"n_nodes {n:2d} extensible {str(extensible):5s} max_angle {angle:4.0f}:  heuristic one-step "
              f"{one['heuristic']['mean']:.3f} +- {one['heuristic']['std']:.3f}, two-step {two['heuristic']['mean']:.3f} +- "
              f"{two['heuristic']['std']:.3f};  random {one['random']['mean']:.2f} / {two['random']['mean']:.2f};  "
              f"oracle in cells {one['oracle_cells']['mean']:.3f} / {two['oracle_cells']['mean']:.3f}", flush=True)
    write_json(args.out, {"command": "python -m lab.sweep " + " ".join(argv or sys.argv[1:]), "tasks": args.tasks,
                          "seed": args.seed, "grid": {k: list(v) for k, v in GRID.items()}, "baselines": DESCRIPTIONS,
                          "seconds": round(time.time() - began, 1), "points": points})
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.sweep")
