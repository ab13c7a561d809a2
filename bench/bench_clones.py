"""Clones share one play: a generation's rollout with repeated ensembles against playing every copy.

    .venv/bin/python bench/bench_clones.py [--distinct 45] [--actions 0]

A GA population holds clones (elite copies, children that inherited every CPPN unmutated): 45
distinct ensembles of 64 in the converged `improved-one-step` runs. `Evaluator.rollout` plays each
distinct ensemble once; the baseline, `rollout_kernels` on the whole population's kernels, plays
every copy. Population 64 of the improved-one-step network (4 -> 2 maps, 95 x 95 kernels) on 64
one-step kinematic tasks; --actions K makes them closed-loop episodes. Prints both times, their
ratio, and whether every score is the same.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from evolve import Ensemble, TrainConfig, preset
from evolve.ensemble import population_kernels
from evolve.scoring import config_evaluator
from mjthread import make_backend, make_tasks


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--distinct", type=int, default=45)
    p.add_argument("--actions", type=int, default=0)
    args = p.parse_args()
    config = TrainConfig.from_dict({**preset("improved-one-step"), "actions": args.actions})
    rng = np.random.default_rng(0)
    distinct = [Ensemble.random(rng, config.architecture, config.cppn_config) for _ in range(args.distinct)]
    population = distinct + [distinct[k] for k in rng.integers(args.distinct, size=config.population - args.distinct)]
    backend = make_backend("kinematic")
    tasks = make_tasks(backend, config.tasks_per_generation, moves=1, rng=rng)
    evaluator = config_evaluator(config, backend)
    kernels = population_kernels(population, config.kernel_size, evaluator.paint_cache)  # paints, for both
    plays = {"every": lambda: evaluator.rollout_kernels(kernels, tasks), "shared": lambda: evaluator.rollout(population, tasks)}
    seconds, scores = {name: [] for name in plays}, {}
    for _ in range(3):  # alternating; the best of three each
        for name, play in plays.items():
            began = time.perf_counter()
            scores[name] = play().scores
            seconds[name].append(time.perf_counter() - began)
    every_s, shared_s = min(seconds["every"]), min(seconds["shared"])
    print(f"machine: {os.cpu_count()} cores; population {len(population)} ({args.distinct} distinct), "
          f"{len(tasks)} one-step tasks, {args.actions or 1} action(s)")
    print(f"  every copy played: {every_s:6.2f} s")
    print(f"  clones share:      {shared_s:6.2f} s   ({every_s / shared_s:.2f}x)   "
          f"scores identical: {np.array_equal(scores['shared'], scores['every'])}")


if __name__ == "__main__":
    main()
