"""Collect finished runs into small result JSONs and the README's Table II comparison.

    .venv/bin/python results/collect.py runs/paper-one-step-s0 runs/paper-one-step-s1 ...

For each run folder writes results/<folder name>.json (config essentials, the final
evaluation summaries, the learning curve's best and median, wall time), then prints a
markdown table: ours (mean and std of the per-task scores, pooled over seeds, and the
per-seed means) beside the paper's Table II and the baselines.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

PAPER = {1: (0.330, 0.16), 2: (0.387, 0.13)}
"""Table II of the paper: (score average, standard deviation) per number of moves."""
HERE = Path(__file__).resolve().parent


def summarise(folder: Path) -> dict:
    config = json.loads((folder / "config.json").read_text())
    final = json.loads((folder / "final.json").read_text())
    log = [json.loads(line) for line in (folder / "log.jsonl").read_text().splitlines() if line.strip()]
    return {
        "run": folder.name,
        "backend": config["backend"], "moves": config["moves"], "seed": config["seed"],
        "generations": config["generations"], "population": config["population"],
        "tasks_per_generation": config["tasks"] or (64 if config["moves"] == 1 else 32),
        "final": {k: final[k] for k in ("tasks", "policy", "random", "oracle", "oracle_cells")},
        "policy_scores": [round(v, 6) for v in final["scores"]["policy"]],
        "random_scores": [round(v, 6) for v in final["scores"]["random"]],
        "oracle_cells_scores": [round(v, 6) for v in final["scores"]["oracle_cells"]],
        "curve": {"best": [round(e["best"], 4) for e in log], "median": [round(e["median"], 4) for e in log]},
        "training_seconds": round(sum(e["seconds"] for e in log), 1),
        "seconds_per_generation": round(float(np.mean([e["seconds"] for e in log])), 2),
    }


def table(results: list[dict]) -> str:
    rows = ["| task | ours: mean +- std (per-task, all seeds) | ours per seed | paper (Table II) | random policy | "
            "oracle (cells) | wall time per run |", "|---|---|---|---|---|---|---|"]
    for moves in sorted({r["moves"] for r in results}):
        group = [r for r in results if r["moves"] == moves]
        pooled = np.concatenate([r["policy_scores"] for r in group])
        rand = np.concatenate([r["random_scores"] for r in group])
        cells = np.concatenate([r["oracle_cells_scores"] for r in group])
        seeds = ", ".join(f"{r['final']['policy']['mean']:.3f}" for r in sorted(group, key=lambda r: r["seed"]))
        minutes = np.mean([r["training_seconds"] for r in group]) / 60
        name = {1: "one-step", 2: "two-step"}.get(moves, f"{moves}-step")
        paper = PAPER.get(moves)
        rows.append(f"| {name} | {pooled.mean():.3f} +- {pooled.std():.3f} | {seeds} | "
                    f"{f'{paper[0]:.3f} +- {paper[1]:.2f}' if paper else '-'} | {rand.mean():.3f} +- {rand.std():.3f} | "
                    f"{cells.mean():.3f} +- {cells.std():.3f} | {minutes:.0f} min |")
    return "\n".join(rows)


def main(folders: list[str]) -> None:
    results = []
    for folder in map(Path, folders):
        if not (folder / "final.json").is_file():
            print(f"skipping {folder}: no final.json (unfinished run)", file=sys.stderr)
            continue
        summary = summarise(folder)
        (HERE / f"{folder.name}.json").write_text(json.dumps(summary) + "\n")
        results.append(summary)
    print(table(results))


if __name__ == "__main__":
    main(sys.argv[1:])
