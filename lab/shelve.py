"""Put the finished runs behind the reported numbers on the shipped shelf (evolve/shelf/).

    .venv/bin/python -m lab.shelve [--runs runs]

Each run folder below maps to one policy name and the results file its number is in; a run
that has not finished is skipped. For each policy shelved it prints the run's final mean
beside the one the results file records for it: they differ only where the run was trained
again on another CPU (docs/runs.md), and then the results file must be collected anew from
the run (lab/collect.py, or the study's --collect) so that every quoted number is the shelf's.
"""

from __future__ import annotations

from pathlib import Path

from lab.cli import folder, parser, run
from mjthread.files import read_json

HERE = Path(__file__).resolve().parent.parent / "results"
"""The results folder."""
SHELF = HERE.parent / "evolve" / "shelf"
SEEDS = (0, 1, 2)
PRESETS = ("paper-one-step", "paper-two-step", "improved-one-step", "improved-two-step")


def runs_behind_numbers(runs: Path) -> list[tuple[Path, str, str, str | None]]:
    """(run folder, policy name, results file, study variant or None) for every reported policy."""
    rows = []
    for prefix in ("", "setting-"):
        for preset in PRESETS:
            rows += [(runs / f"{prefix}{preset}-s{s}", f"{prefix}{preset}-s{s}", f"results/{prefix}{preset}-s{s}.json", None)
                     for s in SEEDS]
    rows += [(runs / "physics-search" / f"kinematic_start-s{s}", f"physics-one-step-s{s}", "results/physics-search.json",
              "kinematic_start") for s in SEEDS]
    rows += [(runs / f"closed-loop-one-step-warm-s{s}", f"closed-loop-one-step-warm-s{s}",
              f"results/closed-loop-one-step-warm-s{s}.json", None) for s in SEEDS]
    rows += [(runs / f"closed-loop-traced{kind}-s{s}", f"closed-loop-traced{kind}-s{s}", f"results/closed-loop-traced{kind}-s{s}.json", None)
             for kind in ("", "-shift", "-shift-k16") for s in SEEDS]
    return rows


def recorded_mean(results: Path, variant: str | None, seed: int) -> float | None:
    """The policy mean the results file records for this run (None: it records none)."""
    if not results.is_file():
        return None
    data = read_json(results)
    if variant is None:
        return data["final"]["policy"]["mean"]
    entry = next((e for e in data["variants"].get(variant, {}).get("per_seed", []) if e.get("seed") == seed), None)
    return entry["policy"]["mean"] if entry and "policy" in entry else None


def main(argv: list[str] | None = None) -> int:
    from evolve import shelf

    p = parser("python -m lab.shelve", __doc__.split("\n\n")[0])
    p.add_argument("--runs", type=folder, default="runs", help="parent of the run folders (default runs)")
    args = p.parse_args(argv)
    differ = 0
    for path, name, results, variant in runs_behind_numbers(args.runs):
        if not (path / "final.json").is_file():
            continue
        policy = shelf.from_run(path, name=name, results=results)
        shelf.write(policy, SHELF)
        mean = policy.evaluation["policy"]["mean"]
        before = recorded_mean(HERE.parent / results, variant, policy.config.seed)
        same = before is not None and abs(before - mean) < 1e-12
        differ += not same
        print(f"{name:32s} {mean:.4f}  {results}: {'the same' if same else f'records {before}'}")
    print(f"{differ} shelved policies differ from their results files" if differ else "every shelved policy matches its results file")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.shelve")
