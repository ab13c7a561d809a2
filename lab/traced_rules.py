"""Tracing the rasters: which node was moved, read from the two images along the thread.

    .venv/bin/python -m lab.traced_rules        # writes results/traced-rules.json

A move drags one node to the place and keeps every segment's length, so a node keeps its
position along the thread: the node at a fraction f of the way from one end of the goal
thread sat at f (or 1 - f, the other way round) of the way along the current one. These
rules order each raster's cells into a line (a walk from an end that goes as straight as
the cells allow) and act on that order, using nothing but the two rasters: the place is the
goal cell farthest from the thread (the heuristic's), the pick the thread cell at the same
fraction along the thread. The rasters do not say which end is which, and the rules differ
in how they choose: the two ends matched to the nearer goal ends ("ends"); both ways tried by
dragging the traced line and keeping the one whose raster matches the goal better ("drag
check", a model of the kinematic thread); or the true way, read from the node positions (a
privileged ceiling, never a policy's score). "largest shift" picks instead the thread cell
farthest from its own counterpart on the goal, placing it there. On 256 one-step tasks of
the 32-node thread (the "final" stream of seed 777, as `lab.closed_loop_rules`), each rule acts
4 times, never stopping; the mean score after every action is recorded, and how often each
choice of ends is right on the start states.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evolve.policy import decode
from evolve.scoring import stream
from lab.cli import parser, run
from mjthread import make_backend, make_tasks, task_score
from mjthread.geometry import cell_to_point
from mjthread.files import write_json
from mjthread.trace import Trace

HERE = Path(__file__).resolve().parent.parent / "results"
"""The results folder."""
R, ACTIONS, TASKS, SEED = 48, 4, 256, 777


def ends_match(current: Trace, goal: Trace) -> bool:
    """Whether the goal's fraction runs the current's way: its ends nearer the current's ends that way."""
    (a, b), (c, d) = current.ends, goal.ends
    gap = lambda i, j: np.linalg.norm(current.xy[i] - goal.xy[j])
    return gap(a, c) + gap(b, d) <= gap(a, d) + gap(b, c)


def farthest_goal_cell(current: Trace, goal: Trace) -> int:
    """The goal cell farthest from every thread cell."""
    gaps = np.linalg.norm(goal.xy[:, None] - current.xy[None], axis=2).min(axis=1)
    return int(gaps.argmax())


def act(rule: str, current: Trace, goal: Trace, state: np.ndarray, goal_state: np.ndarray, backend) -> tuple:
    """(pick cell, place cell) of `rule`; `state` and `goal_state` (n, 2) only for the privileged rule and the drag check's node count."""
    same = ends_match(current, goal)
    if rule == "true ends":
        same = (current.at(state[0]) < 0.5) == (goal.at(goal_state[0]) < 0.5)
    fraction = goal.fraction if same else 1.0 - goal.fraction
    if rule == "largest shift":
        match = np.abs(current.fraction[:, None] - fraction[None]).argmin(axis=1)
        k = int(np.linalg.norm(current.xy - goal.xy[match], axis=1).argmax())
        return current.xy[k], goal.xy[match[k]]
    place = farthest_goal_cell(current, goal)
    candidates = [fraction[place]]
    if rule == "drag check":
        candidates = [fraction[place], 1.0 - fraction[place]]
    best = None
    for f in candidates:
        pick = int(np.abs(current.fraction - f).argmin())
        if len(candidates) == 1:
            return current.xy[pick], goal.xy[place]
        n = len(state)
        target = cell_to_point(int(goal.xy[place, 0]), int(goal.xy[place, 1]), R)
        after = backend.observe(backend.apply(current.line(n)[None], np.array([round(f * (n - 1))]), target[None]), R)[0] > 0
        goal_raster = np.zeros((R, R), bool)
        goal_raster[tuple(goal.xy.astype(int).T)] = True
        mismatch = (after ^ goal_raster).sum() / max((after | goal_raster).sum(), 1)
        if best is None or mismatch < best[0]:
            best = (mismatch, pick)
    return current.xy[best[1]], goal.xy[place]


RULES = ("ends", "largest shift", "drag check", "true ends")


def main(argv: list[str] | None = None) -> None:
    p = parser("python -m lab.traced_rules", __doc__.splitlines()[0])
    p.parse_args(argv)
    backend = make_backend("kinematic")
    tasks = make_tasks(backend, TASKS, moves=1, rng=stream(SEED, "final"))
    T = len(tasks)
    goals = [Trace(g) for g in backend.observe(tasks.goal, R) > 0]
    starts = [Trace(c) for c in backend.observe(tasks.start, R) > 0]
    truth = np.array([(c.at(s[0]) < 0.5) == (g.at(e[0]) < 0.5) for c, g, s, e in zip(starts, goals, tasks.start, tasks.goal)])
    ends_right = float((np.array([ends_match(c, g) for c, g in zip(starts, goals)]) == truth).mean())
    print(f"ends matched the right way on {ends_right:.1%} of the start states")
    rows = {}
    for rule in RULES:
        state, curve = tasks.start, []
        for action in range(ACTIONS):
            traces = starts if action == 0 else [Trace(c) for c in backend.observe(state, R) > 0]
            maps = np.zeros((T, 2, R, R))
            for t in range(T):
                pick, place = act(rule, traces[t], goals[t], state[t], tasks.goal[t], backend)
                maps[t, 0, int(pick[0]), int(pick[1])] = maps[t, 1, int(place[0]), int(place[1])] = 1.0
            node, target = decode(maps, state)
            state = backend.apply(state, node, target)
            curve.append(float(task_score(state, tasks.start, tasks.goal).mean()))
        rows[rule] = curve
        print(f"{rule:15s} " + " / ".join(f"{v:.3f}" for v in curve), flush=True)
    write_json(HERE / "traced-rules.json", {
        "tasks": T, "moves": 1, "seed": SEED, "actions": ACTIONS, "backend": "kinematic", "score": "paper",
        "command": "python -m lab.traced_rules", "ends_right": ends_right, "per_action": rows,
        "privileged": ["true ends"]})


if __name__ == "__main__":
    run(main, "python -m lab.traced_rules")
