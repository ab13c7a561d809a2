"""Are CPPN-painted CNNs resolution-free? Evolved ensembles evaluated at other field resolutions.

    python -m lab.resolution improved-one-step-s0 ... [--resolutions 24 36 48 72 96] --out results/resolution.json

Each policy (a shelf name, a policy file or a run folder) is repainted at every resolution R
with kernels scaled to it (`Architecture.kernel_size_at`: 17 at 48 becomes 33 at 96), the
thread unchanged, and plays its recorded evaluation's tasks (the run's final tasks: its seed,
512 fresh tasks) through R x R maps, beside the
heuristic at the same resolution. Two rasters: "nodes", the project's (a cell is on when a
node lies in it: at 48 the nodes are one cell apart, so finer grids show a dotted thread),
and "segments" (the cells the segments cross too: connected at every resolution).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from evolve.baselines import heuristic
from evolve.evaluate import Evaluator
from evolve import shelf
from evolve.scoring import stream
from lab.cli import out_file, parser, run, tasks_type
from mjthread import Backend, make_tasks, rasterize
from mjthread.cli import bounded_int
from mjthread.files import write_json

RESOLUTIONS = (24, 36, 48, 72, 96)
"""The field resolutions of the study."""
RASTERS = ("nodes", "segments")
"""How a state becomes the CNN's binary image."""


class SegmentRaster:
    """A backend whose views mark the cells the thread's segments cross (everything else delegated)."""

    def __init__(self, backend: Backend):
        self._backend = backend

    def __getattr__(self, name):
        return getattr(self._backend, name)

    def observe(self, states: np.ndarray, resolution: int) -> np.ndarray:
        return rasterize(states, resolution, segments=True)


def study_run(name_or_folder: str | Path, resolutions, tasks: int | None = None) -> dict:
    """One policy's scores at every resolution and raster (policy and heuristic means and stds, per-task scores)."""
    policy = shelf.load(name_or_folder)
    cfg, ensemble, backend, recorded = policy.config, policy.ensemble, policy.backend(), policy.evaluation
    seed = recorded.get("seed", cfg.seed)
    count = recorded.get("tasks", cfg.eval_tasks) if tasks is None else tasks
    batch = make_tasks(backend, count, moves=recorded.get("moves", cfg.moves), rng=stream(seed, "final"), threshold=cfg.threshold)
    rows = []
    for raster in RASTERS:
        view = backend if raster == "nodes" else SegmentRaster(backend)
        for R in resolutions:
            began = time.perf_counter()
            evaluator = Evaluator(view, resolution=R, device=cfg.device, policy=cfg.policy_config)
            scores = evaluator.rollout([ensemble], batch).scores[0]
            base = heuristic(view, batch, resolution=R)
            rows.append({"raster": raster, "resolution": R, "kernel_size": ensemble.architecture.kernel_size_at(R),
                         "policy": {"mean": float(scores.mean()), "std": float(scores.std())},
                         "heuristic": {"mean": float(base.mean()), "std": float(base.std())},
                         "seconds": round(time.perf_counter() - began, 1),
                         "scores": {"policy": scores.tolist(), "heuristic": base.tolist()}})
    return {"run": policy.name, "seed": seed, "moves": cfg.moves, "layers": [list(layer) for layer in cfg.layers],
            "activation": cfg.policy_config.activation, "tasks": len(batch), "rows": rows}


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.resolution", __doc__.split("\n\n")[0])
    p.add_argument("policies", nargs="+", help="shelf names, policy files or run folders")
    p.add_argument("--resolutions", nargs="+", type=bounded_int(8, 512), default=list(RESOLUTIONS),
                   help="field resolutions, 8..512 (default 24 36 48 72 96)")
    p.add_argument("--tasks", type=tasks_type, help="tasks per run (default: the run's eval_tasks)")
    p.add_argument("--out", type=out_file, required=True, help="JSON output")
    args = p.parse_args(argv)
    runs = [study_run(name, args.resolutions, args.tasks) for name in args.policies]
    write_json(args.out, {"command": "python -m lab.resolution " + " ".join(args.policies),
                          "resolutions": args.resolutions, "runs": runs})
    for entry in runs:
        print(entry["run"])
        for row in entry["rows"]:
            print(f"  {row['raster']:8s} R={row['resolution']:3d} k={row['kernel_size']:3d}  policy {row['policy']['mean']:.3f}"
                  f"  heuristic {row['heuristic']['mean']:.3f}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.resolution")
