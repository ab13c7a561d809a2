"""Seconds per paper-scale GA generation, split into its parts.

    .venv/bin/python bench/bench_generation.py [--generations 6] [--moves 1] [--backend kinematic]

Runs a real training run (population 64, 64 one-step or 32 two-step tasks, Table I CNN) in
a temporary folder and reports, per generation after the first, the time spent making
tasks, painting, in the CNN, observing, decoding, simulating, and in GA bookkeeping
(breeding, checkpoint and log writes), beside the time the per-individual conv2d CNN alone
takes for the same forwards (measured on 4 individuals in the same run).

    .venv/bin/python bench/bench_generation.py --load [--json results/load.json]

instead times whole generations in fresh processes, quiet and beside a process that keeps one
core busy, with the default threads (which follow the load, `evolve.threads`) and with one
torch thread (OMP_NUM_THREADS=1), each the median of `--repeats` interleaved fresh processes:
needs an otherwise quiet machine.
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
import torch.nn.functional as F

from evolve import Ensemble
from evolve.ensemble import population_kernels
from evolve.config import TrainConfig
from evolve.policy import _softmax_maps
from evolve.run import Run
from mjthread import make_backend, make_tasks, provenance, rasterize


def conv2d_seconds_per_generation(tasks_per_generation: int, moves: int, individuals: int = 4) -> float:
    rng = np.random.default_rng(0)
    population = [Ensemble.random(rng) for _ in range(individuals)]
    kernels = population_kernels(population)
    tasks = make_tasks(make_backend("kinematic"), tasks_per_generation, moves=moves, rng=rng)
    obs = torch.as_tensor(np.stack([rasterize(tasks.start), rasterize(tasks.goal)], axis=1), dtype=torch.float32)
    start = time.perf_counter()
    with torch.no_grad():
        for p in range(individuals):
            for _ in range(moves):
                h = obs.contiguous(memory_format=torch.channels_last)
                for w in kernels:
                    weight = torch.as_tensor(w[p]).contiguous(memory_format=torch.channels_last)
                    h = _softmax_maps(F.conv2d(h, weight, padding=8)).contiguous(memory_format=torch.channels_last)
    return (time.perf_counter() - start) * 64 / individuals


def generation_seconds(config: TrainConfig) -> float:
    """Mean seconds of the generations after the first of a real run of `config`."""
    with tempfile.TemporaryDirectory() as folder:
        run = Run.create(Path(folder) / "run", config)
        run.train(out=None)
        return float(np.mean([e["seconds"] for e in run.log()[1:]]))


def under_load(args) -> None:
    """Generation seconds quiet and beside one busy process, default threads against one thread."""
    import subprocess
    import sys

    rows: dict = {}
    for busy in (False, True):
        spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if busy else None
        try:
            for _ in range(args.repeats):  # interleaved, so that a slow stretch of the machine hits both
                for label, extra in (("default threads", {}), ("one thread", {"OMP_NUM_THREADS": "1"})):
                    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"} | extra
                    done = subprocess.run([sys.executable, __file__, "--measure", "--generations", str(args.generations),
                                           "--moves", str(args.moves), "--backend", args.backend],
                                          env=env, capture_output=True, text=True, check=True)
                    rows.setdefault((busy, label), []).append(float(done.stdout.strip().splitlines()[-1]))
        finally:
            if spinner is not None:
                spinner.kill()
    samples, rows = rows, {key: float(np.median(values)) for key, values in rows.items()}
    cpu = provenance.cpu_model()
    print(f"machine: {os.cpu_count()} cores, {cpu}; seconds per {args.backend} generation ({args.moves}-move, paper scale):")
    table = []
    for busy in (False, True):
        d, o = rows[(busy, "default threads")], rows[(busy, "one thread")]
        table.append({"load": "beside a busy process" if busy else "quiet", "default": round(d, 3), "one_thread": round(o, 3),
                      "default_over_one_thread": round(d / o, 3),
                      "samples": {"default": samples[(busy, "default threads")], "one_thread": samples[(busy, "one thread")]}})
        print(f"  {table[-1]['load']:22s} default {d:6.2f}   one thread {o:6.2f}   default / one thread {d / o:.2f}x")
    if args.json:
        Path(args.json).write_text(json.dumps({"cpu": cpu, "cores": os.cpu_count(), "backend": args.backend,
                                               "generations": args.generations, "repeats": args.repeats,
                                               "rows": table}, indent=1) + "\n")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--generations", type=int, default=6)
    p.add_argument("--moves", type=int, default=1)
    p.add_argument("--backend", default="kinematic")
    p.add_argument("--load", action="store_true", help="quiet and beside a busy process, default threads and one thread")
    p.add_argument("--json", help="with --load: also write the rows as JSON")
    p.add_argument("--repeats", type=int, default=3, help="with --load: fresh processes per case, the median is reported (default 3)")
    p.add_argument("--measure", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()
    config = TrainConfig(backend=args.backend, moves=args.moves, generations=args.generations, eval_tasks=1)
    if args.measure:
        print(generation_seconds(config))
        return
    if args.load:
        under_load(args)
        return
    print(f"machine: {os.cpu_count()} cores; {config.backend} backend, {config.moves}-move tasks, population "
          f"{config.population}, {config.tasks_per_generation} tasks/generation")
    with tempfile.TemporaryDirectory() as folder:
        run = Run.create(Path(folder) / "run", config)
        run.train(out=None)
        log = run.log()[1:]
    parts = ("paint", "cnn", "observe", "decode", "simulate")
    mean = {k: np.mean([e["timings"][k] for e in log]) for k in parts}
    total = np.mean([e["seconds"] for e in log])
    tasks_and_ga = total - sum(mean.values())
    print(f"\nseconds per generation (mean of generations 2..{args.generations}):")
    for k in parts:
        print(f"  {k:10s} {mean[k]:6.2f}")
    print(f"  {'tasks+GA':10s} {tasks_and_ga:6.2f}   (task generation, breeding, checkpoint and log writes)")
    print(f"  {'total':10s} {total:6.2f}")
    baseline = conv2d_seconds_per_generation(config.tasks_per_generation, config.moves)
    print(f"\nper-individual conv2d CNN alone for the same forwards: {baseline:.1f} s (ratio {baseline / total:.1f}x the whole generation)")
    print("distinct manipulations simulated per generation:", json.dumps([e["simulated"] for e in log]))


if __name__ == "__main__":
    main()
