"""Collect finished runs into small result JSONs and the README's Table II comparison.

    .venv/bin/python -m lab.collect runs/paper-one-step-s0 runs/paper-one-step-s1 ...
    .venv/bin/python -m lab.collect --results results/paper-one-step-s0.json ...

For each run folder writes results/<folder name>.json (config essentials, the final
evaluation summaries and per-task scores of the policy and every baseline, the learning
curve's best and median, wall time and the CPUs it ran on), then prints a markdown table:
ours (mean and std of the per-task scores, pooled over seeds, and the per-seed means) beside the paper's Table II
and the baselines. With --results it reads such JSONs instead of run folders; a kinematic
one written before the heuristic baseline existed gets it added, after its final tasks have
been regenerated from the seed and checked against its stored random and oracle scores
(both backends are deterministic, the physics one bit for bit).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from evolve.run import Run, machines
from lab.cli import parser, run
from mjthread.files import read_json, write_text

PAPER = {1: (0.330, 0.16), 2: (0.387, 0.13)}
"""Table II of the paper: (score average, standard deviation) per number of moves."""
SCORES = ("policy", "heuristic", "random", "oracle_cells", "greedy_oracle", "envelope")
"""The per-task scores a result keeps (closed-loop runs have the last two instead of oracle_cells)."""
RESULT_KEYS = ("run", "backend", "moves", "seed", "final", "policy_scores", "random_scores", "training_seconds")
"""What every result of a run holds (`summarise`)."""
HERE = Path(__file__).resolve().parent.parent / "results"
"""The results folder."""


def summarise(folder: Path) -> dict:
    finished = Run.open(folder)
    config, final, log = finished.config.to_dict(), finished.final(), finished.log()
    return {
        "run": folder.name,
        "backend": config["backend"], "moves": config["moves"], "seed": config["seed"],
        "generations": config["generations"], "population": config["population"],
        "tasks_per_generation": config["tasks"] or (64 if config["moves"] == 1 else 32),
        "backend_options": config["backend_options"], "policy_options": config.get("policy", {}),
        "final": {k: final[k] for k in ("tasks", "actions", "goals", "score", "policy", "heuristic", "random", "oracle",
                                        "oracle_cells", "greedy_oracle", "envelope", "no_manipulation") if k in final},
        **{f"{name}_scores": [round(v, 6) for v in final["scores"][name]] for name in SCORES if name in final["scores"]},
        "curve": {"best": [round(e["best"], 4) for e in log], "median": [round(e["median"], 4) for e in log]},
        "training_seconds": round(sum(e["seconds"] for e in log), 1), "machines": machines(folder),
        "seconds_per_generation": round(float(np.mean([e["seconds"] for e in log])), 2),
    }


def add_heuristic(summary: dict) -> dict:
    """`summary` with the heuristic's scores on its own final tasks (regenerated and checked)."""
    from evolve.baselines import heuristic, oracle_in_cells, random_policy
    from evolve.scoring import stream
    from mjthread import make_backend, make_tasks

    backend = make_backend(summary["backend"], **summary.get("backend_options", {}))
    tasks = make_tasks(backend, summary["final"]["tasks"], moves=summary["moves"], rng=stream(summary["seed"], "final"))
    for name, scores in (("random", random_policy(backend, tasks, seed=summary["seed"])), ("oracle_cells", oracle_in_cells(backend, tasks))):
        if np.round(scores, 6).tolist() != summary[f"{name}_scores"]:
            raise SystemExit(f"{summary['run']}: regenerated tasks do not reproduce the stored {name} scores")
    scores = heuristic(backend, tasks)
    summary["heuristic_scores"] = [round(float(v), 6) for v in scores]
    summary["final"]["heuristic"] = {"mean": float(scores.mean()), "std": float(scores.std()), "median": float(np.median(scores))}
    return summary


def table(results: list[dict]) -> str:
    rows = ["| task | ours: mean +- std (per-task, all seeds) | ours per seed | paper (Table II) | heuristic | random policy | "
            "oracle (cells) | wall time per run |", "|---|---|---|---|---|---|---|---|"]
    for moves in sorted({r["moves"] for r in results}):
        group = [r for r in results if r["moves"] == moves]
        pooled = np.concatenate([r["policy_scores"] for r in group])
        heur = np.concatenate([r["heuristic_scores"] for r in group])
        rand = np.concatenate([r["random_scores"] for r in group])
        cells = np.concatenate([r.get("oracle_cells_scores", r.get("greedy_oracle_scores")) for r in group])
        seeds = ", ".join(f"{r['final']['policy']['mean']:.3f}" for r in sorted(group, key=lambda r: r["seed"]))
        minutes = np.mean([r["training_seconds"] for r in group]) / 60
        name = {1: "one-step", 2: "two-step"}.get(moves, f"{moves}-step")
        paper = PAPER.get(moves)
        rows.append(f"| {name} | {pooled.mean():.3f} +- {pooled.std():.3f} | {seeds} | "
                    f"{f'{paper[0]:.3f} +- {paper[1]:.2f}' if paper else '-'} | {heur.mean():.3f} +- {heur.std():.3f} | "
                    f"{rand.mean():.3f} +- {rand.std():.3f} | "
                    f"{cells.mean():.3f} +- {cells.std():.3f} | {minutes:.0f} min |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.collect", __doc__.splitlines()[0])
    p.add_argument("runs", nargs="*", type=Path, help="finished run folders (each writes results/FOLDER.json)")
    p.add_argument("--results", nargs="+", type=Path, metavar="JSON", help="read these results of lab.collect instead of run folders")
    args = p.parse_args(argv)
    if bool(args.runs) == bool(args.results):
        p.error("give run folders or --results JSON ...: one of the two")
    if args.results:
        print(table(from_results(args.results)))
        return 0
    for folder in args.runs:  # every folder is checked before the first result is written
        Run.open(folder)
    results = []
    for folder in args.runs:
        if not (folder / "final.json").is_file():
            print(f"skipping {folder}: no final.json (unfinished run)", file=sys.stderr)
            continue
        summary = summarise(folder)
        write_text(HERE / f"{folder.resolve().name}.json", json.dumps(summary) + "\n")
        results.append(summary)
    print(table(results))
    return 0


def from_results(paths: list[Path]) -> list[dict]:
    """The results files of lab.collect, each with the heuristic's scores (added, and the file rewritten, where it
    lacked them); all are read and checked before any is rewritten."""
    summaries = [(path, read_json(path, "--results ")) for path in paths]
    for path, summary in summaries:
        if not isinstance(summary, dict) or not set(RESULT_KEYS) <= set(summary):
            raise ValueError(f"--results {path}: not a result of lab.collect (a JSON object with {', '.join(RESULT_KEYS)})")
    for path, summary in summaries:
        if "heuristic_scores" not in summary:
            write_text(path, json.dumps(add_heuristic(summary)) + "\n")
    return [summary for _, summary in summaries]


if __name__ == "__main__":
    run(main, "python -m lab.collect")
