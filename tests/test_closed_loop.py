"""Closed loop: episodes of K actions with the observed stop rule, goals beyond moves, the order-free
score and the closed-loop baselines."""

import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from evolve import shelf
from evolve.baselines import closed_loop_baselines
from evolve.cli import main
from evolve.config import TrainConfig
from evolve.presets import PRESETS, preset
from evolve.ensemble import Ensemble
from evolve.evaluate import Evaluator
from evolve.policy import PolicyConfig
from evolve.run import Run
from evolve.scoring import evaluate_ensemble
from mjthread import make_backend, make_tasks
from mjthread.geometry import distance, order_free_distance, segment_lengths, task_score, turning_angles
from mjthread.raster import raster_mismatch
from mjthread.shapes import SHAPES, shape_turns
from conftest import tiny

BACKEND = make_backend("kinematic", n_nodes=10)


def states(draw_seed: int, count: int = 4) -> np.ndarray:
    return BACKEND.random_states(count, np.random.default_rng(draw_seed))


@given(st.integers(0, 10_000))
def test_order_free_distance_ignores_the_goal_node_order(seed):
    a, b = states(seed), states(seed + 1)
    reversed_b = b[:, ::-1]
    assert np.array_equal(order_free_distance(a, b), order_free_distance(a, reversed_b))
    assert (order_free_distance(a, b) <= distance(a, b)).all()
    assert np.allclose(task_score(reversed_b, a, b, order_free=True), 0.0)


@pytest.mark.parametrize("goals", ["random", "shapes"])
def test_goals_beyond_moves_are_order_free_holdable_and_seeded(goals):
    backend = make_backend("kinematic")
    tasks = make_tasks(backend, 64, moves=1, rng=np.random.default_rng(3), goals=goals, threshold=0.1)
    again = make_tasks(backend, 64, moves=1, rng=np.random.default_rng(3), goals=goals, threshold=0.1)
    assert np.array_equal(tasks.goal, again.goal) and np.array_equal(tasks.start, again.start)
    assert tasks.moves == 0 and tasks.order_free and (tasks.initial_distance > 0.1).all()
    assert np.allclose(segment_lengths(tasks.goal), backend.spacing)  # the inextensible thread can hold them
    assert (turning_angles(tasks.goal) <= np.radians(30.0) + 1e-9).all() and (np.abs(tasks.goal) <= 1).all()


@given(st.sampled_from(SHAPES), st.integers(0, 40), st.floats(0.05, 1.5))
def test_every_named_shape_keeps_within_the_angle_limit(name, turns, limit):
    angles = shape_turns(name, turns, limit)
    assert angles.shape == (turns,) and (np.abs(angles) <= limit + 1e-12).all()


def test_moves_goals_draw_exactly_what_they_always_drew():
    a = make_tasks(BACKEND, 16, moves=2, rng=np.random.default_rng(0))
    b = make_tasks(BACKEND, 16, moves=2, rng=np.random.default_rng(0), goals="moves")
    assert np.array_equal(a.goal, b.goal) and not a.order_free


def test_a_shipped_policy_evaluates_bit_identically_to_its_recording():
    """Evaluations of today's presets (K = moves, no stop rule) are those recorded before the closed loop existed."""
    policy = shelf.load("improved-one-step-s0")
    assert policy.config.actions == 0 and policy.config.goals == "moves"
    assert [round(v, 6) for v in policy.evaluate()["scores"]["policy"]] == policy.scores["policy"]


def test_every_preset_of_today_keeps_k_equal_to_moves():
    for name in PRESETS:
        config = TrainConfig.from_dict(preset(name))
        assert (config.actions == 0) != name.startswith("closed-loop"), name


def rollout(policy: PolicyConfig, actions: int, goals: str = "moves"):
    tasks = make_tasks(BACKEND, 12, moves=1, rng=np.random.default_rng(1), goals=goals)
    population = [Ensemble.random(np.random.default_rng(k), tiny().architecture) for k in range(3)]
    return tasks, Evaluator(BACKEND, policy=policy, actions=actions).rollout(population, tasks)


def test_k_equal_to_moves_is_the_one_shot_rollout():
    _, one = rollout(PolicyConfig(), 0)
    _, same = rollout(PolicyConfig(), 1)
    assert np.array_equal(one.scores, same.scores) and np.array_equal(one.per_action[..., -1], one.scores)


def test_the_observed_stop_rule_ends_episodes_and_then_nothing_changes():
    tasks, r = rollout(PolicyConfig(stop="observed"), 6)
    assert r.per_action.shape == (3, 12, 6) and (r.taken <= 6).all()
    stopped = r.nodes < 0
    for p in range(3):
        for t in range(12):
            first = np.flatnonzero(stopped[p, t])
            if first.size:  # once stopped, stopped for good, and the score holds
                assert stopped[p, t, first[0]:].all()
                k = first[0]
                assert np.allclose(r.per_action[p, t, k:], r.per_action[p, t, k - 1] if k else 1.0)
    before = np.stack([np.broadcast_to(s, (3, 12, 10, 2)) for s in r.states[:-1]], axis=2)  # the state each action saw
    mismatch = raster_mismatch(BACKEND.observe(before.reshape(-1, 10, 2)).reshape(3, 12, 6, 48, 48),
                               BACKEND.observe(tasks.goal)[None, :, None])
    assert (np.diff(mismatch, axis=2)[~stopped[:, :, 1:]] < 0).all()  # every action after the first followed a shrinking mismatch


def test_closed_loop_baselines_and_the_envelope():
    tasks = make_tasks(BACKEND, 16, moves=1, rng=np.random.default_rng(2))
    out = closed_loop_baselines(BACKEND, tasks, actions=3, seed=2)
    assert set(out) == {"heuristic", "random", "greedy_oracle"} and all(v.shape == (16, 3) for v in out.values())
    first = closed_loop_baselines(BACKEND, tasks, actions=1, seed=2)
    assert all(np.array_equal(first[k][:, 0], out[k][:, 0]) for k in out)  # episodes are prefixes of longer ones
    config = tiny(actions=3)
    result = evaluate_ensemble(config, Ensemble.random(np.random.default_rng(0), config.architecture), BACKEND, tasks=16, seed=2)
    envelope, policy = np.array(result["envelope"]["per_action"]), np.array(result["policy"]["per_action"])
    assert (envelope <= policy + 1e-12).all() and (np.diff(envelope) <= 1e-12).all()
    assert result["actions"] == 3 and result["score"] == "paper" and len(result["scores"]["policy"]) == 16


def test_random_goals_through_the_command_line(tmp_path, capsys):
    run = Run.create(tmp_path / "run", tiny())
    run.train(out=None)
    assert main(["evaluate", str(run.folder), "--tasks", "5", "--actions", "3", "--goals", "random", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["score"] == "order-free" and result["goals"] == "random"
    assert all(len(result[k]["per_action"]) == 3 for k in ("policy", "heuristic", "random", "greedy_oracle", "envelope"))
    assert main(["evaluate", str(run.folder), "--tasks", "5", "--goals", "shapes"]) == 2
    assert "actions" in capsys.readouterr().err
    assert main(["video", str(run.folder), "--tasks", "1", "--actions", "2", "--goals", "shapes", "--out", str(tmp_path / "v.gif"),
                 "--frames-per-move", "2", "--hold", "1", "--panel", "48"]) == 0


def test_closed_loop_training_runs_and_resumes_its_config(tmp_path):
    run = Run.create(tmp_path / "run", tiny(actions=3, goals="random", fitness="per_action", policy={"stop": "observed"}))
    final = run.train(out=None)
    assert final["actions"] == 3 and final["goals"] == "random" and len(final["policy"]["per_action"]) == 3
    assert main(["shelve", str(run.folder), "--name", "loop-s0", "--out", str(tmp_path)]) == 0
    policy = shelf.read(tmp_path / "loop-s0.json")
    assert policy.summary()["actions"] == 3 and policy.summary()["goals"] == "random"
    assert policy.evaluate()["scores"]["policy"] == final["scores"]["policy"]  # --actions and --goals come from the record
    assert main(["figures", "--policy", str(tmp_path / "loop-s0.json"), "--out", str(tmp_path / "figs")]) == 0
    assert (tmp_path / "figs" / "actions.png").is_file()


def test_episodes_that_all_stop_at_once_end_the_rollout_early():
    tasks, r = rollout(PolicyConfig(stop="observed", stop_below=1.0), 3)  # every mismatch is at most 1: stop at once
    assert (r.nodes == -1).all() and np.allclose(r.per_action, 1.0) and (r.taken == 0).all() and len(r.states) == 4
