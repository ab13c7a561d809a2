"""Cost per action of the traced policy's checks on the cable: the kinematic thread, the fitted model, the cable
itself, and the fitted model's best moves checked again on the cable (`verify`).

    .venv/bin/python bench/bench_checks.py [--tasks 16] [--policy closed-loop-traced-shift-k16-s0]

One action of the traced policy (16 checks: 32 candidate moves per task) on one-step cable tasks,
the actor alone (tracing or tracking, the CNN, the checks; not the action's own simulation), with each kind of
check, beside the baseline in the same run: the cable simulating the action itself once per task.
Prints milliseconds per task and action and the ratio to that baseline.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import evolve
from evolve.actors import make_actor
from evolve.ensemble import population_kernels
from evolve.paint import PaintCache
from mjthread import make_backend, make_tasks


CHECKS = ({"model": "kinematic"}, {"model": "cable"}, {"model": "world"}, {"model": "cable", "verify": 8},
          {"model": "cable", "checks": 32, "verify": 8}, {"model": "cable", "checks": 32, "verify": 8, "track": True, "smooth": 1})
"""The kinds of check measured: policy options over the policy's own (a tracking one timed on its second action,
when it fits its first check's prediction to the raster)."""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", type=int, default=16)
    p.add_argument("--policy", default="closed-loop-traced-shift-k16-s0")
    args = p.parse_args()
    cable = make_backend("mujoco")
    policy = evolve.load_policy(args.policy)
    tasks = make_tasks(cable, args.tasks, moves=1, rng=np.random.default_rng(5))
    views, goal_view = cable.observe(tasks.start), cable.observe(tasks.goal)
    kernels = population_kernels([policy.ensemble], policy.config.kernel_size, PaintCache())
    began = time.perf_counter()
    cable.apply(tasks.start, tasks.nodes[:, 0], tasks.targets[:, 0])  # the moves that made the goals: a typical action
    action = 1000 * (time.perf_counter() - began) / args.tasks
    print(f"the cable simulating one action, {args.tasks} together: {action:.1f} ms per task (baseline)")
    for options in CHECKS:
        actor = make_actor(kernels, policy.config.policy_config.__class__(**{**policy.config.policy, **options}), cable)
        goal = actor.goal(goal_view)
        if options.get("track"):
            actor.act(views, goal, states=tasks.start)
        began = time.perf_counter()
        actor.act(views, goal, states=tasks.start)
        ms = 1000 * (time.perf_counter() - began) / args.tasks
        what = ", ".join(f"{k} {v}" for k, v in options.items())
        print(f"checks with {what:30s}: {ms:8.1f} ms per task and action ({ms / action:.2f}x the action's own simulation)")


if __name__ == "__main__":
    main()
