"""Kinematic backend and rasterisation throughput, each against plain per-state Python loops.

    .venv/bin/python bench/bench_kinematic.py [--batch 4096] [--seed 0]

Prints absolute rates (per CPU second of this process, so other load on the machine does
not skew them; everything here is single-threaded) and the ratio to two baselines measured
in the same run:
the scalar pure-Python reference (`tests/kinematic_reference.py`, the fastest plain
per-state loop we have) and the vectorised backend called once per state.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from mjthread import make_backend, rasterize
from mjthread.geometry import point_to_cell

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import kinematic_reference  # noqa: E402  (the tests' scalar reference)


def timed(fn, *args):
    """Result and CPU seconds of this process (robust to other load on the machine)."""
    start = time.process_time()
    result = fn(*args)
    return result, time.process_time() - start


def raster_loop(states: np.ndarray, resolution: int) -> np.ndarray:
    """One state and one node at a time."""
    out = np.zeros((len(states), resolution, resolution), np.uint8)
    for b, state in enumerate(states):
        for point in state:
            row, col = point_to_cell(point, resolution)
            out[b, row, col] = 1
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", type=int, default=4096)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--loop-states", type=int, default=256, help="states timed in the scalar loop baseline")
    p.add_argument("--single-states", type=int, default=32, help="states timed in the batch-of-one baseline")
    args = p.parse_args()

    backend = make_backend("kinematic")
    rng = np.random.default_rng(args.seed)
    states = backend.random_states(args.batch, rng)
    node = rng.integers(0, backend.n_nodes, args.batch)
    target = rng.uniform(-1, 1, (args.batch, 2))
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, numpy {np.__version__}")
    print(f"kinematic thread: {backend.n_nodes} nodes, spacing {backend.spacing:.4f}, "
          f"max angle {backend.config.max_angle} deg, sub-step {backend.config.substep} x spacing")

    result, t_batch = timed(backend.apply, states, node, target)
    k = args.loop_states
    expected, t_loop = timed(kinematic_reference.manipulate, backend.config, states[:k], node[:k], target[:k])
    j = args.single_states
    _, t_single = timed(lambda: [backend.apply(states[i:i + 1], node[i:i + 1], target[i:i + 1]) for i in range(j)])
    assert np.allclose(result[:k], expected, atol=1e-9), "vectorised and scalar results disagree"
    rate, rate_loop, rate_single = args.batch / t_batch, k / t_loop, j / t_single
    print(f"\nmanipulations, batch {args.batch}:")
    print(f"  vectorised batch      {rate:10.0f} /s  ({t_batch:.2f} s)")
    print(f"  scalar loop           {rate_loop:10.0f} /s  ({k} states)   ratio {rate / rate_loop:6.1f}x")
    print(f"  backend per state     {rate_single:10.0f} /s  ({j} states)    ratio {rate / rate_single:6.1f}x")

    images, t_raster = timed(rasterize, result, 48)
    reference, t_raster_loop = timed(raster_loop, result[:k], 48)
    assert np.array_equal(images[:k], reference)
    r_rate, r_loop = args.batch / t_raster, k / t_raster_loop
    print(f"\nrasterisation 48x48, batch {args.batch}:")
    print(f"  vectorised            {r_rate:10.0f} /s  ({t_raster * 1e3:.1f} ms)")
    print(f"  per-node loop         {r_loop:10.0f} /s  ({k} states)   ratio {r_rate / r_loop:6.1f}x")


if __name__ == "__main__":
    main()
