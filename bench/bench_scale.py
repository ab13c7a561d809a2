"""Seconds per paper-scale generation evaluation for each executor, against local with one thread.

    .venv/bin/python bench/bench_scale.py [--repeats 2] [--backends mujoco kinematic] [--workers 2] [--json OUT]

For each backend, one population of 64 random Table I ensembles plays 64 one-step tasks
(a paper-scale generation; the GA's own bookkeeping takes milliseconds). Each executor is
warmed up with a small evaluation (workers started, backends built), then timed over
`--repeats` evaluations: local with 1 thread (the baseline), local with `--workers` threads
(torch and MuJoCo), and `processes` and `ray` with `--workers` workers of 1 thread each.
Every executor's fitness is checked bit-identical to the baseline's.

    .venv/bin/python bench/bench_scale.py --train [--generations 4] [--workers 2]

instead times whole generations of a paper-scale physics run of `evolve train` (the default
TrainConfig on the cable, rasterised observations): local with one thread against `--workers`
processes of one thread each, generations 2.. (the first starts the workers), with the share of
each generation spent in the parent (`serial_share` of log.jsonl) and whether the two runs'
checkpoints are bit-identical.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from evolve import Ensemble
from evolve.evaluate import Evaluator
from evolve.config import TrainConfig
from evolve.executors import EvaluatorSpec, LocalExecutor, ProcessExecutor, RayExecutor
from evolve.run import Run
from mjthread import make_backend, make_tasks, provenance

OPTIONS = {"mujoco": {"observation": "raster"}, "kinematic": {}}
"""Backend options of the benchmark (the physics backend observes by rasterizing, as in training)."""


def timed(executor, population, tasks, warm_up, repeats: int) -> tuple[float, np.ndarray]:
    """Mean seconds per evaluation after a small warm-up one (workers started, backends built), and the fitness."""
    executor.rollout(population[:8], warm_up)
    began = time.perf_counter()
    for _ in range(repeats):
        fitness = executor.rollout(population, tasks).fitness
    return (time.perf_counter() - began) / repeats, fitness


def bench_backend(name: str, workers: int, repeats: int) -> list[dict]:
    rng = np.random.default_rng(0)
    population = [Ensemble.random(rng) for _ in range(64)]
    backend = make_backend(name, **OPTIONS[name])
    tasks, warm_up = make_tasks(backend, 64, moves=1, rng=rng), make_tasks(backend, 2, moves=1, rng=rng)
    rows, reference = [], None

    def local(threads: int):
        torch.set_num_threads(threads)
        options = {**OPTIONS[name], **({"threads": threads} if name == "mujoco" else {})}
        return LocalExecutor(Evaluator(make_backend(name, **options)))

    spec = EvaluatorSpec(name, {**OPTIONS[name], **({"threads": 1} if name == "mujoco" else {})})
    setups = [("local", 1, lambda: local(1)), ("local", workers, lambda: local(workers)),
              ("processes", workers, lambda: ProcessExecutor(spec, workers)), ("ray", workers, lambda: RayExecutor(spec, workers))]
    for executor_name, count, make in setups:
        try:
            executor = make()
        except ValueError as exc:  # Ray not installed
            print(f"  {executor_name}: skipped ({exc})")
            continue
        try:
            seconds, fitness = timed(executor, population, tasks, warm_up, repeats)
        finally:
            executor.close()
        reference = fitness if reference is None else reference
        label = f"{executor_name} x{count}" + (" threads" if executor_name == "local" else " workers")
        rows.append({"backend": name, "executor": executor_name, "count": count, "seconds": round(seconds, 3),
                     "identical": bool(np.array_equal(fitness, reference))})
        print(f"  {label:20s} {seconds:7.2f} s   {rows[0]['seconds'] / seconds:5.2f}x   fitness identical: {rows[-1]['identical']}",
              flush=True)
    torch.set_num_threads(os.cpu_count() or 1)
    return rows


def bench_training(workers: int, generations: int) -> list[dict]:
    """Seconds per generation of `evolve train` on physics, local with one thread against processes."""
    config = TrainConfig(backend="mujoco", backend_options={**OPTIONS["mujoco"], "threads": 1}, generations=generations,
                         eval_tasks=1)
    rows, checkpoints = [], []
    for name, count in (("local", 1), ("processes", workers)):
        executor = ProcessExecutor(EvaluatorSpec("mujoco", config.backend_options), workers) if name == "processes" else None
        with tempfile.TemporaryDirectory() as folder:
            run = Run.create(Path(folder) / "run", config)
            try:
                run.train(out=None, executor=executor, threads=1)
            finally:
                if executor is not None:
                    executor.close()
            log = run.log()[1:]
            checkpoints.append((run.folder / "checkpoint.json").read_text())
        seconds = float(np.mean([e["seconds"] for e in log]))
        share = float(np.mean([e["timings"]["serial_share"] for e in log]))
        rows.append({"backend": "mujoco", "executor": name, "count": count, "seconds": round(seconds, 3),
                     "serial_share": round(share, 3), "identical": checkpoints[-1] == checkpoints[0], "train": True})
        label = f"{name} x{count}" + (" thread" if name == "local" else " workers")
        print(f"  {label:20s} {seconds:7.2f} s per generation   {rows[0]['seconds'] / seconds:5.2f}x   "
              f"serial share {share:.3f}   checkpoint identical: {rows[-1]['identical']}", flush=True)
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--backends", nargs="+", default=["mujoco", "kinematic"], choices=sorted(OPTIONS))
    p.add_argument("--json", help="also write the rows as JSON")
    p.add_argument("--train", action="store_true", help="whole generations of evolve train on physics instead")
    p.add_argument("--generations", type=int, default=4, help="with --train: generations per run (default 4)")
    args = p.parse_args()
    cpu = provenance.cpu_model()
    rows = []
    if args.train:
        print(f"machine: {os.cpu_count()} cores, {cpu}; evolve train on physics, population 64 x 64 one-step tasks, "
              f"Table I CNN; mean of generations 2..{args.generations}; ratio against local with 1 thread")
        rows = bench_training(args.workers, args.generations)
    else:
        print(f"machine: {os.cpu_count()} cores, {cpu}; population 64 x 64 one-step tasks, Table I CNN; "
              f"mean of {args.repeats} evaluations after a warm-up; ratio against local with 1 thread")
    for name in [] if args.train else args.backends:
        print(f"{name}:")
        rows += bench_backend(name, args.workers, args.repeats)
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"cpu": cpu, "cores": os.cpu_count(), "rows": rows}, handle, indent=1)


if __name__ == "__main__":
    main()
