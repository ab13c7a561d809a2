"""How near the traced policy's estimates of the cable come to its nodes: a trace, a smoothed trace, and a
prediction fitted to the raster (`policy.track`).

    python -m lab.estimate [--tasks 128] [--seed 777] [--out FILE]

On the cable's rasters (one cell per node, `observation="raster"`) of random-goal tasks of a seed apart
from the evaluations': the start states and the goals traced with 0, 1 and 2 passes of smoothing; then one
random move of each start (a uniform node to a uniform target), after which the thread is either traced
afresh, or predicted by simulating the move on the cable from the smoothed trace of the start (what a
tracking policy's check predicts) and that prediction fitted to the new raster (`mjthread.trace.register`).
Each figure is the mean (and median) point distance to the nodes, the better order for a trace.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from evolve.actors import MAX_UNCOVERED, REGISTER_ROUNDS, nearness
from evolve.scoring import stream
from lab.cli import out_file, parser, run, seed_type, tasks_type
from mjthread import make_backend, make_tasks
from mjthread.files import write_json
from mjthread.geometry import FIELD_HALF, distance
from mjthread.trace import register, trace


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.estimate", __doc__.splitlines()[0])
    p.add_argument("--tasks", type=tasks_type, default=128, help="cable tasks (default 128)")
    p.add_argument("--seed", type=seed_type, default=777, help="seed of the tasks and moves (default 777)")
    p.add_argument("--out", type=out_file, help="JSON output (default results/estimate.json)")
    args = p.parse_args(argv)
    cable = make_backend("mujoco", observation="raster")
    n, tasks = cable.n_nodes, make_tasks(cable, args.tasks, moves=1, rng=stream(args.seed, "final"), goals="random")
    rows = [_row(f"{what}, traced, smooth {smooth}", nearness(trace(cable.observe(states), n, smooth)[0], states))
            for what, states in (("start", tasks.start), ("goal", tasks.goal)) for smooth in (0, 1, 2)]
    moves = np.random.default_rng(args.seed)
    node, target = moves.integers(0, n, args.tasks), moves.uniform(-0.8 * FIELD_HALF, 0.8 * FIELD_HALF, (args.tasks, 2))
    after = cable.apply(tasks.start, node, target)
    view = cable.observe(after)
    rows.append(_row("after a random move, traced afresh (smoothed once)", nearness(trace(view, n, 1)[0], after)))
    start = trace(cable.observe(tasks.start), n, 1)[0]
    start = np.where((distance(start, tasks.start) > distance(start[:, ::-1], tasks.start))[:, None, None], start[:, ::-1], start)
    predicted = cable.apply(start, node, target)  # the move simulated from the estimate, its points in the nodes' order
    rows.append(_row("after a random move, the prediction from the smoothed trace of the start", distance(predicted, after)))
    fitted, uncovered = register(view, predicted, cable.spacing, REGISTER_ROUNDS)
    rows.append(_row(f"the same, fitted to the new raster ({REGISTER_ROUNDS} rounds)", distance(fitted, after)))
    kept = uncovered <= MAX_UNCOVERED
    tracked = np.where(kept[:, None, None], fitted, trace(view, n, 1)[0])
    rows.append(_row(f"the same, traced afresh where the fit leaves over {MAX_UNCOVERED:.0%} of the cells empty "
                     f"({1 - kept.mean():.0%} of them)", nearness(tracked, after)))
    out = args.out or Path(__file__).resolve().parent.parent / "results" / "estimate.json"
    write_json(out, {"command": "python -m lab.estimate " + " ".join(argv if argv is not None else sys.argv[1:]),
                     "tasks": args.tasks, "seed": args.seed, "failed": int(cable.failures), "rows": rows})
    for row in rows:
        print(f"{row['estimate']}: {row['mean']:.4f} (median {row['median']:.4f})")
    print(f"wrote {out}")
    return 0


def _row(what: str, errors: np.ndarray) -> dict:
    return {"estimate": what, "mean": float(errors.mean()), "median": float(np.median(errors))}


if __name__ == "__main__":
    run(main, "python -m lab.estimate")
