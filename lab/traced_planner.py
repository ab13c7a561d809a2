"""How far the two rasters go in the closed loop with a model of the thread: a planner on traced lines.

    .venv/bin/python -m lab.traced_planner --moves 1 --actions 4 --policies closed-loop-one-step-warm-s0 ...
    .venv/bin/python -m lab.traced_planner --moves 2 --actions 6
    .venv/bin/python -m lab.traced_planner --goals random --actions 10
    .venv/bin/python -m lab.traced_planner --backend mujoco --seeds 0 --policies closed-loop-one-step-warm-s0

Before every action the planner traces both rasters into lines of n points (`lab.traced_rules`:
a walk along each raster's cells, resampled evenly), tries every node of the current line onto
the same node of the goal line, both ways round, on a model of the kinematic thread, and takes
the move whose predicted line lies nearest the goal line (mean point distance, the better of the
two node orders); it stops when no move brings the prediction nearer than the current line. It
sees nothing but the rasters (and the thread's node count); its model is the kinematic
backend's drag, which on these tasks is the simulator itself, so it is reported apart, as a
model-based baseline, never as a policy's score. With `--backend mujoco` the world is the cable
(seen by its camera) while the model stays the kinematic thread.

Beside it, on the same tasks: the iterated heuristic and the greedy node oracle
(`evolve.baselines`), and each `--policies` shelf policy checked the same way: its CNN's k best
picks and k best places (`--checks`, in the order of its maps) tried on the traced line, the best
kept, or no move when none brings the line nearer (k = 1 turns the model into a stop rule); and
the traced policy's rule with nothing evolved (`play_shift_rule`, k = each `--checks`), on the
cable also checked on the cable's own simulation instead of the kinematic model.
Tasks: for each seed, its 512 "final" tasks (those of the shelf's closed-loop evaluations).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from evolve import shelf
from evolve.actors import checked_move, nearness
from evolve.baselines import closed_loop_baselines
from evolve.ensemble import population_kernels
from evolve.paint import PaintCache
from evolve.evaluate import Evaluator
from evolve.policy import PolicyConfig, cnn_forward, input_maps
from evolve.scoring import stream
from lab.cli import out_file, parser, run, seed_type
from lab.traced_rules import R
from mjthread import make_backend, make_tasks, task_score
from mjthread.cli import bounded_int
from mjthread.files import write_json
from mjthread.geometry import cell_to_point, snap_pick
from mjthread.trace import trace

HERE = Path(__file__).resolve().parent.parent / "results"
"""The results folder."""


def planner_move(model, line: np.ndarray, goal_line: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every node onto its goal node, both ways round, on the `model` backend: (line node (T,),
    target (T, 2), predicted nearness (T,)); node -1 where no move beats staying."""
    T, n = line.shape[:2]
    best, node, target = nearness(line, goal_line), np.full(T, -1), np.zeros((T, 2))
    for goal in (goal_line, goal_line[:, ::-1]):
        for k in range(n):
            cost = nearness(model.apply(line, np.full(T, k), goal[:, k]), goal_line)
            better = cost < best
            best[better], node[better], target[better] = cost[better], k, goal[better, k]
    return node, target, best


def nearest_node(state: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The node of each state (T, n, 2) nearest its point (T, 2): what grasping there takes, (T,)."""
    return np.linalg.norm(state - points[:, None], axis=2).argmin(axis=1)


def play(backend, tasks, actions: int, choose) -> tuple[np.ndarray, np.ndarray]:
    """An episode of `actions` moves in the `backend` world, each chosen by choose(state (T, n, 2),
    view (T, R, R), goal_view, goal_lines (T, n, 2)) -> node (T,) (-1: none), target (T, 2).
    The score after each action (T, K) and the actions taken (T,)."""
    state, out, taken = tasks.start, [], np.zeros(len(tasks), np.int64)
    goal_view = backend.observe(tasks.goal, R)
    goal_lines = trace(goal_view, backend.n_nodes)[0]
    for _ in range(actions):
        node, target = choose(state, backend.observe(state, R), goal_view, goal_lines)
        taken += node >= 0
        state = backend.apply(state, node, target)
        out.append(task_score(state, tasks.start, tasks.goal, order_free=tasks.order_free))
    return np.stack(out, axis=1), taken


def play_planner(backend, model, tasks, actions: int) -> tuple[np.ndarray, np.ndarray]:
    """The planner's score in the `backend` world after each action (T, K) and the actions it took (T,)."""
    def choose(state, view, goal_view, goal_lines):
        line = trace(view, backend.n_nodes)[0]
        node, target, _ = planner_move(model, line, goal_lines)
        grasp = nearest_node(state, line[np.arange(len(line)), np.maximum(node, 0)])
        return np.where(node >= 0, grasp, -1), target

    return play(backend, tasks, actions, choose)


def play_checked(backend, model, tasks, policy, actions: int, checks: int) -> tuple[np.ndarray, np.ndarray]:
    """A shelf policy whose k best picks x k best places are tried on the traced line: its score
    after each action (T, K) and the actions it took (T,)."""
    T, cfg = len(tasks), policy.config.policy_config
    kernels = population_kernels([policy.ensemble], policy.ensemble.architecture.kernel_size_at(R), PaintCache())

    def best_cells(values, mask):
        return np.argsort(-np.where(mask.reshape(T, -1) > 0, values.reshape(T, -1), -np.inf), axis=1, kind="stable")[:, :checks]

    def choose(state, view, goal_view, goal_lines):
        maps = cnn_forward(kernels, input_maps(view, goal_view, cfg.inputs), activation=cfg.activation)[0].numpy()
        picks, places = best_cells(maps[:, 0], view), best_cells(maps[:, 1], goal_view)
        line = trace(view, backend.n_nodes)[0]
        best, node, target = nearness(line, goal_lines), np.full(T, -1), np.zeros((T, 2))
        for a in range(checks):
            pick = cell_to_point(picks[:, a] // R, picks[:, a] % R, R)
            on_line = np.linalg.norm(line - pick[:, None], axis=2).argmin(axis=1)
            grasp = np.linalg.norm(state - pick[:, None], axis=2).argmin(axis=1)
            for b in range(checks):
                place = cell_to_point(places[:, b] // R, places[:, b] % R, R)
                cost = nearness(model.apply(line, on_line, place), goal_lines)
                better = cost < best
                best[better], node[better], target[better] = cost[better], grasp[better], place[better]
        return node, target

    return play(backend, tasks, actions, choose)


def play_shift_rule(backend, tasks, actions: int, checks: int) -> tuple[np.ndarray, np.ndarray]:
    """The traced policy (`evolve.actors.checked_move`) with a kernel that passes its shift map through, nothing
    evolved: each way round the k thread cells farthest from their counterparts, checked on the
    model. Its score after each action (T, K) and the actions it took (T,)."""
    kernel = np.zeros((1, 2, 3, 3, 3), np.float32)
    kernel[0, 0, 2, 1, 1] = 1.0
    policy = PolicyConfig(inputs=("current", "goal", "shift"), checks=checks)
    rollout = Evaluator(backend, resolution=R, policy=policy, actions=actions).rollout_kernels([kernel], tasks)
    return rollout.per_action[0], rollout.taken[0]


def play_shift_rule_on_world(backend, tasks, actions: int, checks: int) -> tuple[np.ndarray, np.ndarray]:
    """`play_shift_rule` with every candidate checked on the world itself (on the cable: its own
    simulation, not the kinematic model): where the cable's gap lies, in the model or the rasters."""
    def choose(state, view, goal_view, goal_lines):
        cell, target, _ = checked_move(lambda shift: shift, view, goal_lines, backend, checks, 1)
        return np.where(cell >= 0, snap_pick(state, cell_to_point(cell // R, cell % R, R)), -1), target

    return play(backend, tasks, actions, choose)


def summary(steps: np.ndarray) -> dict:
    """Mean, std and per-action means of (T, K) scores, and the share solved (< 0.1) at the end."""
    return {"mean": float(steps[:, -1].mean()), "std": float(steps[:, -1].std()),
            "per_action": [float(v) for v in steps.mean(axis=0)], "solved": float((steps[:, -1] < 0.1).mean())}


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.traced_planner", __doc__.splitlines()[0])
    p.add_argument("--backend", choices=("kinematic", "mujoco"), default="kinematic", help="the world (default kinematic)")
    p.add_argument("--moves", type=bounded_int(1, 10), default=1, help="moves that made each goal (goals moves; default 1)")
    p.add_argument("--actions", type=bounded_int(1, 50), default=4, help="actions per episode, K (default 4)")
    p.add_argument("--goals", choices=("moves", "random", "shapes"), default="moves", help="kind of goal (default moves)")
    p.add_argument("--seeds", type=seed_type, nargs="+", default=[0, 1, 2], help="task seeds (default 0 1 2)")
    p.add_argument("--tasks", type=bounded_int(1, 4096), default=512, help="tasks per seed (default 512)")
    p.add_argument("--policies", nargs="*", default=[], help="shelf policies to check on each seed's tasks, "
                   "each on the seed its recorded evaluation used")
    p.add_argument("--checks", type=bounded_int(1, 16), nargs="+", default=[1, 4], help="k of the checked policies (default 1 4)")
    p.add_argument("--out", type=out_file, help="JSON output (default results/traced-planner-GOALS-MOVES.json)")
    args = p.parse_args(argv)
    policies = [shelf.load(name) for name in args.policies]
    moves = args.moves if args.goals == "moves" else 0
    out = args.out or HERE / f"traced-planner-{args.goals}-{moves}{'-on-mujoco' if args.backend == 'mujoco' else ''}.json"
    backend, model = make_backend(args.backend), make_backend("kinematic")
    rows = []
    for seed in args.seeds:
        tasks = make_tasks(backend, args.tasks, moves=max(moves, 1), rng=stream(seed, "final"), goals=args.goals)
        steps, taken = play_planner(backend, model, tasks, args.actions)
        entry = {"seed": seed, "planner": {**summary(steps), "actions": float(taken.mean())}}
        base = closed_loop_baselines(backend, tasks, actions=args.actions, seed=seed, resolution=R)
        entry.update({name: summary(base[name]) for name in ("heuristic", "greedy_oracle")})
        for k in args.checks:
            steps, taken = play_shift_rule(backend, tasks, args.actions, k)
            entry[f"largest shift checked k={k}"] = {**summary(steps), "actions": float(taken.mean())}
            if args.backend == "mujoco":
                steps, taken = play_shift_rule_on_world(backend, tasks, args.actions, k)
                entry[f"largest shift checked on the cable k={k}"] = {**summary(steps), "actions": float(taken.mean())}
        for policy in policies:
            if policy.evaluation.get("seed") != seed:
                continue
            for k in args.checks:
                steps, taken = play_checked(backend, model, tasks, policy, args.actions, k)
                entry[f"{policy.name} checked k={k}"] = {**summary(steps), "actions": float(taken.mean())}
        rows.append(entry)
        print(f"seed {seed}: " + "; ".join(f"{name} {e['mean']:.3f}" for name, e in entry.items() if name != "seed"), flush=True)
    write_json(out, {"command": "python -m lab.traced_planner " + " ".join(argv if argv is not None else sys.argv[1:]),
                     "backend": args.backend, "model": "kinematic", "moves": moves, "actions": args.actions, "goals": args.goals,
                     "tasks": args.tasks, "score": "order-free" if tasks.order_free else "paper",
                     "model_based": ["planner", "checked", "largest shift checked"], "privileged": ["greedy_oracle"], "seeds": rows})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.traced_planner")
