"""Hand-written rules in the closed loop: do linear pick and place rules improve a state they did not start from?

    .venv/bin/python -m lab.closed_loop_rules        # writes results/hand-rules-closed-loop.json

On 256 one-step tasks of the 32-node thread (the "final" stream of seed 777), each rule acts
6 times on what it observes, never stopping; the mean score after every action is recorded.
The rules are those of `lab.hand_rules` (the pick: the thread cell with the most goal-only cells
nearby; the global place: the goal cell with the least thread nearby) and a local place for
corrections: the goal-only cell nearest the pick, less `weight` times the thread nearby (what
a one-layer CNN with the `pick` input map can express).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evolve.policy import decode
from evolve.scoring import stream
from lab.cli import parser, run
from lab.hand_rules import R, gaussian_density
from mjthread import make_backend, make_tasks, task_score
from mjthread.files import write_json

HERE = Path(__file__).resolve().parent.parent / "results"
"""The results folder."""
ACTIONS = 6


def blob_pick(current: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The thread cell with the most goal-only cells nearby (Gaussian, sigma 8 cells): (T,) cell indices."""
    density = gaussian_density(current, goal & ~current, 8.0, None)
    return np.nanargmax(np.where(current.reshape(len(current), -1), density, -np.inf), axis=1)


def global_place(current: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The goal cell with the least thread nearby (sigma 4 cells): (T,) cell indices."""
    density = gaussian_density(goal, current, 4.0, None)
    return np.nanargmin(np.where(goal.reshape(len(goal), -1), density, np.inf), axis=1)


def local_place(current: np.ndarray, goal: np.ndarray, pick: np.ndarray, weight: float) -> np.ndarray:
    """The goal-only cell nearest the pick, less `weight` x the thread nearby (sigma 2): (T,) cell indices
    (the pick's own cell where no goal cell is uncovered)."""
    T = len(current)
    uncovered = (goal & ~current).reshape(T, -1)
    rows, cols = np.divmod(np.arange(R * R), R)
    pick_rows, pick_cols = np.divmod(pick, R)
    value = -((rows - pick_rows[:, None]) ** 2 + (cols - pick_cols[:, None]) ** 2).astype(np.float64)
    if weight:
        value -= weight * np.nan_to_num(gaussian_density(goal, current, 2.0, None))
    place = np.where(uncovered, value, -np.inf).argmax(axis=1)
    return np.where(uncovered.any(axis=1), place, pick)


def main(argv: list[str] | None = None) -> None:
    p = parser("python -m lab.closed_loop_rules", __doc__.splitlines()[0])
    p.parse_args(argv)
    backend = make_backend("kinematic")
    tasks = make_tasks(backend, 256, moves=1, rng=stream(777, "final"))
    T, goal = len(tasks), backend.observe(tasks.goal, R) > 0
    rules = {"global pick and place, every action": None, **{f"global first, then local (weight {w:g})": w for w in (0.0, 5.0, 20.0)},
             "local from the first action (weight 5)": "local"}
    rows = {}
    for name, weight in rules.items():
        state, curve = tasks.start, []
        for action in range(ACTIONS):
            current = backend.observe(state, R) > 0
            pick = blob_pick(current, goal)
            if weight is None or (action == 0 and weight != "local"):
                place = global_place(current, goal)
            else:
                place = local_place(current, goal, pick, 5.0 if weight == "local" else weight)
            maps = np.zeros((T, 2, R * R))
            maps[np.arange(T), 0, pick] = maps[np.arange(T), 1, place] = 1.0
            node, target = decode(maps.reshape(T, 2, R, R), state)
            state = backend.apply(state, node, target)
            curve.append(float(task_score(state, tasks.start, tasks.goal).mean()))
        rows[name] = curve
        print(f"{name:45s} " + " / ".join(f"{v:.3f}" for v in curve), flush=True)
    write_json(HERE / "hand-rules-closed-loop.json", {
        "tasks": T, "moves": 1, "seed": 777, "actions": ACTIONS, "backend": "kinematic",
        "command": "python -m lab.closed_loop_rules", "per_action": rows})


if __name__ == "__main__":
    run(main, "python -m lab.closed_loop_rules")
