import logging

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjthread import distance, make_backend, make_tasks
from mjthread.backends import mujoco_program, mujoco_rollout
from mjthread.geometry import segment_lengths
from mjthread.shapes import random_walks

N = 10


@pytest.fixture(scope="module")
def backend():
    return make_backend("mujoco", n_nodes=N, observation="raster")


@pytest.fixture(scope="module")
def moved(backend):
    rng = np.random.default_rng(0)
    states = backend.random_states(12, rng)
    node = rng.integers(0, N, 12)
    node[[3, 7]] = -1
    target = rng.uniform(-1.0, 1.0, (12, 2))
    result = backend.apply(states, node, target)
    return states, node, target, result


@settings(max_examples=6)
@given(st.integers(0, 2**32 - 1))
def test_manipulated_node_ends_within_003_of_its_target(backend, seed):
    rng = np.random.default_rng(seed)
    states = backend.random_states(6, rng)
    node = rng.integers(0, N, 6)
    target = rng.uniform(-1.0, 1.0, (6, 2))
    result = backend.apply(states, node, target)
    assert not backend.last_failed.any()
    error = np.sqrt(((result[np.arange(6), node] - target) ** 2).sum(axis=1))
    assert (error < 0.03).all(), error


def test_settled_threads_keep_their_length_rest_and_lie_on_the_table(backend, moved):
    states, node, target, result = moved
    assert not backend.last_failed.any() and backend.last_at_rest.all() and not backend.last_off_table.any()
    assert np.allclose(segment_lengths(result), backend.spacing, rtol=0.05)
    frames = backend.manipulation_frames(states[:4], node[:4], target[:4], stride=10)
    end = frames.vertices[-1]
    assert np.allclose(end[..., 2], backend.scene.rest_height, atol=0.2 * backend.config.radius)
    assert np.allclose(np.sqrt((np.diff(end, axis=1) ** 2).sum(axis=-1)), backend.spacing, rtol=0.05)


def test_off_table_flags_exactly_the_threads_left_propped_up():
    # High friction and a straight descent let the rigid edges prop a vertex up (3% of these moves).
    sticky = make_backend("mujoco", n_nodes=N, observation="raster", friction=5.0, lift=0.2, glide=0.0)
    rng = np.random.default_rng(0)
    states = sticky.random_states(400, rng)
    node = rng.integers(0, N, 400)
    target = rng.uniform(-1.0, 1.0, (400, 2))
    sticky.apply(states, node, target)
    flagged = np.flatnonzero(sticky.last_off_table)
    assert flagged.size
    rows = np.concatenate([flagged[:4], np.flatnonzero(~sticky.last_off_table)[:4]])
    end = sticky.manipulation_frames(states[rows], node[rows], target[rows], stride=50).vertices[-1]
    lifted = end[..., 2].max(axis=1) - sticky.scene.rest_height > 0.2 * sticky.config.radius
    assert np.array_equal(lifted, sticky.last_off_table[rows])


def test_no_manipulation_leaves_the_state_as_it_is(backend, moved):
    states, node, _, result = moved
    assert np.array_equal(result[node < 0], states[node < 0])
    assert (backend.last_steps[node < 0] == 0).all() and (backend.last_steps[node >= 0] > 0).all()


def test_random_states_are_the_kinematic_walks_settled(backend):
    states = backend.random_states(8, np.random.default_rng(5))
    walks = random_walks(8, N, backend.spacing, np.radians(30), np.random.default_rng(5))
    assert (distance(states, walks) < 0.005).all()
    assert np.allclose(segment_lengths(states), backend.spacing, rtol=0.05)


def test_same_seed_gives_bit_identical_results_for_one_and_two_threads():
    results = []
    for threads in (1, 2):
        backend = make_backend("mujoco", n_nodes=N, observation="raster", threads=threads)
        rng = np.random.default_rng(11)
        states = backend.random_states(6, rng)
        results.append((states, backend.apply(states, rng.integers(0, N, 6), rng.uniform(-1, 1, (6, 2)))))
    assert np.array_equal(results[0][0], results[1][0])
    assert np.array_equal(results[0][1], results[1][1])


def test_each_result_depends_only_on_its_own_row(backend, moved):
    states, node, target, result = moved
    order = np.random.default_rng(1).permutation(len(states))
    part = order[:5]
    assert np.array_equal(backend.apply(states[part], node[part], target[part]), result[part])


def test_absurd_timestep_is_caught_counted_and_undone(caplog):
    backend = make_backend("mujoco", n_nodes=N, observation="raster", timestep=0.1)
    rng = np.random.default_rng(0)
    states = random_walks(6, N, backend.spacing, np.radians(30), rng)
    node, target = rng.integers(0, N, 6), rng.uniform(-0.8, 0.8, (6, 2))
    with caplog.at_level(logging.WARNING, logger="mjthread"):
        result = backend.apply(states, node, target)
    failed = backend.last_failed
    assert failed.sum() >= 3 and backend.failures >= failed.sum()
    assert np.array_equal(result[failed], states[failed])
    assert "diverged" in caplog.text


def test_nan_and_huge_states_are_reported_as_divergence(backend):
    positions = backend._lift(backend.random_states(3, np.random.default_rng(2)))
    positions[1, 3, 0] = np.nan
    positions[2, 2, 2] = 1e9
    outcome = mujoco_rollout.run(backend.scene, positions, mujoco_program.settle_program(3))
    assert outcome.failed.tolist() == [False, True, True]
    assert all("MuJoCo warning" in r or "non-finite" in r for r in outcome.reasons[1:])


def test_tasks_on_physics_are_reached_by_the_physics_moves(backend):
    tasks = make_tasks(backend, 4, moves=1, rng=np.random.default_rng(3))
    assert tasks.start.shape == tasks.goal.shape == (4, N, 2)
    assert (tasks.initial_distance > 0.1).all()
    assert np.array_equal(backend.apply(tasks.start, tasks.nodes[:, 0], tasks.targets[:, 0]), tasks.goal)


def test_frames_follow_the_manipulation(backend, moved):
    states, node, target, result = moved
    rows = np.array([0, 3])  # one manipulation, one node = -1
    frames = backend.manipulation_frames(states[rows], node[rows], target[rows], stride=5)
    assert np.array_equal(frames.result, result[rows])
    assert np.allclose(frames.vertices[0, ..., :2], states[rows])
    assert np.allclose(frames.vertices[-1, ..., :2], result[rows], atol=1e-9)
    assert frames.holding[0, 0] and not frames.holding[:, 1].any() and not frames.holding[-1].any()
    lifted = frames.vertices[:, 0, node[0], 2].max()
    assert lifted > backend.scene.rest_height + 0.5 * backend.config.lift
    assert np.allclose(frames.vertices[:, 1], frames.vertices[0, 1])


@pytest.mark.parametrize(
    "options, name",
    [
        ({"n_nodes": 2}, "n_nodes"),
        ({"radius": 0.03}, "radius"),
        ({"timestep": 0.0}, "timestep"),
        ({"young": -1.0}, "young"),
        ({"friction": float("nan")}, "friction"),
        ({"lift": 0.5}, "lift"),
        ({"threads": -1}, "threads"),
        ({"stretch_limit": 1.0}, "stretch_limit"),
        ({"observation": "lidar"}, "observation"),
        ({"camera": "xray"}, "camera"),
        ({"check_every": 0}, "check_every"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_bad_options_name_the_option(options, name):
    with pytest.raises(ValueError, match=name):
        make_backend("mujoco", **options)
