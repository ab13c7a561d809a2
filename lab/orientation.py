"""Which end is which: how much of a goal's node order the two rasters hold, and what guessing it costs.

    .venv/bin/python -m lab.orientation --seeds 0 1 2 --tasks 128

A binary raster does not show which end of the thread is node 0, yet the paper's score of a
one- or two-step task is ordered: a policy that sees only rasters has to infer the order from
how the goal came about. For each task this searches for the goal from the start in both node
orders, with the exact node positions and the exact (kinematic) model: every node onto its
counterpart (one-step tasks), or every pair of such moves (two-step tasks). The order whose best
plan ends nearer is the guess. `identified` is the share of tasks guessed right; `price` is the
score of reaching the reversed goal exactly, D(goal reversed, goal) / D(start, goal); `guessed`
is the mean score of an executor that reaches the guessed goal exactly, so that a wrong guess
pays its price. Then whole episodes of the same search on traced lines (`mjthread.trace`), moving the
first node of the best plan each action, or none when no plan beats staying: with the order
chosen by the search (rasters only, a model-based baseline) and with the order given (privileged).
Tasks: `--tasks` drawn from each seed's "final" stream (at 512, those of the shelf's evaluations).
"""

from __future__ import annotations

import sys

import numpy as np

from evolve.scoring import stream
from lab.cli import out_file, parser, run, seed_type
from lab.traced_planner import HERE, nearest_node, play, summary
from mjthread import make_backend, make_tasks
from mjthread.cli import bounded_int
from mjthread.files import write_json
from mjthread.geometry import distance
from mjthread.trace import trace

ACTIONS = {1: 4, 2: 6}
"""Actions per episode for goals of each number of moves (the closed-loop presets')."""


def move_distances(model, line: np.ndarray, goal: np.ndarray, depth: int) -> tuple[np.ndarray, np.ndarray | None]:
    """Distances to `goal` (T, n, 2) of every plan of one move, a node k of `line` onto the same
    node of `goal` predicted by `model` (T, n), and with `depth` 2 of every pair of such moves,
    k then j (T, n, n; None with `depth` 1)."""
    T, n = line.shape[:2]
    goals, rows = np.repeat(goal, n, axis=0), np.arange(T * n)
    ones, pairs = np.empty((T, n)), np.empty((T, n, n)) if depth == 2 else None
    for k in range(n):
        after = model.apply(line, np.full(T, k), goal[:, k])
        ones[:, k] = distance(after, goal)
        if depth == 2:
            pairs[:, k] = distance(model.apply(np.repeat(after, n, axis=0), rows % n, goals[rows, rows % n]), goals).reshape(T, n)
    return ones, pairs


def best_plan(model, line: np.ndarray, goal: np.ndarray, depth: int) -> tuple[np.ndarray, np.ndarray]:
    """The best plan of up to `depth` (1 or 2) moves, each a node of `line` onto the same node of
    `goal` (T, n, 2), predicted by `model`: its distance to the goal (T,) (staying included) and
    its first node (T,) (-1: stay)."""
    ones, pairs = move_distances(model, line, goal, depth)
    reached = ones if pairs is None else np.minimum(ones, pairs.min(axis=2))
    stay = distance(line, goal)
    better = reached.min(axis=1) < stay
    return np.where(better, reached.min(axis=1), stay), np.where(better, reached.argmin(axis=1), -1)


def reversed_to(line: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Whether each line (T, n, 2) runs the other way round from its nodes (T, n, 2): (T,) bool."""
    return distance(line, nodes[:, ::-1]) < distance(line, nodes)


def reversed_is_better(model, line: np.ndarray, goal: np.ndarray, depth: int) -> np.ndarray:
    """Whether the best plan onto the goal in reversed node order ends nearer than in the given order: (T,) bool."""
    return best_plan(model, line, goal[:, ::-1], depth)[0] < best_plan(model, line, goal, depth)[0]


def play_search(backend, model, tasks, depth: int, actions: int, order: str) -> tuple[np.ndarray, np.ndarray]:
    """Episodes of the plan search on traced lines: the score after each action (T, K) and the actions taken (T,).
    order: how the traced line's node order is matched to the goal line's, "searched" before every
    action, "kept" (searched before the first, then the order of the search's own prediction of
    the line, which it remembers) or "given" by the true nodes (privileged)."""
    predicted = None

    def choose(state, view, goal_view, goal_lines):
        nonlocal predicted
        line, rows = trace(view, backend.n_nodes)[0], np.arange(len(state))
        plan, first = lambda rows, lines: best_plan(model, lines, goal_lines[rows], depth), None
        if order == "given":
            flip = reversed_to(line, state) != reversed_to(goal_lines, tasks.goal)
        elif order == "kept" and predicted is not None:
            flip = reversed_to(line, predicted)
        else:
            value, first = plan(rows, line)
            flip = best_plan(model, line, goal_lines[:, ::-1], depth)[0] < value
        if first is None:
            first = np.full(len(rows), -1)
            first[~flip] = plan(~flip, line[~flip])[1]
        line = np.where(flip[:, None, None], line[:, ::-1], line)
        first[flip] = plan(flip, line[flip])[1]  # each line is planned once, in the order matched to the goal's
        k = np.maximum(first, 0)
        predicted = np.where((first >= 0)[:, None, None], model.apply(line, k, goal_lines[rows, k]), line)
        return np.where(first >= 0, nearest_node(state, line[rows, k]), -1), goal_lines[rows, k]

    return play(backend, tasks, actions, choose)


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.orientation", __doc__.splitlines()[0])
    p.add_argument("--seeds", type=seed_type, nargs="+", default=[0, 1, 2], help="task seeds (default 0 1 2)")
    p.add_argument("--tasks", type=bounded_int(1, 4096), default=128, help="tasks per seed (default 128)")
    p.add_argument("--nodes", type=bounded_int(2, 64), default=32, help="nodes per thread (default 32)")
    p.add_argument("--out", type=out_file, default=HERE / "orientation.json", help="JSON output (default results/orientation.json)")
    args = p.parse_args(argv)
    backend = make_backend("kinematic", n_nodes=args.nodes)
    rows = []
    for moves in ACTIONS:
        for seed in args.seeds:
            tasks = make_tasks(backend, args.tasks, moves=moves, rng=stream(seed, "final"))
            start, goal = tasks.start, tasks.goal
            wrong = reversed_is_better(backend, start, goal, moves)
            price = distance(goal[:, ::-1], goal) / distance(start, goal)
            entry = {"moves": moves, "seed": seed, "actions": ACTIONS[moves], "identified": float(1 - wrong.mean()),
                     "ordered_nearer": float((distance(start, goal) < distance(start, goal[:, ::-1])).mean()),
                     "price": float(price.mean()), "guessed": float(np.where(wrong, price, 0.0).mean())}
            for name, order in (("search", "searched"), ("search, order kept", "kept"), ("search, order given", "given")):
                steps, taken = play_search(backend, backend, tasks, moves, ACTIONS[moves], order)
                entry[name] = {**summary(steps), "actions": float(taken.mean())}
            rows.append(entry)
            print(f"{moves}-step seed {seed}: identified {entry['identified']:.3f}, price {entry['price']:.3f}, guessed exactly {entry['guessed']:.3f}; "
                  f"search {entry['search']['mean']:.3f}, order kept {entry['search, order kept']['mean']:.3f}, order given {entry['search, order given']['mean']:.3f}", flush=True)
    write_json(args.out, {"command": "python -m lab.orientation " + " ".join(argv if argv is not None else sys.argv[1:]),
                          "backend": "kinematic", "model": "kinematic", "nodes": args.nodes, "tasks": args.tasks, "score": "paper",
                          "model_based": ["search", "search, order kept"], "privileged": ["search, order given"], "rows": rows})
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.orientation")
