"""Latency of one `Policy.act` on one 48 x 48 pair, beside a bare CNN forward and the batched evaluator.

    .venv/bin/python bench/bench_act.py [--calls 200] [--out results/bench-act.json]

For one shelf policy of each kind (the paper's Table I CNN, the improved one-layer CNN, the traced
policy with 16 checks): the median and 90th percentile of `act` on fresh tasks (kernels painted
once, at the first call), and in the same run the plain baselines: a bare `cnn_forward` of one task
from painted kernels (the CNN's part of `act`), and the batched evaluator's time per task and
action on 256 tasks (what `act` costs against evaluating in bulk).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import evolve
from evolve.ensemble import population_kernels
from evolve.evaluate import Evaluator
from evolve.paint import PaintCache
from evolve.policy import cnn_forward, input_maps
from mjthread import make_tasks
from mjthread.files import write_json
from mjthread.provenance import cpu_model

POLICIES = ("paper-one-step-s0", "improved-one-step-s0", "closed-loop-traced-shift-k16-s0")


def timed(fn, calls: int) -> np.ndarray:
    """Milliseconds of each of `calls` calls of fn(k)."""
    out = []
    for k in range(calls):
        start = time.perf_counter()
        fn(k)
        out.append(1000 * (time.perf_counter() - start))
    return np.array(out)


def measure(name: str, calls: int) -> dict:
    policy = evolve.load_policy(name)
    backend = policy.backend()
    config = policy.config.policy_config
    tasks = make_tasks(backend, calls, moves=1, rng=np.random.default_rng(0))
    current, goal = backend.observe(tasks.start), backend.observe(tasks.goal)
    policy.act(current[0], goal[0])  # paints the kernels once
    act = timed(lambda k: policy.act(current[k], goal[k]), calls)
    kernels = population_kernels([policy.ensemble], policy.config.kernel_size, PaintCache())
    shift = np.zeros((1, 48, 48), np.float32)
    bare = timed(lambda k: cnn_forward(kernels, input_maps(current[k:k + 1], goal[k:k + 1], config.inputs, shift=shift),
                                       activation=config.activation), calls)
    actions = 1
    evaluator = Evaluator(backend, policy=config, actions=actions)
    bulk = make_tasks(backend, 256, moves=1, rng=np.random.default_rng(1))
    evaluator.rollout([policy.ensemble], bulk)
    start = time.perf_counter()
    evaluator.rollout([policy.ensemble], bulk)
    batched = 1000 * (time.perf_counter() - start) / (256 * actions)
    row = {"policy": name, "kind": "traced, %d checks" % config.checks if config.checks else "CNN",
           "act_median_ms": float(np.median(act)), "act_p90_ms": float(np.percentile(act, 90)),
           "bare_forward_median_ms": float(np.median(bare)), "batched_ms_per_task_action": batched}
    print(f"{name:34s} act median {row['act_median_ms']:6.2f} ms (p90 {row['act_p90_ms']:6.2f}); bare cnn_forward of one task "
          f"{row['bare_forward_median_ms']:6.2f} ms (act / bare {row['act_median_ms'] / row['bare_forward_median_ms']:.2f}x); "
          f"batched evaluator {batched:6.2f} ms per task and action (act / batched {row['act_median_ms'] / batched:.1f}x)")
    return row


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--calls", type=int, default=200)
    p.add_argument("--out", help="also write the figures to this JSON file")
    args = p.parse_args()
    rows = [measure(name, args.calls) for name in POLICIES]
    if args.out:
        write_json(args.out, {"command": "bench/bench_act.py", "cpu": cpu_model(), "torch_threads": torch.get_num_threads(),
                              "calls": args.calls, "rows": rows})


if __name__ == "__main__":
    main()
