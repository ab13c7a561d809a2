"""Where a two-step goal's node order is lost: the nearest two-move plans, on exact and on traced lines.

    .venv/bin/python -m lab.inverse --seeds 0 1 2 --tasks 64

`lab.orientation` searches moves that put a node onto its goal node; the moves that made a
two-step goal do not (the second drags the first node off its target). Here the first move's
target is searched continuously: for the `--candidates` best pairs (k, j) of that search, a
pattern search over k's target, then j onto its goal node. Run towards the goal in both node
orders, it tells the order where the true one has the nearer plan (`identified`), on four kinds
of line: the exact nodes of start and goal, each of the two traced from its raster with the
other exact, and both traced (what a policy sees). Each traced line is turned to match its
nodes, so that the true order is defined. From the exact start, the nearest plan in the reversed
order ends in a state whose raster differs from the goal's by `differing` cells (median), and
is the goal's raster cell for cell on `twins` of the tasks: those goals no policy that sees only
rasters can tell from a goal with the other node order.
Tasks: the first `--tasks` two-step tasks of each seed's "final" stream (those of the shelf's evaluations).
"""

from __future__ import annotations

import sys

import numpy as np

from evolve.scoring import stream
from lab.cli import out_file, parser, run, seed_type
from lab.orientation import move_distances, reversed_to
from lab.traced_planner import HERE
from lab.traced_rules import R
from mjthread import make_backend, make_tasks
from mjthread.cli import bounded_int
from mjthread.files import write_json
from mjthread.geometry import FIELD_HALF, distance
from mjthread.trace import trace

DIRECTIONS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1]], float)
"""The pattern search's eight directions."""
STEPS = 0.3 / 2.0 ** np.arange(7)
"""The pattern search's step lengths, field units (0.3 down to 0.005)."""


def two_moves(model, line, k, first, j, goal):
    """The states after node k onto `first` (R, 2), then node j onto its goal node: (R, n, 2)."""
    return model.apply(model.apply(line, k, first), j, goal[np.arange(len(goal)), j])


def searched_plans(model, line: np.ndarray, goal: np.ndarray, k: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Plans of node k onto a target searched from goal[k], then node j onto goal[j], one per row
    of `line`, `goal` (R, n, 2), k, j (R,): the distance of each to the goal (R,) and its first target (R, 2)."""
    target = goal[np.arange(len(goal)), k]
    value = distance(two_moves(model, line, k, target, j, goal), goal)
    lines, ks, js, goals = (np.repeat(a, len(DIRECTIONS), axis=0) for a in (line, k, j, goal))
    for step in STEPS:
        tries = np.clip(target[:, None] + step * DIRECTIONS, -FIELD_HALF, FIELD_HALF)  # (R, 8, 2)
        reached = distance(two_moves(model, lines, ks, tries.reshape(-1, 2), js, goals), goals).reshape(len(goal), -1)
        best = reached.argmin(axis=1)
        better = reached[np.arange(len(goal)), best] < value
        value[better], target[better] = reached[better, best[better]], tries[better, best[better]]
    return value, target


def nearest_plan(model, line: np.ndarray, goal: np.ndarray, candidates: int) -> tuple[np.ndarray, np.ndarray]:
    """The nearest two-move plan found from `line` to `goal` (T, n, 2): its distance to the goal (T,) and end state (T, n, 2)."""
    T, n = line.shape[:2]
    pairs = move_distances(model, line, goal, 2)[1].reshape(T, n * n)
    top = np.argsort(pairs, axis=1, kind="stable")[:, :candidates].ravel()
    rows = np.repeat(np.arange(T), candidates)
    value, first = searched_plans(model, line[rows], goal[rows], top // n, top % n)
    best = np.arange(T) * candidates + value.reshape(T, -1).argmin(axis=1)
    return value[best], two_moves(model, line[rows[best]], top[best] // n, first[best], top[best] % n, goal[rows[best]])


def traced(backend, states: np.ndarray) -> np.ndarray:
    """The states' rasters traced into lines, each turned to the node order of its state: (T, n, 2)."""
    line = trace(backend.observe(states, R), backend.n_nodes)[0]
    return np.where(reversed_to(line, states)[:, None, None], line[:, ::-1], line)


def study(backend, tasks, candidates: int) -> dict:
    """Identification on each kind of line, and the reversed goals' twins, for two-step `tasks`."""
    start, goal = tasks.start, tasks.goal
    start_line, goal_line = traced(backend, start), traced(backend, goal)
    entry = {"trace_error": {"start": float(distance(start_line, start).mean()), "goal": float(distance(goal_line, goal).mean())}}
    for name, line, target in (("nodes", start, goal), ("start traced", start_line, goal),
                               ("goal traced", start, goal_line), ("both traced", start_line, goal_line)):
        ordered, ordered_end = nearest_plan(backend, line, target, candidates)
        turned, turned_end = nearest_plan(backend, line, target[:, ::-1], candidates)
        entry[name] = {"identified": float((ordered < turned).mean()), "ordered": float(np.median(ordered)), "reversed": float(np.median(turned))}
        if name == "nodes":
            differing = (backend.observe(turned_end, R) != backend.observe(goal, R)).reshape(len(goal), -1).sum(axis=1)
            entry |= {"differing": float(np.median(differing)), "twins": float((differing == 0).mean())}
    return entry


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.inverse", __doc__.splitlines()[0])
    p.add_argument("--seeds", type=seed_type, nargs="+", default=[0, 1, 2], help="task seeds (default 0 1 2)")
    p.add_argument("--tasks", type=bounded_int(1, 4096), default=64, help="two-step tasks per seed (default 64)")
    p.add_argument("--candidates", type=bounded_int(1, 1024), default=32, help="move pairs whose first target is searched (default 32)")
    p.add_argument("--nodes", type=bounded_int(2, 64), default=32, help="nodes per thread (default 32)")
    p.add_argument("--out", type=out_file, default=HERE / "inverse.json", help="JSON output (default results/inverse.json)")
    args = p.parse_args(argv)
    backend = make_backend("kinematic", n_nodes=args.nodes)
    args.candidates = min(args.candidates, args.nodes ** 2)
    rows = []
    for seed in args.seeds:
        tasks = make_tasks(backend, args.tasks, moves=2, rng=stream(seed, "final"))
        rows.append({"seed": seed, **study(backend, tasks, args.candidates)})
        print(f"seed {seed}: identified " + ", ".join(f"{k} {rows[-1][k]['identified']:.3f}" for k in ("nodes", "start traced", "goal traced", "both traced"))
              + f"; twins {rows[-1]['twins']:.3f}, differing {rows[-1]['differing']:.0f} cells", flush=True)
    write_json(args.out, {"command": "python -m lab.inverse " + " ".join(argv if argv is not None else sys.argv[1:]),
                          "backend": "kinematic", "model": "kinematic", "nodes": args.nodes, "tasks": args.tasks,
                          "candidates": args.candidates, "moves": 2, "rows": rows})
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.inverse")
