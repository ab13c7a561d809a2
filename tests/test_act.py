"""A policy acting from two images: `Policy.act`, `episode`, `agent` against the evaluator.

The evaluator's episode loop and `Policy.act` call the same actor (`evolve.actors`); these tests
check that the user's path (rasters in, a pick and a place out, the backend's snap and apply)
gives every shelf policy kind bit-identical scores to `evaluate`."""

import dm_env
import numpy as np
import pytest

import evolve
from evolve.scoring import config_evaluator, stream
from mjthread import ThreadEnv, make_backend, make_tasks, task_score
from mjthread.backends.mujoco_camera import rendering_problem
from mjthread.geometry import cell_to_point, point_to_cell, snap_pick

KINDS = ["paper-one-step-s0", "improved-one-step-s0", "closed-loop-one-step-warm-s0", "closed-loop-traced-shift-s0",
         "closed-loop-traced-shift-k16-s0"]
"""One shelf policy of each kind: the paper's CNN, the improved CNN, the closed-loop CNN with its stop
rule, the traced policy with 4 and with 16 checks."""


def play(policy, backend, tasks, actions):
    """The user's path: episode.act on the rasters, the backend's snap and apply; final scores (T,)."""
    episode = policy.episode(backend.observe(tasks.goal), backend=backend)
    state = tasks.start
    for _ in range(actions):
        action = episode.act(backend.observe(state))
        node = np.where(action.stop, -1, snap_pick(state, action.pick))
        state = backend.apply(state, node, action.place)
    return task_score(state, tasks.start, tasks.goal, order_free=tasks.order_free)


@pytest.mark.parametrize("name", KINDS)
def test_acting_on_rasters_scores_as_evaluate_does(name):
    policy = evolve.load_policy(name)
    backend = policy.backend()
    actions = policy.evaluation.get("actions") or policy.config.moves
    recorded = policy.evaluate(tasks=64, seed=5)
    tasks = make_tasks(backend, 64, moves=recorded["moves"], rng=stream(5, "final"), threshold=policy.config.threshold)
    np.testing.assert_array_equal(play(policy, backend, tasks, actions), recorded["scores"]["policy"])


@pytest.mark.parametrize("name", ["improved-one-step-s0", "closed-loop-traced-shift-s0"])
def test_one_observation_acts_as_the_batch_does(name):
    policy = evolve.load_policy(name)
    backend = policy.backend()
    tasks = make_tasks(backend, 6, moves=1, rng=np.random.default_rng(2))
    current, goal = backend.observe(tasks.start), backend.observe(tasks.goal)
    batch = policy.act(current, goal, maps=True)
    assert batch.pick.shape == (6, 2) and batch.pick_cell.dtype == np.int64 and batch.maps.shape == (6, 2, 48, 48)
    for t in range(6):
        one = policy.act(current[t].astype(bool), goal[t].astype(np.float32))
        np.testing.assert_array_equal(one.pick, batch.pick[t])
        np.testing.assert_array_equal(one.place, batch.place[t])
        assert one.stop == batch.stop[t] and one.maps is None
    np.testing.assert_array_equal(cell_to_point(batch.pick_cell[:, 0], batch.pick_cell[:, 1]), batch.pick)
    np.testing.assert_array_equal(np.stack(point_to_cell(batch.place), axis=-1), batch.place_cell)


def test_the_traced_policy_stops_on_its_goal_and_the_stop_stays_set():
    policy = evolve.load_policy("closed-loop-traced-shift-s0")
    backend = policy.backend()
    tasks = make_tasks(backend, 3, moves=1, rng=np.random.default_rng(4))
    goal = backend.observe(tasks.goal)
    assert policy.act(goal, goal).stop.all()  # on the goal already: no move beats staying
    episode = policy.episode(goal[0])
    assert not episode.act(backend.observe(tasks.start)[0]).stop
    assert episode.act(goal[0]).stop and episode.act(backend.observe(tasks.start)[0]).stop


def test_the_observed_stop_rule_remembers_the_last_action():
    policy = evolve.load_policy("closed-loop-one-step-warm-s0")
    backend = policy.backend()
    tasks = make_tasks(backend, 1, moves=1, rng=np.random.default_rng(6))
    current, goal = backend.observe(tasks.start)[0], backend.observe(tasks.goal)[0]
    episode = policy.episode(goal)
    assert not episode.act(current).stop
    assert episode.act(current).stop  # the same view again: the last action did not shrink the mismatch
    assert not policy.act(current, goal).stop  # one step, no memory


def agent_scores(policy, backend, tasks, actions):
    env, agent = ThreadEnv(backend, tasks=tasks, actions=actions), policy.agent(backend=backend)
    rewards = []
    for _ in range(len(tasks)):
        timestep = env.reset()
        while not timestep.last():
            timestep = env.step(agent(timestep))
        rewards.append(timestep.reward)
    return -np.array(rewards)


@pytest.mark.parametrize("name", ["closed-loop-one-step-warm-s0", "closed-loop-traced-shift-s0"])
def test_a_shelf_agent_in_thread_env_scores_as_evaluate_does(name):
    policy = evolve.load_policy(name)
    backend = policy.backend()
    for goals in ("moves", "shapes"):
        tasks = make_tasks(backend, 12, moves=1, rng=np.random.default_rng(8), goals=goals)
        evaluated = config_evaluator(policy.config, backend, 4).rollout([policy.ensemble], tasks).scores[0]
        np.testing.assert_array_equal(agent_scores(policy, backend, tasks, 4), evaluated)


@pytest.mark.parametrize("name", ["physics-one-step-s0", "closed-loop-traced-shift-s0"])
def test_a_shelf_agent_on_the_cable_scores_as_evaluate_does(name):
    observation = "raster" if rendering_problem() else "render"
    backend = make_backend("mujoco", observation=observation)
    policy = evolve.load_policy(name)
    tasks = make_tasks(backend, 3, moves=1, rng=np.random.default_rng(1))
    actions = 1 if name.startswith("physics") else 2
    evaluated = config_evaluator(policy.config, backend, actions).rollout([policy.ensemble], tasks).scores[0]
    np.testing.assert_array_equal(agent_scores(policy, backend, tasks, actions), evaluated)
    backend.close()


def test_the_env_replays_a_batch_in_order_and_stops_on_a_stop_action():
    backend = make_backend("kinematic", n_nodes=12)
    tasks = make_tasks(backend, 2, moves=1, rng=np.random.default_rng(0), goals="random")
    env = ThreadEnv(backend, tasks=tasks)
    assert env.actions == 10
    for t in (0, 1, 0):
        env.reset()
        np.testing.assert_array_equal(env.task.start[0], tasks.start[t])
        last = env.step(np.array([0.0, 0.0, 0.0, 0.0, 1.0]))
        assert last.last() and last.reward == pytest.approx(-1.0)
    assert env.step(np.zeros(5)).step_type is dm_env.StepType.FIRST
    np.testing.assert_array_equal(env.task.start[0], tasks.start[1])


@pytest.mark.parametrize("current, goal, match", [
    (np.zeros((48, 48)), np.ones((48, 48)), "current shows no thread"),
    (np.ones((48, 48)), np.full((48, 48), 2, np.uint8), "goal must hold 0 and 1"),
    (np.ones((48, 40)), np.ones((48, 48)), "current must be a square raster"),
    (np.ones((48, 48)), np.full((48, 48), np.nan), "goal must hold values in"),
    (np.ones((48, 48)), np.array([["a"] * 48] * 48), "goal must be a raster"),
    (np.ones((2, 48, 48)), np.ones((3, 48, 48)), "current must be rasters shaped like the goal"),
])
def test_bad_rasters_name_the_argument(current, goal, match):
    with pytest.raises(ValueError, match=match):
        evolve.load_policy("improved-one-step-s0").act(current, goal)
