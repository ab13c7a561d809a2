"""Named studies: sets of training runs that differ in a few settings, trained and collected
into one JSON file (`python -m lab.study NAME`).

A study is a base config plus variants (each a dict of overrides) and seeds. Every run
goes to RUNS/NAME/VARIANT-sSEED; finished runs are kept, interrupted ones resume, so the
command can be re-run until it completes. A variant that only runs longer than another
(`continues`) starts from that variant's finished run of the same seed when there is one:
a run does not depend on its generation count, so this is the run it would be from
scratch. Runs go `--jobs` at a time, each in its own process with one torch thread (the
same numbers as a run alone: results do not depend on threads). The JSON holds, per
variant, each seed's final evaluation summary (policy and baselines on the same 512 fresh
tasks per seed) and learning curve, and the pooled mean +- std over all seeds' tasks.
"""

from __future__ import annotations

import concurrent.futures
import json
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from evolve.config import TrainConfig, set_dotted
from evolve.presets import HEURISTIC_RANKS, IMPROVED, ConfigError, preset
from lab.cli import folder, out_file, parser, run, writable
from mjthread.cli import bounded_int
from mjthread.files import read_json, write_json

FOUR_MAPS = IMPROVED["policy"]["inputs"]
"""The improved presets' input maps: the two rasters and each without the other."""
DIFF_INPUTS = {"policy.inputs": FOUR_MAPS,
               "layers": [[4, 8], [8, 8], [8, 8], [8, 2]]}
"""The four-map input on the Table I network."""
MASKS_AND_DIFF = {"policy.pick_on_thread": True, "policy.place_on_goal": True, **DIFF_INPUTS}
"""Both action masks and the four-map input, on the Table I network."""

DISTANCE_INPUTS = {"policy.inputs": [*FOUR_MAPS, "current_distance", "goal_distance"],
                   "layers": [[6, 2]]}
"""The improved presets' four maps and each cell's distance to the thread and to the goal."""

HEURISTIC_MAPS = {"policy.inputs": [*FOUR_MAPS, *HEURISTIC_RANKS], "layers": [[6, 2]]}
"""The improved presets' four maps and the heuristic's ranks: distances on the other raster's cells, scaled to [0, 1]."""

KINEMATIC_START = {**HEURISTIC_MAPS, "init_from": "{runs}/one-step-search/heuristic_maps-s{seed}"}
"""`heuristic_maps` starting from the last population of its kinematic run of the same seed
(one-step-search, 64 x 200, trained first where it is missing)."""

PICK_INPUT = {"policy.inputs": [*FOUR_MAPS, "pick"], "layers": [[5, 2]]}
"""The improved presets' four maps and the grasped node's cell: the place map depends on the pick."""

ISLANDS_4 = {"islands": 4, "migration_every": 20}
"""Four islands bred apart, each island's best sent to the next every 20 generations."""

THREE_LAYERS_RELU = {"layers": [[4, 4], [4, 4], [4, 2]], "kernel_size": 17, "policy.activation": "relu"}
"""Three layers of 17 x 17 kernels with ReLU between them, over the improved preset's four maps."""

STUDIES = {
    "ablation-one-step": dict(
        base={**preset("paper-one-step"), "generations": 50},
        seeds=(0, 1),
        variants={
            "paper": {},
            "pick_on_thread": {"policy.pick_on_thread": True},
            "place_on_goal": {"policy.place_on_goal": True},
            "diff_inputs": DIFF_INPUTS,
            "perturb_weights": {"cppn.perturb_weights": True},
            "fitness_clip": {"fitness_clip": 1.0},
            "combined": {**MASKS_AND_DIFF, "cppn.perturb_weights": True, "fitness_clip": 1.0},
            "one_layer_33": {"layers": [[2, 2]], "kernel_size": 33},
            "improved_preset": {**MASKS_AND_DIFF, "layers": [[4, 2]], "kernel_size": 33},
        },
    ),
    "improved-search": dict(
        base={**preset("improved-one-step"), "kernel_size": 33, "mutation_rate": 0.05},  # the first improved preset
        seeds=(0,),
        variants={
            "improved": {},
            "perturb_weights": {"cppn.perturb_weights": True},
            "fitness_clip": {"fitness_clip": 1.0},
            "xy_inputs": {"policy.inputs": [*FOUR_MAPS, "x", "y"], "layers": [[6, 2]]},
            "tasks_128": {"tasks": 128},
            "elite_memory": {"elite_memory": True},
            "generations_400": {"generations": 400},
            "population_128_x_100": {"population": 128, "generations": 100},
            "kernel_17": {"kernel_size": 17},
            "kernel_49": {"kernel_size": 49},
            "kernel_49_elite_memory": {"kernel_size": 49, "elite_memory": True},
            "kernel_65": {"kernel_size": 65},
            "kernel_95": {"kernel_size": 95},
            "two_layers": {"layers": [[4, 4], [4, 2]]},
            "two_layers_relu": {"layers": [[4, 4], [4, 2]], "policy.activation": "relu"},
        },
    ),
    "improved95-search": dict(  # the improved-one-step preset (95 x 95 kernels) with one change each, 3 seeds
        base={**preset("improved-one-step"), "mutation_rate": 0.05},  # as it was before mutation_rate_0.1 was adopted
        seeds=(0, 1, 2),
        variants={
            "elite_memory": {"elite_memory": True},
            "population_128_x_100": {"population": 128, "generations": 100},
            "fitness_clip": {"fitness_clip": 1.0},
            "deeper_cppns": {"cppn.max_depth": 5, "cppn.grow": 0.7},
            "mutation_rate_0.1": {"mutation_rate": 0.1},
        },
    ),
    "two-step-search": dict(  # the improved-two-step preset (33 x 33 kernels) with one change each, 3 seeds
        base={**preset("improved-two-step"), "tasks": 32},  # as it was before tasks_128 was adopted
        seeds=(0, 1, 2),
        variants={
            "mutation_rate_0.1": {"mutation_rate": 0.1},
            "tasks_64": {"tasks": 64},
            "distance_inputs": DISTANCE_INPUTS,
            "tasks_128": {"tasks": 128},
        },
    ),
    "lamarck": dict(  # Lamarckian tuning from labelled moves: reported apart from the GA-only results
        base={**preset("improved-one-step"), "kernel_size": 33, "mutation_rate": 0.05},
        seeds=(0,),
        variants={
            "tune_one_layer": {"lamarck": {"steps": 20, "individuals": 2}},
            "three_layers_relu": THREE_LAYERS_RELU,
            "tune_three_layers_relu": {**THREE_LAYERS_RELU, "lamarck": {"steps": 20, "individuals": 2}},
            "tune_table_one_relu": {"layers": [[4, 8], [8, 8], [8, 8], [8, 2]], "kernel_size": 17,
                                    "policy.activation": "relu", "lamarck": {"steps": 10, "individuals": 1}},
        },
    ),
    "transfer": dict(  # the improved presets on either backend at one reduced budget, for `python -m lab.transfer`
        base={**preset("improved-one-step"), "kernel_size": 33, "mutation_rate": 0.05, "population": 32, "generations": 50,
              "tasks": 32},
        seeds=(0, 1, 2),
        variants={f"{backend}-{name}": {"backend": backend, **({"moves": 2} if name == "two-step" else {})}
                  for name in ("one-step", "two-step") for backend in ("kinematic", "mujoco")},
        out="transfer-study.json",  # results/transfer.json is lab.transfer's table of these runs
    ),
    "paper-setting": dict(  # the paper-faithful GA at a reduced budget where the sweep looks most like the paper
        base={**preset("paper-one-step"), "generations": 50},
        seeds=(0,),
        variants={f"n{n}-{'ext' if ext else 'inext'}-a{angle}-{kind}": {
            "backend_options": {"n_nodes": n, "extensible": ext, "max_angle": float(angle)},
            **({"moves": 2, "tasks": 32} if kind == "two" else {})}
            for n, ext, angle in ((12, True, 30), (16, True, 30), (16, True, 60), (24, True, 60)) for kind in ("one", "two")},
    ),
    "one-step-search": dict(  # the improved-one-step preset (95 x 95, mutation rate 0.1) with one change each, 3 seeds
        base=preset("improved-one-step"),
        seeds=(0, 1, 2),
        variants={
            "distinct_elite": {"distinct_elite": True},
            "mutation_rate_0.2": {"mutation_rate": 0.2},
            "tasks_128": {"tasks": 128},
            "pick_input": PICK_INPUT,
            "select_256": {"select_tasks": 256},
            "islands_4": ISLANDS_4,
            "heuristic_maps": HEURISTIC_MAPS,
        },
    ),
    "physics-search": dict(  # the improved-one-step preset trained on the cable as `make physics` does, one change each
        base={**preset("improved-one-step"), "backend": "mujoco", "generations": 100},
        seeds=(0, 1, 2),
        variants={
            "tasks_128": {"tasks": 128},
            "tasks_128_x_150": {"tasks": 128, "generations": 150},
            "tasks_128_x_200": {"tasks": 128, "generations": 200},
            "tasks_256": {"tasks": 256},
            "pick_input": PICK_INPUT,
            "select_256": {"select_tasks": 256},
            "elite_memory_select_256": {"elite_memory": True, "select_tasks": 256},
            "islands_4_select_256": {**ISLANDS_4, "select_tasks": 256},
            "distance_inputs": DISTANCE_INPUTS,
            "heuristic_maps": HEURISTIC_MAPS,
            "kinematic_start": KINEMATIC_START,
        },
        continues={"tasks_128_x_150": "tasks_128", "tasks_128_x_200": "tasks_128_x_150"},
    ),
}
"""Study name -> base settings, seeds, variants (overrides with dotted keys into tables) and
optionally `continues`: variant -> the variant whose runs it extends (differing in generations only)."""


def settings(study: dict, variant: str, seed: int, runs: Path = Path("runs")) -> dict:
    """The full settings of one run of a study; `init_from` may name `{runs}` (the parent of
    the run folders) and `{seed}`."""
    data = json.loads(json.dumps(study["base"]))
    for key, value in study["variants"][variant].items():
        set_dotted(data, key, value)
    data["seed"] = seed
    if data.get("init_from"):
        data["init_from"] = data["init_from"].format(seed=seed, runs=runs)
    return data


def train_one(folder: str, data: dict, source: str | None = None) -> str:
    """Train (or resume, or keep) the run in `folder`, starting from a copy of the shorter finished
    run in `source` when `folder` is new and `source` holds one; returns the folder."""
    from evolve.run import Run

    path = Path(folder)
    if (path / "final.json").is_file():
        return folder
    if source is not None and not (path / "config.json").is_file() and (Path(source) / "final.json").is_file():
        extend(Path(source), path, data["generations"])
    run = Run.open(path) if (path / "config.json").is_file() else Run.create(path, TrainConfig.from_dict(data))
    run.train(out=None, threads=1)  # pinned: changing threads in a forked process can hang OpenMP
    return folder


def extend(source: Path, folder: Path, generations: int) -> None:
    """Copy the finished run in `source` to the new `folder` (all of it but final.json), set to
    run `generations` in all; the copy appears whole or not at all."""
    config = json.loads((source / "config.json").read_text())
    if config["generations"] > generations:
        raise ValueError(f"{source} ran {config['generations']} generations, more than the {generations} of {folder}")
    partial = folder.with_name(folder.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    shutil.copytree(source, partial, ignore=shutil.ignore_patterns("final.json"))
    write_json(partial / "config.json", {**config, "generations": generations})
    partial.rename(folder)


def check_continues(study: dict) -> None:
    """Each `continues` pair names two variants whose settings differ in generations only."""
    for variant, source in study.get("continues", {}).items():
        mine, theirs = (settings(study, v, 0) for v in (variant, source))
        if {k: v for k, v in mine.items() if k != "generations"} != {k: v for k, v in theirs.items() if k != "generations"}:
            raise ValueError(f"variant {variant} continues {source} but differs from it in more than generations")


def collect(name: str, study: dict, runs: Path, previous: dict | None = None) -> dict:
    """The study's JSON: per variant, per seed summaries and curves, pooled over seeds. A run
    whose folder is gone keeps its finished entry in `previous` (the JSON collected before: run
    folders are not committed, results are), and a variant none of whose folders exist keeps
    its whole entry. With `select_tasks`, `last_best` is the last generation's best on the same
    final tasks."""
    from evolve.run import Run

    variants = {}
    for variant in study["variants"]:
        folders = [runs / name / f"{variant}-s{seed}" for seed in study["seeds"]]
        before = previous.get("variants", {}).get(variant) if previous else None
        if before and not any(f.exists() for f in folders):
            variants[variant] = before
            continue
        kept = {s["seed"]: s for s in (before or {}).get("per_seed", []) if not s.get("unfinished")}
        per_seed, moments = [], {}
        for seed, path in zip(study["seeds"], folders):
            if not path.exists() and seed in kept:
                entry = kept[seed]
                tasks = entry.get("tasks") or TrainConfig.from_dict(settings(study, variant, seed)).eval_tasks
                scores = {k: v for k, v in entry.items() if isinstance(v, dict) and {"mean", "std"} <= set(v)}
                per_seed.append(entry)
                for k, s in scores.items():
                    moments.setdefault(k, []).append((tasks, s["mean"], s["std"]))
                continue
            if not (path / "final.json").is_file():
                per_seed.append({"seed": seed, "folder": str(path), "unfinished": True})
                continue
            finished = Run.open(path)
            final, log = finished.final(), finished.log()
            scores = {k: np.asarray(v, dtype=np.float64) for k, v in final["scores"].items()}
            selection = final.get("selection")
            if selection:
                scores["last_best"] = np.asarray(selection["last_best"]["scores"], dtype=np.float64)
            per_seed.append(seed_entry(seed, path, final, log))
            for k, values in scores.items():
                moments.setdefault(k, []).append((values.size, values.mean(), values.std()))
        variants[variant] = {
            "overrides": study["variants"][variant],
            "pooled": {k: pooled_moments(m) for k, m in moments.items()},
            "per_seed": per_seed,
            "finished": all(not s.get("unfinished") for s in per_seed),
        }
    return {"study": name, "base": study["base"], "seeds": list(study["seeds"]), "variants": variants,
            "command": f"python -m lab.study {name}"}


def seed_entry(seed: int, path: Path, final: dict, log: list[dict]) -> dict:
    """One seed's finished run in a study's JSON: where and how long it ran, its scores, the champion
    selection's figures (with `select_tasks`), its start (with `init_from`) and its curves."""
    from evolve.run import machines

    entry = {"seed": seed, "folder": str(path), "machines": machines(path), "training_seconds": final.get("training_seconds"),
             "no_manipulation": final.get("no_manipulation"), "tasks": len(final["scores"]["policy"]),
             **{k: final[k] for k in final["scores"]}}
    selection = final.get("selection")
    if selection:
        entry["last_best"] = {k: v for k, v in selection["last_best"].items() if k != "scores"}
        entry["chosen_generation"], entry["candidates"] = selection["chosen_generation"], len(selection["candidates"])
    if (path / "start.json").is_file():
        entry["start"] = start_summary(path / "start.json")
    entry["curve"] = {"best": [e["best"] for e in log], "median": [e["median"] for e in log]}
    return entry


def start_summary(path: Path) -> dict:
    """The source of an `init_from` run: folder, checkpoint hash, and its policy's final score."""
    start = json.loads(path.read_text())
    return {"init_from": start["init_from"], "checkpoint_sha256": start["checkpoint_sha256"],
            "policy": start["scores"].get("policy")}


def pooled_moments(parts: list[tuple[int, float, float]]) -> dict:
    """Mean and (population) std of the union of samples given as (count, mean, std) each."""
    counts, means, stds = (np.array(x, dtype=np.float64) for x in zip(*parts))
    total = counts.sum()
    mean = float((counts * means).sum() / total)
    second = float((counts * (stds ** 2 + means ** 2)).sum() / total)
    return {"mean": mean, "std": float(np.sqrt(max(second - mean ** 2, 0.0))), "tasks": int(total)}


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.study", __doc__.split("\n\n")[0])
    p.add_argument("name", choices=sorted(STUDIES), help="the study to run")
    p.add_argument("--runs", type=folder, default="runs", help="parent folder of the run folders (default runs)")
    p.add_argument("--out", type=out_file, help="JSON output (default results/NAME.json)")
    p.add_argument("--jobs", type=bounded_int(1, 1024), default=min(1024, os.cpu_count() or 1),
                   help="runs at a time, 1..1024 (default: one per CPU)")
    p.add_argument("--collect", action="store_true", help="train nothing: collect the runs that have finished")
    p.add_argument("--variants", nargs="+", metavar="VARIANT",
                   help="train only these variants (and the runs they start from); all are collected")
    args = p.parse_args(argv)
    from evolve.run import RunError

    study = STUDIES[args.name]
    unknown = sorted(set(args.variants or ()) - set(study["variants"]))
    if unknown:
        p.error(f"--variants: {', '.join(unknown)} not in {args.name}; its variants: {', '.join(study['variants'])}")
    continues = study.get("continues", {})
    jobs = [(str(args.runs / args.name / f"{v}-s{s}"), settings(study, v, s, args.runs),
             str(args.runs / args.name / f"{continues[v]}-s{s}") if v in continues else None)
            for v in study["variants"] if v in (args.variants or study["variants"]) for s in study["seeds"]]
    for _, data, _ in jobs:  # every config is checked before the first run starts
        TrainConfig.from_dict(data)
    out = writable(args.out or Path("results") / study.get("out", f"{args.name}.json"))
    previous = read_json(out, "--out ") if out.exists() else None
    if previous is not None and not (isinstance(previous, dict) and previous.get("study") == args.name
                                     and isinstance(previous.get("variants"), dict)):
        raise ValueError(f"--out {out} holds no results of study {args.name}, which would overwrite it; choose another --out")
    check_continues(study)
    began, failed = time.time(), 0
    later = [job for job in jobs if job[1].get("init_from")]  # runs that start from another run's population wait for it
    first = sources(later, args.runs) + [job for job in jobs if not job[1].get("init_from")]
    first = list({job[0]: job for job in first}.values())  # a source that is also a run of the study trains once
    with concurrent.futures.ProcessPoolExecutor(args.jobs) as pool:
        for wave in ([], []) if args.collect else (first, later):
            for done in concurrent.futures.as_completed([pool.submit(train_one, *job) for job in wave]):
                try:
                    print(f"finished {done.result()} ({time.time() - began:.0f} s)", file=sys.stderr, flush=True)
                except (RunError, ConfigError) as exc:  # one line naming the run's problem
                    print(f"error: {exc}", file=sys.stderr, flush=True)
                    failed += 1
    result = collect(args.name, study, args.runs, previous)
    write_json(out, result)
    for variant, v in result["variants"].items():
        s = v["pooled"]
        if not s:
            print(f"{variant:18s} unfinished")
            continue
        print(f"{variant:18s} policy {s['policy']['mean']:.3f} +- {s['policy']['std']:.3f}   heuristic {s['heuristic']['mean']:.3f}"
              + ("" if v["finished"] else f"   ({sum(not x.get('unfinished') for x in v['per_seed'])} of {len(v['per_seed'])} seeds)"))
    print(f"wrote {out}")
    return 1 if failed else 0


def sources(jobs: list, runs: Path) -> list:
    """Jobs that train the runs named by the `init_from` of `jobs` where those belong to a
    study (RUNS/STUDY/VARIANT-sSEED) and have not finished; others are left to fail by name."""
    needed = {}
    for _, data, _ in jobs:
        path = Path(data["init_from"])
        name, _, rest = path.relative_to(runs).as_posix().partition("/") if path.is_relative_to(runs) else ("", "", "")
        variant, _, seed = rest.rpartition("-s")
        if name in STUDIES and variant in STUDIES[name]["variants"] and seed.isdigit() and not (path / "final.json").is_file():
            needed[str(path)] = (str(path), settings(STUDIES[name], variant, int(seed), runs), None)
    return list(needed.values())


if __name__ == "__main__":
    run(main, "python -m lab.study")
