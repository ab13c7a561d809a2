"""Sim-to-sim transfer: runs trained on either backend, evaluated on both, on the same tasks.

    python -m lab.transfer runs/improved-one-step-s0 runs/mujoco-improved-one-step-s0 ... --out results/transfer.json

For each number of moves and each backend (default options: the 32-node inextensible
kinematic thread, the MuJoCo cable seen by its camera), one batch of `--tasks` fresh tasks
is drawn from `--seed`; every run with that many moves plays it with its best ensemble, and
the baselines play it once. The table pools, per (trained on, evaluated on) cell, the
per-task scores of all its runs: mean +- std, with each run's mean beside it.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from evolve.baselines import DESCRIPTIONS, baselines
from evolve.run import Run
from evolve.scoring import stream
from lab.cli import folder, out_file, parser, run, seed_type, tasks_type
from mjthread import BACKENDS, make_backend, make_tasks
from mjthread.files import write_json


def transfer(folders: list[Path], *, tasks: int = 512, seed: int = 0, out=sys.stderr) -> dict:
    """The transfer table: per moves, per (trained on, evaluated on), pooled scores and per-run means."""
    runs = [Run.open(folder) for folder in folders]
    best = {trained.folder: trained.best() for trained in runs}
    table = []
    for moves in sorted({trained.config.moves for trained in runs}):
        for evaluated_on in sorted(BACKENDS):
            began = time.perf_counter()
            backend = make_backend(evaluated_on)
            batch = make_tasks(backend, tasks, moves=moves, rng=stream(seed, "final"))
            reference = {name: {"mean": float(s.mean()), "std": float(s.std())}
                         for name, s in baselines(backend, batch, seed=seed).items()}
            cells = {}
            for trained in (r for r in runs if r.config.moves == moves):
                scores = trained.evaluator(backend).rollout([best[trained.folder]], batch).scores[0]
                cells.setdefault(trained.config.backend, []).append((str(trained.folder), scores))
            for trained_on, members in sorted(cells.items()):
                pooled = np.concatenate([s for _, s in members])
                table.append({"moves": moves, "trained_on": trained_on, "evaluated_on": evaluated_on,
                              "mean": float(pooled.mean()), "std": float(pooled.std()),
                              "runs": {folder: float(s.mean()) for folder, s in members},
                              "scores": {folder: s.tolist() for folder, s in members}})
            table.append({"moves": moves, "evaluated_on": evaluated_on, "baselines": reference})
            if out is not None:
                print(f"{moves}-move tasks on {evaluated_on}: {time.perf_counter() - began:.0f} s", file=out, flush=True)
    return {"tasks": tasks, "seed": seed, "runs": [str(f) for f in folders], "baselines": DESCRIPTIONS, "table": table}


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.transfer", __doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", type=folder, help="run folders (either backend, any moves)")
    p.add_argument("--tasks", type=tasks_type, default=512, help="tasks per backend and moves (default 512)")
    p.add_argument("--seed", type=seed_type, default=0, help="seed of the tasks (default 0)")
    p.add_argument("--out", type=out_file, required=True, help="JSON output")
    args = p.parse_args(argv)
    result = transfer(args.runs, tasks=args.tasks, seed=args.seed)
    write_json(args.out, result)
    for row in result["table"]:
        if "baselines" in row:
            b = row["baselines"]
            print(f"  {row['moves']}-move on {row['evaluated_on']:9s} heuristic {b['heuristic']['mean']:.3f}  "
                  f"random {b['random']['mean']:.3f}  oracle_cells {b['oracle_cells']['mean']:.3f}")
        else:
            print(f"  {row['moves']}-move trained on {row['trained_on']:9s} evaluated on {row['evaluated_on']:9s} "
                  f"{row['mean']:.3f} +- {row['std']:.3f}  ({len(row['runs'])} runs)")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.transfer")
