"""Scoring a policy: the final evaluation of an ensemble beside the baselines, and what it is made with.

`evaluate_ensemble` scores an ensemble trained with a config on fresh tasks of a named random stream
(`stream`) beside the baselines, as every final.json, policy file and `evolve evaluate` records it;
`format_evaluation` prints one. `config_backend` and `config_evaluator` build what a config plays on,
`episode_fitness` what a generation selects on.
"""

from __future__ import annotations

import time

import numpy as np

from evolve.baselines import CLOSED_LOOP_DESCRIPTIONS, DESCRIPTIONS, baselines, closed_loop_baselines
from evolve.config import TrainConfig
from evolve.ensemble import Ensemble
from evolve.evaluate import Evaluator
from evolve.presets import CHECK_OPTIONS
from mjthread import Backend, make_backend, make_tasks, validate
from mjthread.shapes import check_shapes
from mjthread.tasks import fingerprint

SOLVED = 0.1
"""A task counts as solved below this score (closed-loop reports)."""
STREAMS = {"init": 0, "tasks": 1, "ga": 2, "final": 3, "lamarck": 4, "select": 5}
"""Independent random streams of a run, spawned from its seed."""
SUMMARY_KEYS = ("policy", "heuristic", "random", "oracle", "oracle_cells", "greedy_oracle", "envelope")
"""Summaries an evaluation holds (each mean, std, median; closed loop: also per_action, solved)."""



def stream(seed: int, name: str) -> np.random.Generator:
    """The generator of one named stream of a run with this seed."""
    return np.random.default_rng(np.random.SeedSequence([seed, STREAMS[name]]))


def config_backend(config: TrainConfig, name: str | None = None) -> Backend:
    """The backend `config` trains on, or another one by name (then with default options)."""
    if name is None or name == config.backend:
        return make_backend(config.backend, **config.backend_options)
    return make_backend(name)


def config_evaluator(config: TrainConfig, backend: Backend, actions: int | None = None) -> Evaluator:
    """An evaluator with the resolution, device, policy options and episode length of `config`."""
    return Evaluator(backend, resolution=config.resolution, device=config.device, policy=config.policy_config,
                     actions=config.actions if actions is None else actions)


def episode_fitness(config: TrainConfig, rollout) -> np.ndarray:
    """What selection minimises, (P,): the mean final score, or with fitness "per_action" the
    mean over every action's score."""
    return rollout.per_action.mean(axis=(1, 2)) if config.fitness == "per_action" else rollout.fitness


def evaluate_ensemble(config: TrainConfig, ensemble: Ensemble, backend: Backend, *, tasks: int, seed: int,
             moves: int | None = None, compare: Ensemble | None = None, actions: int | None = None,
             goals: str | None = None, shapes: tuple[str, ...] | None = None) -> dict:
    """Score `ensemble` (trained with `config`) on `tasks` fresh tasks (drawn from the "final" stream
    of `seed`; `moves` each, default the config's) beside the baselines: a JSON-ready dict.
    `compare`: another ensemble scored on the same tasks ("compare"). `actions` and `goals`
    (default the config's): episodes of K actions (closed loop) on goals of that kind (shape goals drawn
    from `shapes`, default the config's, recorded with them); then every
    entry also holds the mean score after each action (`per_action`), the share solved (score
    < 0.1) and the actions used, beside the closed-loop baselines (`CLOSED_LOOP_DESCRIPTIONS`)."""
    began = time.perf_counter()
    tasks, seed = validate.integer(tasks, "tasks", 1, validate.MAX_BATCH), validate.integer(seed, "seed", 0, validate.MAX_SEED)
    moves = config.moves if moves is None else moves
    actions = config.actions if actions is None else validate.integer(actions, "actions", 0, 1000)
    goals = config.goals if goals is None else goals
    shapes = config.shapes if shapes is None else shapes
    batch = make_tasks(backend, tasks, moves=moves, rng=stream(seed, "final"), threshold=config.threshold, goals=goals,
                       shapes=shapes)
    rollout = config_evaluator(config, backend, actions).rollout([ensemble] + ([compare] if compare is not None else []), batch)
    extra = {} if compare is None else {"compare": {**_summary(rollout.scores[1]),
                                                   "scores": [float(v) for v in rollout.scores[1]]}}
    closed = bool(actions) or goals != "moves"
    if closed:  # the score after each action, (tasks, K), of the policy and the closed-loop baselines
        steps = {"policy": rollout.per_action[0],
                 **closed_loop_baselines(backend, batch, actions=actions, seed=seed, resolution=config.resolution,
                                         stop_below=config.policy_config.stop_below),
                 "envelope": np.minimum.accumulate(rollout.per_action[0], axis=1)}
    else:
        steps = {name: s[:, None] for name, s in
                 {"policy": rollout.scores[0], **baselines(backend, batch, seed=seed, resolution=config.resolution)}.items()}

    def entry(name: str, s: np.ndarray) -> dict:
        if not closed:
            return _summary(s[:, -1])
        return {**_summary(s[:, -1]), "per_action": [float(v) for v in s.mean(axis=0)], "solved": float((s[:, -1] < SOLVED).mean()),
                **({"actions": float(rollout.taken[0].mean())} if name == "policy" else {})}

    result = {**_tasks_record(backend, batch, moves, seed, actions if closed else None, goals, shapes),
              **_checks_record(config), **{name: entry(name, s) for name, s in steps.items()}}
    if not closed:
        result["no_manipulation"] = float((rollout.nodes[0] < 0).mean())
    return {**result, "seconds": round(time.perf_counter() - began, 2), "failed": int(rollout.failed),
            "baselines": CLOSED_LOOP_DESCRIPTIONS if closed else DESCRIPTIONS,
            "scores": {name: [float(v) for v in s[:, -1]] for name, s in steps.items()}, **extra}


def _tasks_record(backend: Backend, batch, moves: int, seed: int, actions: int | None, goals: str, shapes) -> dict:
    """What an evaluation's tasks were: backend, moves, count and seed; in the closed loop (`actions` given) the
    actions, goals and score; with shape goals the shapes drawn from; the tasks' `fingerprint`."""
    record = {"backend": backend.name, "moves": moves, "tasks": len(batch), "seed": seed, "tasks_fingerprint": fingerprint(batch)}
    if actions is not None:
        record.update(actions=actions, goals=goals, score="order-free" if batch.order_free else "paper")
    if goals == "shapes":
        record["shapes"] = list(check_shapes(shapes))
    return record


def _checks_record(config: TrainConfig) -> dict:
    """A traced policy's CHECK_OPTIONS as an evaluation records them: model, margin and checks, the others where
    set ({} for a CNN policy)."""
    policy = config.policy_config
    if not policy.checks:
        return {}
    return {k: getattr(policy, k) for k in CHECK_OPTIONS if k in ("model", "margin", "checks") or getattr(policy, k)}


def format_evaluation(result: dict) -> str:
    """A short table of an evaluation dict."""
    closed = "actions" in result
    what = (f"{result['goals']}-goal tasks in episodes of up to {result['actions']} actions" if closed
            else f"{result['moves']}-move tasks")
    lines = [f"evaluation on {result['tasks']} fresh {what} ({result['backend']} backend, seed {result['seed']}); "
             f"{result.get('score', 'paper')} score, 0 = solved, 1 = unchanged:"]
    rules = result.get("baselines", CLOSED_LOOP_DESCRIPTIONS if closed else DESCRIPTIONS)
    for name in SUMMARY_KEYS:
        if name in result:
            s = result[name]
            rule = f"  {rules[name]}" if name in rules else ""
            lines.append(f"  {name:13s} {s['mean']:.3f} +- {s['std']:.3f}  (median {s['median']:.3f}){rule}")
            if closed:
                lines.append(f"  {'':13s} after each action: {' '.join(f'{v:.3f}' for v in s['per_action'])}; "
                             f"solved {100 * s['solved']:.0f}%" + (f", {s['actions']:.2f} actions" if "actions" in s else ""))
    if "no_manipulation" in result:
        lines.append(f"  the policy's picks that grasped no node: {100 * result['no_manipulation']:.1f}% of moves")
    return "\n".join(lines)


def _summary(scores: np.ndarray) -> dict:
    return {"mean": float(np.mean(scores)), "std": float(np.std(scores)), "median": float(np.median(scores))}


