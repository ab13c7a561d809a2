"""One fixed policy on the physics backend, seeing the thread by camera or by raster.

    .venv/bin/python bench/bench_observation.py RUN [--tasks 128] [--moves 1] [--seed 0]

Plays the best policy of run folder RUN on the same fresh MuJoCo tasks twice, once with
observation="render" (the top camera's mask) and once with observation="raster" (the
direct rasterisation), and prints both mean scores, how often the two runs chose the same
actions, the IoU of the two views of the start states, and the seconds spent observing.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from evolve.evaluate import Evaluator
from evolve.run import Run
from mjthread import make_backend, make_tasks


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run")
    p.add_argument("--tasks", type=int, default=128)
    p.add_argument("--moves", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    ensemble = Run.open(args.run).best()
    results = {}
    for mode in ("render", "raster"):
        backend = make_backend("mujoco", observation=mode)
        tasks = make_tasks(backend, args.tasks, moves=args.moves, rng=np.random.default_rng(args.seed))
        start = time.perf_counter()
        rollout = Evaluator(backend).rollout([ensemble], tasks)
        results[mode] = (rollout, time.perf_counter() - start, backend.observe(tasks.start))
    (cam, t_cam, v_cam), (ras, t_ras, v_ras) = results["render"], results["raster"]
    iou = (v_cam & v_ras).sum(axis=(1, 2)) / (v_cam | v_ras).sum(axis=(1, 2))
    same = np.mean((cam.nodes == ras.nodes) & np.all(cam.targets == ras.targets, axis=-1))
    print(f"policy of {args.run} on {args.tasks} fresh {args.moves}-move MuJoCo tasks (seed {args.seed}):")
    print(f"  observation=render  score {cam.scores.mean():.3f} +- {cam.scores.std():.3f}   observe {cam.timings['observe']:.2f} s, total {t_cam:.1f} s")
    print(f"  observation=raster  score {ras.scores.mean():.3f} +- {ras.scores.std():.3f}   observe {ras.timings['observe']:.2f} s, total {t_ras:.1f} s")
    print(f"  same actions in {same:.1%} of the moves; IoU of the two views of the starts: mean {iou.mean():.3f}, min {iou.min():.3f}")


if __name__ == "__main__":
    main()
