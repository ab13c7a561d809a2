"""Where a one-step policy loses its score: its pick and place against the generating move's.

    .venv/bin/python -m lab.pick_place runs/mujoco-improved-one-step-s1   # writes results/pick-place-RUN.json

On the run's own 512 final tasks (the same as its final.json), the run's best policy and the
heuristic: how often each picks the moved node (exactly, within 2 nodes, an end of the
thread), how far each place lands from the move's target, and the scores of every pairing
of {policy, heuristic, true} picks with {policy, heuristic, true} places.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from evolve.baselines import heuristic_move
from evolve.run import Run
from evolve.scoring import stream
from lab.cli import parser, run, tasks_type
from mjthread import make_tasks, task_score
from mjthread.files import write_json

HERE = Path(__file__).resolve().parent.parent / "results"
"""The results folder."""


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.pick_place", __doc__.split("\n\n")[0])
    p.add_argument("run", type=Path, help="a finished one-step run folder")
    p.add_argument("--tasks", type=tasks_type, default=512, help="final tasks (default 512, as final.json)")
    args = p.parse_args(argv)
    run = Run.open(args.run)
    cfg = run.config
    if cfg.moves != 1 or cfg.actions or cfg.goals != "moves":
        raise ValueError(f"{args.run} trained on {cfg.moves}-move tasks with {cfg.actions} actions and {cfg.goals} goals: "
                         f"this analysis compares one move with the one that made the goal, so it takes one-step runs only")
    if run.final() is None:
        raise ValueError(f"{args.run} has not finished training (no final.json)")
    backend = run.backend()
    tasks = make_tasks(backend, args.tasks, moves=1, rng=stream(cfg.seed, "final"), threshold=cfg.threshold)
    rollout = run.evaluator(backend).rollout([run.best()], tasks)
    R, T = cfg.resolution, len(tasks)
    heuristic_node, heuristic_target = heuristic_move(backend.observe(tasks.start, R), backend.observe(tasks.goal, R),
                                                      tasks.start)
    nodes = {"policy": rollout.nodes[0, :, 0], "heuristic": heuristic_node, "true": tasks.nodes[:, 0]}
    targets = {"policy": rollout.targets[0, :, 0], "heuristic": heuristic_target, "true": tasks.targets[:, 0]}
    ends = [0, backend.n_nodes - 1]
    picks = {name: {"exact": float((n == nodes["true"]).mean()), "within_2_nodes": float((abs(n - nodes["true"]) <= 2).mean()),
                    "an_end": float(np.isin(n, ends).mean())} for name, n in nodes.items()}
    places = {name: float(np.linalg.norm(t - targets["true"], axis=1).mean()) for name, t in targets.items()}
    pairs = {}
    for a, b in itertools.product(nodes, targets):
        after = backend.apply(tasks.start, nodes[a], targets[b])
        pairs[f"{a} pick, {b} place"] = float(task_score(after, tasks.start, tasks.goal).mean())
    out = HERE / f"pick-place-{args.run.name}.json"
    write_json(out, {"run": args.run.name, "backend": backend.name, "tasks": T, "seed": cfg.seed,
                     "command": f"python -m lab.pick_place {args.run}", "picks": picks,
                     "place_distance_to_target": places, "mean_scores": pairs})
    for name, value in pairs.items():
        print(f"{value:.3f}  {name}")
    for name in nodes:
        print(f"{name:9s} picks the moved node {100 * picks[name]['exact']:.0f}% (within 2: {100 * picks[name]['within_2_nodes']:.0f}%, "
              f"an end: {100 * picks[name]['an_end']:.0f}%), places {places[name]:.3f} from its target")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.pick_place")
