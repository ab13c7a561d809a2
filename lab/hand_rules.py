"""How far one linear filter can go: hand-written pick and place rules on the 32-node thread or the cable.

    .venv/bin/python -m lab.hand_rules                    # writes results/hand-rules.json
    .venv/bin/python -m lab.hand_rules --backend mujoco   # the cable: results/hand-rules-mujoco.json

The improved presets' CNN is one layer of 33 x 33 kernels: its pick is the argmax over the
thread's cells of a linear filter of the input maps, its place the argmax over the goal's
cells of another. Scored here on seed 0's 512 final tasks: the heuristic's non-linear rules
(distance transforms); a pick that is linear (the thread cell with the most goal-only cells
nearby, Gaussian weights of width sigma); places that are linear (the goal cell with the
least thread nearby, Gaussian weights, within a kernel's reach of 16 cells or unlimited);
and the best node of the thread found by simulating every one (the ceiling of the pick).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evolve.baselines import heuristic_action
from evolve.policy import decode
from evolve.scoring import stream
from lab.cli import parser, run
from mjthread import make_backend, make_tasks, task_score
from mjthread.files import write_json
from mjthread.geometry import cell_to_point

R = 48
HERE = Path(__file__).resolve().parent.parent / "results"
"""The results folder."""


def gaussian_density(masks: np.ndarray, sources: np.ndarray, sigma: float, reach: float | None) -> np.ndarray:
    """Per task, for each cell of `masks`: the sum over `sources` cells of exp(-d^2 / 2 sigma^2) (d in cells, up to `reach`)."""
    rows, cols = np.divmod(np.arange(R * R), R)
    xy = np.stack([cols, rows], axis=-1).astype(np.float64)
    out = np.full((len(masks), R * R), np.nan)
    for t, (mask, source) in enumerate(zip(masks.reshape(len(masks), -1), sources.reshape(len(sources), -1))):
        cells, src = np.flatnonzero(mask), np.flatnonzero(source)
        d2 = ((xy[cells, None] - xy[None, src]) ** 2).sum(-1)
        weight = np.exp(-d2 / (2 * sigma * sigma)) * (d2 <= reach ** 2 if reach else 1.0)
        out[t, cells] = weight.sum(axis=1)
    return out


def main(argv: list[str] | None = None) -> None:
    p = parser("python -m lab.hand_rules", "hand-written pick and place rules on seed 0's 512 final tasks")
    p.add_argument("--backend", choices=("kinematic", "mujoco"), default="kinematic", help="the thread (default kinematic)")
    args = p.parse_args(argv)
    out = HERE / ("hand-rules.json" if args.backend == "kinematic" else f"hand-rules-{args.backend}.json")
    backend = make_backend(args.backend)
    tasks = make_tasks(backend, 512, moves=1, rng=stream(0, "final"))
    current, goal = backend.observe(tasks.start, R) > 0, backend.observe(tasks.goal, R) > 0
    goal_only = goal & ~current
    T = len(tasks)

    def play(pick: np.ndarray, place: np.ndarray) -> float:
        maps = np.zeros((T, 2, R * R))
        maps[np.arange(T), 0, pick] = maps[np.arange(T), 1, place] = 1.0
        node, target = decode(maps.reshape(T, 2, R, R), tasks.start)
        return float(task_score(backend.apply(tasks.start, node, target), tasks.start, tasks.goal).mean())

    pick_h, place_h = heuristic_action(current, goal)
    blob = np.nanargmax(np.where(current.reshape(T, -1), gaussian_density(current, goal_only, 8.0, None), -np.inf), axis=1)
    near = np.nanargmax(np.where(current.reshape(T, -1), gaussian_density(current, goal_only, 8.0, 16.0), -np.inf), axis=1)
    rows = {"heuristic pick, heuristic place": play(pick_h, place_h),
            "linear pick (goal-only density, sigma 8), heuristic place": play(blob, place_h),
            "linear pick within 16 cells, linear place (sigma 2) within 16 cells": play(
                near, np.nanargmin(np.where(goal.reshape(T, -1), gaussian_density(goal, current, 2.0, 16.0), np.inf), axis=1))}
    for sigma in (2.0, 3.0, 4.0, 8.0):
        for reach in (16.0, None):
            density = gaussian_density(goal, current, sigma, reach)
            place = np.nanargmin(np.where(goal.reshape(T, -1), density, np.inf), axis=1)
            rows[f"linear pick, linear place (least thread nearby, sigma {sigma:g}, "
                 f"{'reach 16 cells' if reach else 'unlimited reach'})"] = play(blob, place)
    best = np.full(T, np.inf)
    target = cell_to_point(*np.divmod(place_h, R), R)
    for node in range(backend.n_nodes):
        best = np.minimum(best, task_score(backend.apply(tasks.start, np.full(T, node), target), tasks.start, tasks.goal))
    rows["best node by simulation, heuristic place"] = float(best.mean())
    command = "python -m lab.hand_rules" + ("" if args.backend == "kinematic" else f" --backend {args.backend}")
    write_json(out, {"tasks": T, "seed": 0, "backend": args.backend, "command": command, "mean_scores": rows})
    for name, value in rows.items():
        print(f"{value:.3f}  {name}")


if __name__ == "__main__":
    run(main, "python -m lab.hand_rules")
