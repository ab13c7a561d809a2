"""Markdown tables of the committed result JSONs, for docs/results.md and the README.

    .venv/bin/python -m lab.report [main|setting|ablation-one-step|improved-search|lamarck|paper-setting|supervised|sweep|
                                        transfer|transfer-full-budget|resolution|direct|scale]

Every number in those documents comes from a table printed here, from the JSON files in
results/ (written by the commands that the documents name).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from mjthread.shapes import SHAPES

HERE = Path(__file__).resolve().parent.parent / "results"
"""The results folder."""
PAPER = {1: (0.330, 0.16), 2: (0.387, 0.13)}


def load(name: str) -> dict:
    return json.loads((HERE / name).read_text())


def pm(summary: dict) -> str:
    return f"{summary['mean']:.3f} +- {summary['std']:.3f}"


def study(name: str) -> str:
    data = load(f"{name}.json")
    rows = [f"| variant | policy (mean +- std over {len(data['seeds'])} x 512 tasks) | per seed | heuristic | "
            "oracle (cells) | picks grasping nothing |", "|---|---|---|---|---|---|"]
    for variant, v in data["variants"].items():
        done = [s for s in v["per_seed"] if not s.get("unfinished")]
        if not done:
            rows.append(f"| {variant} | unfinished (resume: the same command) | | | | |")
            continue
        p = v["pooled"]
        seeds = ", ".join(f"{s['policy']['mean']:.3f}" for s in done)
        share = np.mean([s["no_manipulation"] for s in done])
        note = "" if v["finished"] else f" ({len(done)} of {len(v['per_seed'])} seeds)"
        rows.append(f"| {variant} | {pm(p['policy'])}{note} | {seeds} | {pm(p['heuristic'])} | {pm(p['oracle_cells'])} | "
                    f"{100 * share:.0f}% |")
        if "last_best" in p:  # the same runs' last best, before the choice on held-out tasks
            last = ", ".join(f"{s['last_best']['mean']:.3f}" for s in done)
            rows.append(f"| {variant}, the last best instead | {pm(p['last_best'])}{note} | {last} | | | |")
    return "\n".join(rows)


def supervised() -> str:
    rows = ["| network | training | hidden activation | supervised CNN | same, pick on the thread | heuristic |",
            "|---|---|---|---|---|---|"]
    for path in sorted(HERE.glob("supervised-*.json")):
        d = load(path.name)
        c = d["config"]
        inputs = c.get("inputs", ["current", "goal"])
        masks = [name for name in ("pick_on_thread", "place_on_goal") if c.get(name)]
        network = (f"{len(c['layers'])} layer{'s' if len(c['layers']) > 1 else ''} of {c['kernel_size']} x {c['kernel_size']}, "
                   f"{len(inputs)} inputs" + (", both masks" if len(masks) == 2 else ""))
        if c["layers"] == [[2, 8], [8, 8], [8, 8], [8, 2]]:
            network = "Table I"
        rows.append(f"| {network} | {c['tasks']} one-step tasks x {c['epochs']} epochs | {c['activation']} | {pm(d['supervised'])} | "
                    f"{pm(d['supervised_pick_on_thread'])} | {pm(d['heuristic'])} |")
    return "\n".join(rows)


def sweep() -> str:
    d = load("sweep.json")
    rows = ["| n_nodes | extensible | max_angle | heuristic one-step | heuristic two-step | random one / two | "
            "oracle (cells) one / two |", "|---|---|---|---|---|---|---|"]
    for p in d["points"]:
        o, one, two = p["options"], p["1-step"], p["2-step"]
        rows.append(f"| {o['n_nodes']} | {'yes' if o['extensible'] else 'no'} | {o['max_angle']:.0f} | {pm(one['heuristic'])} | "
                    f"{pm(two['heuristic'])} | {one['random']['mean']:.2f} / {two['random']['mean']:.2f} | "
                    f"{one['oracle_cells']['mean']:.3f} / {two['oracle_cells']['mean']:.3f} |")
    return "\n".join(rows)


def pooled(prefix: str, moves: int) -> dict | None:
    """Pooled per-task scores of results/PREFIX-s*.json: name -> (mean, std, per-seed means)."""
    files = sorted(HERE.glob(f"{prefix}-s*.json"))
    runs = [load(f.name) for f in files]
    runs = [r for r in runs if r["moves"] == moves]
    if not runs:
        return None
    out = {}
    for name in ("policy", "heuristic", "random", "oracle_cells"):
        scores = np.concatenate([r[f"{name}_scores"] for r in runs])
        out[name] = (scores.mean(), scores.std(), [float(np.mean(r[f"{name}_scores"])) for r in runs])
    out["minutes"] = np.mean([r["training_seconds"] for r in runs]) / 60
    return out


def main_table(prefix: str = "", setting: str = "32-node thread") -> str:
    rows = [f"| task ({setting}, kinematic) | paper (Table II) | ours, paper presets | ours, improved presets | "
            "heuristic | random | oracle (cells) |", "|---|---|---|---|---|---|---|"]
    for moves, name in ((1, "one-step"), (2, "two-step")):
        faithful, improved = pooled(f"{prefix}paper-{name}", moves), pooled(f"{prefix}improved-{name}", moves)
        cell = lambda r: (f"{r['policy'][0]:.3f} +- {r['policy'][1]:.3f} ({len(r['policy'][2])} seed{'s' if len(r['policy'][2]) > 1 else ''})" if r else "not run yet")
        base = improved or faithful
        if base is None:
            rows.append(f"| {name} | {PAPER[moves][0]:.3f} +- {PAPER[moves][1]:.2f} | not run yet | not run yet | | | |")
            continue
        rows.append(f"| {name} | {PAPER[moves][0]:.3f} +- {PAPER[moves][1]:.2f} | {cell(faithful)} | {cell(improved)} | "
                    + " | ".join(f"{base[k][0]:.3f} +- {base[k][1]:.3f}" for k in ("heuristic", "random", "oracle_cells")) + " |")
    return "\n".join(rows)


def transfer(name: str = "transfer") -> str:
    d = load(f"{name}.json")
    rows = ["| task | trained on | evaluated on kinematic | evaluated on mujoco | runs |", "|---|---|---|---|---|"]
    cells = {(r["moves"], r["trained_on"], r["evaluated_on"]): r for r in d["table"] if "trained_on" in r}
    base = {(r["moves"], r["evaluated_on"]): r["baselines"] for r in d["table"] if "baselines" in r}
    for moves in sorted({m for m, _ in base}):
        for trained in ("kinematic", "mujoco"):
            got = [cells.get((moves, trained, on)) for on in ("kinematic", "mujoco")]
            if not any(got):
                continue
            count = max(len(g["runs"]) for g in got if g)
            rows.append(f"| {moves}-step | {trained} | " + " | ".join(pm(g) if g else "" for g in got) + f" | {count} |")
        for name in ("heuristic", "random", "oracle_cells"):
            rows.append(f"| {moves}-step | baseline: {name} | " + " | ".join(pm(base[(moves, on)][name]) for on in ("kinematic", "mujoco")) + " | |")
    return "\n".join(rows)


def resolution() -> str:
    d = load("resolution.json")
    groups = {}
    for entry in d["runs"]:
        name = Path(entry["run"]).name.rsplit("-s", 1)[0]
        for row in entry["rows"]:
            groups.setdefault((name, row["raster"]), {}).setdefault(row["resolution"], []).append(row)
    header = " | ".join(f"R = {r}" for r in d["resolutions"])
    rows = [f"| runs (3 seeds x 512 tasks) | raster | {header} |", "|---|---|" + "---|" * len(d["resolutions"])]
    for (name, raster), by_res in groups.items():
        cells = []
        for r in d["resolutions"]:
            policy = np.concatenate([row["scores"]["policy"] for row in by_res[r]])
            heur = np.concatenate([row["scores"]["heuristic"] for row in by_res[r]])
            cells.append(f"{policy.mean():.3f} (heur. {heur.mean():.3f})")
        rows.append(f"| {name} | {raster} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def direct() -> str:
    rows = ["| encoding (paper-one-step settings: population 64, 64 tasks) | generations | final policy (3 x 512 tasks) | per seed | "
            "best of generation 25 / 50 / 100 / 200 (same tasks) | heuristic |", "|---|---|---|---|---|---|"]
    for label, prefix, key in (("CPPN ensembles (the paper's)", "paper-one-step", "policy_scores"),
                               ("direct: the raw kernels", "direct-paper-one-step", None)):
        runs = [load(f.name) for f in sorted(HERE.glob(f"{prefix}-s*.json"))]
        if not runs:
            continue
        scores = np.concatenate([r[key] if key else r["scores"]["policy"] for r in runs])
        per_seed = ", ".join(f"{np.mean(r[key] if key else r['scores']['policy']):.3f}" for r in runs)
        curve = lambda g: np.mean([r["curve"]["best"][g - 1] for r in runs])
        heur = np.concatenate([r["heuristic_scores"] if key else r["scores"]["heuristic"] for r in runs])
        generations = len(runs[0]["curve"]["best"])
        bests = " / ".join(f"{curve(g):.3f}" if g <= generations else "-" for g in (25, 50, 100, 200))
        rows.append(f"| {label} | {generations} | {scores.mean():.3f} +- {scores.std():.3f} | {per_seed} | "
                    f"{bests} | {heur.mean():.3f} |")
    return "\n".join(rows)


def scale() -> str:
    d = load("scale.json")
    rows = ["| backend | executor | seconds per generation | against local, 1 thread | fitness identical |", "|---|---|---|---|---|"]
    for r in d["rows"]:
        base = next(b for b in d["rows"] if b["backend"] == r["backend"])
        what = (f"{r['executor']}, {r['count']} thread{'s' if r['count'] > 1 else ''}" if r["executor"] == "local"
                else f"{r['executor']}, {r['count']} workers x 1 thread")
        rows.append(f"| {r['backend']} | {what} | {r['seconds']:.2f} | {base['seconds'] / r['seconds']:.2f}x | {r['identical']} |")
    return "\n".join(rows) + f"\n\n({d['cores']} cores, {d['cpu']})"


def headline() -> str:
    """The README's table: every headline policy group (3 seeds x 512 tasks) beside the heuristic
    on the same tasks, each named by its shelf policies."""
    rows = ["| thread and tasks | the paper (Table II) | `paper-*` presets | `improved-*` presets | heuristic |",
            "|---|---|---|---|---|"]
    cell = lambda r, name: f"{r['policy'][0]:.3f} (`{name}-s*`)" if r else "not run"
    for prefix, thread in (("", "32 nodes (our default)"), ("setting-", "the paper's setting: 16 nodes, 60 degrees")):
        for moves, task in ((1, "one-step"), (2, "two-step")):
            faithful, improved = pooled(f"{prefix}paper-{task}", moves), pooled(f"{prefix}improved-{task}", moves)
            heuristic = (improved or faithful)["heuristic"][0]
            rows.append(f"| {thread}, {task} | {PAPER[moves][0]:.3f} | {cell(faithful, f'{prefix}paper-{task}')} | "
                        f"**{cell(improved, f'{prefix}improved-{task}')}** | {heuristic:.3f} |")
    physics = load("physics-search.json")["variants"]["kinematic_start"]["pooled"]
    rows.append(f"| the MuJoCo cable, one-step | | | **{physics['policy']['mean']:.3f} (`physics-one-step-s*`)** | "
                f"{physics['heuristic']['mean']:.3f} |")
    return "\n".join(rows)


def closed_loop_headline() -> str:
    """The closed-loop summary beside the headline table: the CNN and the traced policies, each pooled over
    its seeds (results/closed-loop-*.json), with the iterated heuristic on the same tasks (on the cable, the
    raster `-oncable` observes)."""
    def pooled_mean(pattern: str):
        runs = [load(f.name) for f in sorted(HERE.glob("closed-loop-*.json")) if re.fullmatch(pattern, f.stem)]
        mean = lambda key: np.mean([r.get("final", r)[key]["mean"] for r in runs])
        return (f"{mean('policy'):.3f}" + ("" if len(runs) == 3 else f" ({len(runs)} of 3 seeds)"), mean("heuristic")) if runs else ("", None)

    traced, k16, oncable = "closed-loop-traced-shift", "closed-loop-traced-shift-k16", "closed-loop-traced-shift-k16-oncable"
    rows = ["| closed loop: tasks, actions | CNN `closed-loop-one-step-warm-s*` | traced `closed-loop-traced-shift-s*` | "
            "16 checks `-shift-k16-s*` | heuristic, iterated |", "|---|---|---|---|---|"]
    for what, cnn_suffix, columns in (
            ("one-step, 4", "", ((traced, ""), (k16, ""))), ("two-step, 6", None, ((traced, "-two-step"), (k16, "-two-step"))),
            ("random goals (order-free), 10", None, ((traced, "-random"), (k16, "-random"))),
            ("the cable, one-step, 4 (`-k16-oncable`: checked on the cable, tracking / on the fitted model)", "-on-mujoco",
             ((oncable, "-cable-tracked"), (oncable, "-cable-fitted-margin"))),
            ("the cable, random goals, 10 (the same; fitted: `--track --smooth 1 --lookahead 2`)", None,
             ((oncable, "-cable-tracked-random"), (oncable, "-cable-fitted-lookahead-random"))),
            ("the cable, named shapes, 10 (the same)", None, ((oncable, "-cable-tracked-shapes"), (oncable, "-cable-fitted-lookahead-shapes")))):
        cnn, _ = pooled_mean(rf"closed-loop-one-step-warm-s\d{cnn_suffix}") if cnn_suffix is not None else ("", None)
        means = [pooled_mean(rf"{group}-s\d{suffix}") for group, suffix in columns]
        heuristics = " / ".join(dict.fromkeys(f"{h:.3f}" for _, h in means if h is not None))  # each column's tasks' own
        if heuristics:
            rows.append(f"| {what} | {cnn} | " + " | ".join(f"**{mean}**" if mean else "" for mean, _ in means) + f" | {heuristics} |")
    return "\n".join(rows)


def summary() -> str:
    """docs/results.md's opening table: every headline result (3 seeds x 512 tasks unless said)
    with the heuristic on the same tasks and the command that makes it."""
    rows = ["| result | policy | heuristic | command |", "|---|---|---|---|"]
    for prefix, thread in (("", "32 nodes"), ("setting-", "paper's setting")):
        for preset in ("paper", "improved"):
            for moves, task in ((1, "one-step"), (2, "two-step")):
                r = pooled(f"{prefix}{preset}-{task}", moves)
                command = "make paper-setting" if prefix else f"make {preset}"
                rows.append(f"| `{preset}-{task}`, {thread} | {r['policy'][0]:.3f} +- {r['policy'][1]:.3f} | "
                            f"{r['heuristic'][0]:.3f} | `{command}` |")
    physics = load("physics-search.json")["variants"]["kinematic_start"]["pooled"]
    rows.append(f"| `improved-one-step-physics`, the cable (kinematic start) | {pm(physics['policy'])} | "
                f"{physics['heuristic']['mean']:.3f} | `make physics-start` |")
    best = load("supervised-128000-relu.json")
    rows.append(f"| supervised Table I CNN, 128,000 labelled tasks (1 x 512 tasks) | {pm(best['supervised'])} | "
                f"{best['heuristic']['mean']:.3f} | `make supervised` |")
    direct = [load(f.name) for f in sorted(HERE.glob("direct-paper-one-step-s*.json"))]
    scores = np.concatenate([d["scores"]["policy"] for d in direct])
    rows.append(f"| the paper's GA over raw kernels (no CPPNs), 32 nodes one-step | {scores.mean():.3f} +- {scores.std():.3f} | "
                f"{np.mean(np.concatenate([d['scores']['heuristic'] for d in direct])):.3f} | `make direct` |")
    return "\n".join(rows)


def shelf() -> str:
    """Which policies behind the headline numbers are on the shipped shelf, against their results files."""
    from evolve import shelf as shipped

    from lab.shelve import recorded_mean, runs_behind_numbers

    groups = {}
    for folder, name, results, variant in runs_behind_numbers(Path("runs")):
        groups.setdefault(name.rsplit("-s", 1)[0], []).append((name, results, variant))
    on_shelf = shipped.files()
    rows = ["| policies | on the shelf | their recorded means | the results file's | results |", "|---|---|---|---|---|"]
    for group, members in groups.items():
        here = [(n, r, v) for n, r, v in members if n in on_shelf]
        means = ", ".join(f"{shipped.read(on_shelf[n]).evaluation['policy']['mean']:.3f}" for n, _, _ in here)
        recorded = [recorded_mean(HERE.parent / r, v, int(n.rsplit("-s", 1)[1])) for n, r, v in members]
        theirs = ", ".join("not run" if m is None else f"{m:.3f}" for m in recorded)
        status = "all 3" if len(here) == len(members) else (", ".join(n.rsplit("-", 1)[1] for n, _, _ in here) or "none yet")
        results = members[0][1] if members[0][2] else f"results/{group}-s*.json"
        rows.append(f"| `{group}-s*` | {status} | {means} | {theirs} | `{results}` |")
    return "\n".join(rows)


def closed_loop() -> str:
    """Closed-loop results (results/closed-loop-*.json): each run's mean score after each action,
    beside the closed-loop baselines on the same tasks (privileged ones marked)."""
    rows = ["| run | tasks, score | policy after each action | actions taken | solved | heuristic iterated | "
            "greedy oracle (privileged) | policy's envelope (privileged) |", "|---|---|---|---|---|---|---|---|"]
    for path in sorted(HERE.glob("closed-loop-*.json")):
        d = load(path.name)
        f = d.get("final", d)  # a run's summary (lab.collect) or an evaluation (evolve evaluate --json)
        curve = lambda name: " / ".join(f"{v:.3f}" for v in f[name]["per_action"])
        goals = f.get("goals", "moves")
        task = f"{f['tasks']} {goals}-goal" + (f" {d['moves']}-step" if goals == "moves" else "")
        rows.append(f"| `{d.get('run', path.stem)}` ({d.get('backend') or f['backend']}) | {task} tasks, {f['actions']} actions, "
                    f"{f.get('score', 'paper')} | {curve('policy')} | {f['policy']['actions']:.2f} | {100 * f['policy']['solved']:.0f}% | "
                    f"{f['heuristic']['mean']:.3f} | {f['greedy_oracle']['mean']:.3f} | {f['envelope']['mean']:.3f} |")
    return "\n".join(rows)


def traced_planner() -> str:
    """The model-based traced planner and policies checked by it (results/traced-planner-*.json), pooled over seeds."""
    rows = ["| tasks, score | who (seeds x tasks) | score after each action | solved | actions taken |", "|---|---|---|---|---|"]
    for path in sorted(HERE.glob("traced-planner-*.json")):
        d = load(path.name)
        task = f"{d['goals']}-goal" + (f" {d['moves']}-step" if d["goals"] == "moves" else "") + f", {d['actions']} actions, {d['score']}" + (" (mujoco)" if d["backend"] == "mujoco" else "")
        groups = {}
        for seed in d["seeds"]:
            for name, entry in seed.items():
                if name != "seed":
                    groups.setdefault(re.sub(r"-s\d+ ", "-s* ", name), []).append(entry)
        for name, entries in groups.items():
            curve = " / ".join(f"{v:.3f}" for v in np.mean([e["per_action"] for e in entries], axis=0))
            taken = f"{np.mean([e['actions'] for e in entries]):.2f}" if "actions" in entries[0] else ""
            label = {"planner": "traced planner (model-based)", "greedy_oracle": "greedy oracle (privileged)",
                     "heuristic": "heuristic iterated"}.get(name, f"{name} (model-based)" if name.startswith("largest")
                                                            else f"`{name}` (model-based check)")
            rows.append(f"| {task} | {label} ({len(entries)} x {d['tasks']}) | {curve} | "
                        f"{100 * np.mean([e['solved'] for e in entries]):.0f}% | {taken} |")
    return "\n".join(rows)


def orientation() -> str:
    """How much of a goal's node order the rasters hold (results/orientation.json), pooled over seeds."""
    d, rows = load("orientation.json"), []
    for moves in sorted({r["moves"] for r in d["rows"]}):
        here = [r for r in d["rows"] if r["moves"] == moves]
        mean = lambda get: f"{np.mean([get(r) for r in here]):.3f}"
        rows.append(f"| {moves}-step, {here[0]['actions']} actions | {len(here)} x {d['tasks']} | {mean(lambda r: r['identified'])} | "
                    f"{mean(lambda r: r['ordered_nearer'])} | {mean(lambda r: r['price'])} | {mean(lambda r: r['guessed'])} | "
                    + " | ".join(mean(lambda r, k=k: r[k]["mean"]) for k in ("search", "search, order kept", "search, order given")) + " |")
    return "\n".join(["| tasks | seeds x tasks | order identified (exact nodes and model) | ordered start nearer | price of a wrong guess | "
                      "the guess reached exactly | search on traced lines | order kept | order given (privileged) |",
                      "|---|---|---|---|---|---|---|---|---|", *rows])


def inverse() -> str:
    """Where a two-step goal's node order is lost (results/inverse.json), pooled over seeds."""
    d = load("inverse.json")
    kinds = ("nodes", "start traced", "goal traced", "both traced")
    mean = lambda get: f"{np.mean([get(r) for r in d['rows']]):.3f}"
    cells = [mean(lambda r, k=k: r[k]["identified"]) + " (" + mean(lambda r, k=k: r[k]["ordered"]) + " / "
             + mean(lambda r, k=k: r[k]["reversed"]) + ")" for k in kinds]
    return "\n".join(["| seeds x tasks | trace error, start / goal | " + " | ".join(f"identified: {k}" for k in kinds)
                      + " | reversed plan's raster: cells differing (median) | twins |",
                      "|---|---|" + "---|" * len(kinds) + "---|---|",
                      f"| {len(d['rows'])} x {d['tasks']} | {mean(lambda r: r['trace_error']['start'])} / {mean(lambda r: r['trace_error']['goal'])} | "
                      + " | ".join(cells) + f" | {np.mean([r['differing'] for r in d['rows']]):.1f} | {mean(lambda r: r['twins'])} |"])


def drawn() -> str:
    """Goals drawn as pictures (results/drawn-goals*.json): each policy's final order-free scores."""
    rows = []
    for name in ("drawn-goals.json", "drawn-goals-on-mujoco.json"):
        if not (HERE / name).is_file():
            continue
        d = load(name)
        refused = f"{len(d['refused'])} of {d['drawings']}"
        for policy, e in d["summary"].items():
            rows.append(f"| {d['backend']} | {policy} | {e['episodes']} | {e['mean']:.3f} | {e['median']:.3f} | {e['reached']:.0%} | {refused} |")
    return "\n".join([f"| backend | policy, {d['actions']} actions | drawn goals | mean | median | within {d['target']} | drawings refused |",
                      "|---|---|---|---|---|---|---|", *rows])


def cable_model() -> str:
    """The kinematic thread as a model of the cable, default and fitted (results/cable-model.json): held-out D."""
    d = load("cable-model.json")
    kinds = list(d["fitted"]["per_kind"])
    row = lambda name, mean, per: f"| {name} | {mean:.3f} | " + " | ".join(f"{per[k]:.3f}" for k in kinds) + " |"
    chosen = f"fitted: angle limit {d['chosen']['max_angle']:g} degrees, sub-step {d['chosen']['substep']:g} spacings"
    return "\n".join([f"| model ({d['held_out']} held-out manipulations) | mean D | " + " | ".join(kinds) + " |",
                      "|---|---|" + "---|" * len(kinds),
                      row("kinematic thread, default (30 degrees, sub-step 0.5)", d["default_kinematic"]["mean"], d["default_kinematic"]["per_kind"]),
                      *[row(f"{name} ({d['chosen']['max_angle' if name.startswith('angle') else 'substep']:g})", e["mean"], e["per_kind"])
                        for name, e in d["alone"].items()],
                      row(f"**{chosen}**", d["fitted"]["held_out"], d["fitted"]["per_kind"])])


def cable_goals() -> str:
    """The traced policies on the cable's goals (results/closed-loop-*, 256 tasks of the unseen seed each, the
    one-step runs checked on the cable 512): per policy group and kind of check, the mean over its seeds."""
    kinds = ("one-step, 4", "random (order-free), 10", "named shapes (order-free), 10")
    k16, fitted = "closed-loop-traced-shift-k16", "closed-loop-traced-shift-k16-fitted"
    checks = ((k16, ("-cable-kinematic", None, None), "16 checks on the kinematic thread"),
              (k16, ("-cable-fitted", "-cable-fitted-random", "-cable-fitted-shapes"), "16 checks on the fitted model (no simulator)"),
              (k16, ("-cable-fitted-margin", "-cable-fitted-margin-random", "-cable-fitted-margin-shapes"),
               "the same, margin 0.02 (chosen on the lever tasks)"),
              (fitted, ("-cable-fitted", "-cable-fitted-random", None), "16 checks on the fitted model, trained on it as its world"),
              (f"{k16}-oncable", ("-cable-fitted-margin", "-cable-fitted-margin-random", "-cable-fitted-margin-shapes"),
               "16 checks on the fitted model, margin 0.02, trained on the cable itself"),
              (f"{k16}-oncable", ("-cable-world", None, None), "the same, its 16 checks on the cable itself (`--model world`)"),
              (f"{k16}-oncable", ("-cable-verify", "-cable-verify-random", "-cable-verify-shapes"),
               "the same, 32 checks on the fitted model and its best 8 again on the cable (`--checks 32 --verify 8`)"),
              (f"{k16}-oncable", (None, "-cable-verify-margin-random", "-cable-verify-margin-shapes"),
               "the same, margin 0.005 (`--margin 0.005`, chosen on random lever tasks)"),
              (f"{k16}-oncable", ("-cable-tracked", "-cable-tracked-random", "-cable-tracked-shapes"),
               "the same, tracking the thread, its traces smoothed once (`--track --smooth 1`)"),
              (f"{k16}-oncable", ("-cable-tracked-margin", None, None), "the same, margin 0.03 (chosen on one-step lever tasks)"),
              (f"{k16}-oncable", ("-cable-tracked-verify16", None, None),
               "32 checks on the fitted model, its best 16 again on the cable, tracking (`--verify 16 --track --smooth 1`)"),
              (f"{k16}-oncable", ("-cable-fitted-tracked", "-cable-fitted-tracked-random", "-cable-fitted-tracked-shapes"),
               "16 checks on the fitted model, margin 0.02, tracking, smoothed once (`--track --smooth 1`, no simulator)"),
              (f"{k16}-oncable", ("-cable-fitted-lookahead", "-cable-fitted-lookahead-random", "-cable-fitted-lookahead-shapes"),
               "the same, a lookahead of 2 (`--lookahead 2`)"),
              ("closed-loop-traced-shift-world", ("-on-mujoco-unseen", "-cable-random", "-cable-shapes"),
               "4 checks on the cable itself (`closed-loop-traced-shift-s*` with `--model world`)"))
    rows = ["| policy `-s*`, checks | " + " | ".join(kinds) + " |", "|---|" + "---|" * len(kinds)]
    for group, tags, what in checks:
        cells = []
        for tag in tags:
            runs = [load(f.name) for f in sorted(HERE.glob(f"{group}-s*{tag}.json")) if tag and re.fullmatch(rf"{group}-s\d{tag}", f.stem)]
            mean = lambda key: np.mean([r[key]["mean"] for r in runs])
            cells.append(f"{mean('policy'):.3f} ({len(runs)} seeds; heuristic {mean('heuristic'):.3f})" if runs else "")
        if any(cells):
            rows.append(f"| `{group}`, {what} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def cable_shapes() -> str:
    """Each named shape alone on the cable (results/K16-oncable-s0-cable[-tracked]-shape-NAME.json, `evolve evaluate
    --goals shapes --shapes NAME`): checks on the fitted model, and on the cable tracking the thread."""
    group = "closed-loop-traced-shift-k16-oncable-s0"
    rows = [f"| shape (`{group}`, 64 tasks of the unseen seed, 10 actions, order-free) | fitted checks | solved (< 0.1) | "
            "checks on the cable, tracking | solved | heuristic |", "|---|---|---|---|---|---|"]
    cell = lambda d: f"{d['policy']['mean']:.3f} | {d['policy']['solved']:.0%}" if d else " | "
    for shape in SHAPES:
        fitted, tracked = (HERE / f"{group}-cable{tag}-shape-{shape}.json" for tag in ("", "-tracked"))
        if fitted.exists():
            d, t = load(fitted.name), load(tracked.name) if tracked.exists() else None
            rows.append(f"| {shape} | {cell(d)} | {cell(t)} | {d['heuristic']['mean']:.3f} |")
    return "\n".join(rows)


def cable_levers(name: str = "cable-levers.json") -> str:
    """The traced policy's levers on the cable's one-step goals (results/cable-levers*.json), with what each
    costs an action here (the row's seconds over the actions taken)."""
    d = load(name)
    kind = "one-step" if d.get("goals", "moves") == "moves" else f"{d['goals']}-goal"
    rows = [f"| lever (`{d['policy']}`, {d['tasks']} {kind} cable tasks of seed {d['seed']}) | score after each of "
            f"{d['actions']} actions | final | actions taken | ms an action |", "|---|---|---|---|---|"]
    rows += [f"| {r['lever']} | {' / '.join(f'{v:.3f}' for v in r['per_action'])} | {r['mean']:.3f} | {r['actions']:.2f} | "
             f"{1000 * r['seconds'] / (d['tasks'] * r['actions']):.0f} |" for r in d["rows"]]
    return "\n".join(rows)


def estimate() -> str:
    """How near each estimate of the cable's thread comes to its nodes (results/estimate.json, `python -m lab.estimate`)."""
    d = load("estimate.json")
    rows = [f"| estimate ({d['tasks']} random-goal cable tasks of seed {d['seed']}, the raster) | mean point distance | median |", "|---|---|---|"]
    return "\n".join(rows + [f"| {r['estimate']} | {r['mean']:.4f} | {r['median']:.4f} |" for r in d["rows"]])


TABLES = {"supervised": supervised, "sweep": sweep, "main": main_table, "transfer": transfer, "resolution": resolution,
          "transfer-full-budget": lambda: transfer("transfer-full-budget"), "direct": direct, "scale": scale,
          "setting": lambda: main_table("setting-", "16 extensible nodes, 60 degrees"), "headline": headline, "shelf": shelf, "summary": summary,
          "closed-loop": closed_loop, "traced-planner": traced_planner,
          "closed-loop-headline": closed_loop_headline, "orientation": orientation, "inverse": inverse,
          "drawn": drawn, "cable-model": cable_model, "cable-goals": cable_goals,
          "cable-shapes": cable_shapes, "cable-levers": cable_levers,
          "cable-levers-oncable": lambda: cable_levers("cable-levers-oncable.json"),
          "cable-levers-margins": lambda: cable_levers("cable-levers-margins.json"),
          "cable-levers-estimate": lambda: cable_levers("cable-levers-estimate.json"), "estimate": estimate,
          "cable-levers-tracked-margins": lambda: cable_levers("cable-levers-tracked-margins.json")}
"""Table name -> its printer; any other name is a study's (results/NAME.json)."""


def table(name: str) -> str:
    """The markdown table `name`."""
    return TABLES.get(name, lambda: study(name))()


def main(argv: list[str] | None = None) -> int:
    from lab.cli import parser

    p = parser("python -m lab.report", "Print one results table (markdown) from results/*.json.")
    p.add_argument("name", nargs="?", default="main", help=f"a table ({', '.join(TABLES)}) or a study's results/NAME.json")
    name = p.parse_args(argv).name
    if name not in TABLES and not (HERE / f"{name}.json").is_file():
        raise ValueError(f"no table {name!r}: name one of {', '.join(TABLES)} or a study with a results/NAME.json")
    print(table(name), flush=True)
    return 0


if __name__ == "__main__":
    from lab.cli import run

    run(main, "python -m lab.report")
