"""How much choosing the final policy on held-out tasks can gain: every candidate of a run's
`select_tasks` choice, scored on the run's own final tasks.

    .venv/bin/python -m lab.champions runs/one-step-search/select_256-s0   # writes results/champions-STUDY-RUN.json

For a finished run trained with `select_tasks`: each candidate champion's held-out score (from
final.json) and its score on the run's 512 final tasks (the same tasks as final.json), the
correlation of the two, and what the choice, the last best and the best candidate score there.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evolve.run import Run
from evolve.scoring import stream
from lab.cli import parser, run
from mjthread import make_tasks, validate
from mjthread.files import write_json

HERE = Path(__file__).resolve().parent.parent / "results"
"""The results folder."""


def chosen_among(run: Run, selection, champions: dict) -> tuple[list, np.ndarray]:
    """The candidates of final.json's `selection` record (ensembles from the checkpoint's
    `champions`) and their held-out scores; a ValueError naming final.json if the record is corrupt."""
    try:
        candidates = [champions[c["generation"]] for c in selection["candidates"]]
        held_out = validate.real([c["score"] for c in selection["candidates"]], "score")
        validate.integer(selection["tasks"], "tasks", 1, validate.MAX_BATCH)
        validate.number(selection["last_best"]["mean"], "last_best.mean")
        if not candidates:
            raise ValueError("no candidates")
    except (KeyError, TypeError, IndexError, ValueError) as exc:
        missing = "missing " if isinstance(exc, KeyError) else ""
        raise ValueError(f"{run.folder / 'final.json'}: the selection record is corrupt: {missing}{exc}") from None
    return candidates, held_out


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.champions", __doc__.split("\n\n")[0])
    p.add_argument("run", type=Path, help="a finished run folder trained with select_tasks")
    args = p.parse_args(argv)
    run = Run.open(args.run)
    cfg, final, state = run.config, run.final(), run.checkpoint()
    if final is None or "selection" not in final or state is None:
        raise ValueError(f"{args.run} has no final.json with a selection and its checkpoint (train it with select_tasks)")
    selection = final["selection"]
    candidates, held_out = chosen_among(run, selection, dict(state["champions"]))
    backend = run.backend()
    tasks = make_tasks(backend, cfg.eval_tasks, moves=cfg.moves, rng=stream(cfg.seed, "final"), threshold=cfg.threshold)
    on_final = run.evaluator(backend).rollout(candidates, tasks).fitness
    chosen = int(np.argmin(held_out))
    if not np.isclose(on_final[chosen], final["policy"]["mean"], rtol=0, atol=1e-9):
        raise ValueError(f"{args.run / 'final.json'}: the chosen candidate scores {final['policy']['mean']} there "
                         f"but {on_final[chosen]} here")
    result = {
        "run": str(args.run), "command": f"python -m lab.champions {args.run}",
        "held_out_tasks": selection["tasks"], "final_tasks": cfg.eval_tasks, "candidates": len(candidates),
        "correlation": float(np.corrcoef(held_out, on_final)[0, 1]) if len(candidates) > 1 else None,
        "final_scores": {"chosen": float(on_final[chosen]), "last_best": selection["last_best"]["mean"],
                         "best_candidate": float(on_final.min()), "median_candidate": float(np.median(on_final)),
                         "worst_candidate": float(on_final.max())},
        "per_candidate": [{"generation": c["generation"], "held_out": c["score"], "final": float(f)}
                          for c, f in zip(selection["candidates"], on_final)],
    }
    name = "-".join(args.run.resolve().parts[-2:])
    write_json(HERE / f"champions-{name}.json", result)
    print(f"{len(candidates)} candidates, correlation {result['correlation']:.3f}; on the final tasks: "
          + ", ".join(f"{k} {v:.3f}" for k, v in result["final_scores"].items()))
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.champions")
