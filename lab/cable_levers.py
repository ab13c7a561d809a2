"""Levers of the traced policy on the cable's one-step goals, tried on tasks of their own.

    python -m lab.cable_levers [--tasks 48] [--seed 777] [--rows levers|cable-checks|random-margins|estimate|tracked-margins] [--policy NAME] [--out FILE]

The shelf's traced policy with 16 checks (`closed-loop-traced-shift-k16-s0`) on one-step cable tasks
(4 actions) of a seed apart from the evaluations' (so that no lever is tuned on the tasks it is
reported on), each row one change: what its checks predict with (the kinematic thread, the fitted
model, the cable itself), more checks, a margin the predicted gain must exceed, a pattern search of
the place target on the model, the direct raster instead of the camera. The score after each action
is kept: whether a lever helps the first action or only stops the later ones from undoing it.
`--rows cable-checks` tries the checks on the cable for another policy (`--policy`), `--rows random-margins`
the margin of verified checks on random goals (10 actions), `--rows estimate` where the checks start from there,
`--rows tracked-margins` the margin of tracked checks on one-step goals.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

from evolve import shelf
from evolve.scoring import config_evaluator, stream
from lab.cli import out_file, parser, run, seed_type
from mjthread import make_backend, make_tasks
from mjthread.cli import bounded_int
from mjthread.files import write_json

ROWS = (
    ("checks on the kinematic thread", {"model": "kinematic"}, "render"),
    ("checks on the fitted model", {"model": "cable"}, "render"),
    ("fitted model, 32 checks", {"model": "cable", "checks": 32}, "render"),
    ("fitted model, 64 checks", {"model": "cable", "checks": 64}, "render"),
    ("fitted model, margin 0.01", {"model": "cable", "margin": 0.01}, "render"),
    ("fitted model, margin 0.02", {"model": "cable", "margin": 0.02}, "render"),
    ("fitted model, 2 rounds of place search", {"model": "cable", "refine": 2}, "render"),
    ("fitted model, 4 rounds of place search, margin 0.02", {"model": "cable", "refine": 4, "margin": 0.02}, "render"),
    ("fitted model, the direct raster", {"model": "cable"}, "raster"),
    ("checks on the cable itself (privileged: a simulator in the loop)", {"model": "world"}, "render"),
)
"""Each lever: its name, the policy options it changes, the cable's observation."""

CABLE_CHECK_ROWS = (
    ("checks on the fitted model (the policy's own)", {}, "raster"),
    ("checks on the cable itself", {"model": "world"}, "raster"),
    ("the cable itself, margin 0", {"model": "world", "margin": 0.0}, "raster"),
    ("the cable itself, 2 rounds of place search", {"model": "world", "refine": 2}, "raster"),
    ("fitted model, its best 4 checked again on the cable", {"verify": 4}, "raster"),
    ("fitted model, its best 8 checked again on the cable", {"verify": 8}, "raster"),
    ("fitted model, 32 checks, the best 8 again on the cable", {"checks": 32, "verify": 8}, "raster"),
    ("fitted model, 2 rounds of place search, the best 8 again on the cable", {"refine": 2, "verify": 8}, "raster"),
    ("fitted model, 32 checks, the best 16 again on the cable", {"checks": 32, "verify": 16}, "raster"),
    ("fitted model, 64 checks, the best 8 again on the cable", {"checks": 64, "verify": 8}, "raster"),
    ("fitted model, 64 checks, the best 16 again on the cable", {"checks": 64, "verify": 16}, "raster"),
    ("fitted model, 64 checks, 2 rounds of search, the best 16 again on the cable", {"checks": 64, "refine": 2, "verify": 16}, "raster"),
    ("fitted model, 32 checks, the best 8 again on the cable, margin 0.03", {"checks": 32, "verify": 8, "margin": 0.03}, "raster"),
    ("fitted model, 32 checks, the best 8 again on the cable, the observed stop rule", {"checks": 32, "verify": 8, "stop": "observed"},
     "raster"),
)
"""Levers of the checks on the cable for a policy trained there (`--rows cable-checks`): each row as in ROWS."""

MARGIN_ROWS = tuple((f"32 checks, the best 8 again on the cable, margin {m:g}", {"checks": 32, "verify": 8, "margin": m}, "raster")
                    for m in (0.02, 0.01, 0.005, 0.0))
"""The margin with verified checks on random goals (10 actions, `--rows random-margins`), where the policy stops early."""

VERIFIED = {"checks": 32, "verify": 8, "margin": 0.005}
ESTIMATE_ROWS = (
    ("fitted model (the policy's own)", {}, "raster"),
    ("fitted model, a lookahead of 2", {"lookahead": 2}, "raster"),
    ("fitted model, the traces smoothed once", {"smooth": 1}, "raster"),
    ("fitted model, tracking the thread", {"track": True}, "raster"),
    ("fitted model, tracking, smoothed once", {"track": True, "smooth": 1}, "raster"),
    ("fitted model, tracking, smoothed once, a lookahead of 2", {"track": True, "smooth": 1, "lookahead": 2}, "raster"),
    ("32 checks, the best 8 again on the cable, margin 0.005", VERIFIED, "raster"),
    ("the same, a lookahead of 2", {**VERIFIED, "lookahead": 2}, "raster"),
    ("the same, the traces smoothed once", {**VERIFIED, "smooth": 1}, "raster"),
    ("the same, tracking the thread", {**VERIFIED, "track": True}, "raster"),
    ("the same, tracking, smoothed once", {**VERIFIED, "track": True, "smooth": 1}, "raster"),
)
"""Where the checks start from, on random goals (10 actions, `--rows estimate`): the traced line as it is, smoothed,
or the last check's prediction fitted to the raster (`track`); and a lookahead of one more move."""

TRACKED_MARGIN_ROWS = tuple((f"32 checks, the best 8 again on the cable, tracking, smoothed once, margin {m:g}",
                             {"checks": 32, "verify": 8, "track": True, "smooth": 1, "margin": m}, "raster") for m in (0.02, 0.03, 0.04))
"""The margin of tracked, verified checks on one-step goals (`--rows tracked-margins`), whose later actions undo the first."""

ROW_SETS = {"levers": (ROWS, "moves", 4), "cable-checks": (CABLE_CHECK_ROWS, "moves", 4), "random-margins": (MARGIN_ROWS, "random", 10),
            "estimate": (ESTIMATE_ROWS, "random", 10), "tracked-margins": (TRACKED_MARGIN_ROWS, "moves", 4)}
"""Each `--rows` choice: its rows, the goals of its tasks and the actions of an episode."""


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.cable_levers", __doc__.splitlines()[0])
    p.add_argument("--tasks", type=bounded_int(1, 4096), default=48, help="cable tasks (default 48)")
    p.add_argument("--seed", type=seed_type, default=777, help="seed of the tasks (default 777, apart from the evaluations')")
    p.add_argument("--policy", default="closed-loop-traced-shift-k16-s0", help="the shelf's traced policy")
    p.add_argument("--rows", choices=sorted(ROW_SETS), default="levers",
                   help="ROWS (default), CABLE_CHECK_ROWS (the checks on the cable), MARGIN_ROWS or ESTIMATE_ROWS (random goals), "
                        "TRACKED_MARGIN_ROWS")
    p.add_argument("--out", type=out_file, help="JSON output (default results/cable-levers.json)")
    args = p.parse_args(argv)
    policy = shelf.load(args.policy)
    backends = {view: make_backend("mujoco", observation=view) for view in ("render", "raster")}
    chosen, goals, actions = ROW_SETS[args.rows]
    tasks = make_tasks(backends["render"], args.tasks, moves=1, rng=stream(args.seed, "final"), goals=goals)
    rows = []
    for name, options, view in chosen:
        config = dataclasses.replace(policy.config, policy={**policy.config.policy, **options})
        began = time.perf_counter()
        rollout = config_evaluator(config, backends[view], actions).rollout([policy.ensemble], tasks)
        rows.append({"lever": name, "options": options, "observation": view, "mean": float(rollout.scores[0].mean()),
                     "per_action": [float(v) for v in rollout.per_action[0].mean(axis=0)],
                     "actions": float(rollout.taken[0].mean()), "failed": int(rollout.failed),
                     "seconds": round(time.perf_counter() - began, 1)})
        print(f"{name}: {rows[-1]['mean']:.3f} (after each action {' '.join(f'{v:.3f}' for v in rows[-1]['per_action'])})", flush=True)
    out = args.out or Path(__file__).resolve().parent.parent / "results" / "cable-levers.json"
    write_json(out, {"command": "python -m lab.cable_levers " + " ".join(argv if argv is not None else sys.argv[1:]),
                     "policy": args.policy, "levers": args.rows, "tasks": args.tasks, "seed": args.seed, "goals": goals, "actions": actions,
                     "score": "paper" if goals == "moves" else "order-free", "rows": rows})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.cable_levers")
