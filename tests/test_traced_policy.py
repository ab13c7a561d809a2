"""The traced policy and its tracing: mjthread.trace, evolve.actors and the evaluator's traced policy against slow references."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evolve import Architecture, Ensemble
from evolve.evaluate import Evaluator
from evolve.policy import PolicyConfig
from mjthread import make_backend, make_tasks, task_score
from evolve.actors import checked_move, counterparts, nearness, thread_model
from mjthread.geometry import cell_to_point, distance, snap_pick
from mjthread.trace import Trace, trace

BACKEND = make_backend("kinematic", n_nodes=12)
R = 48
TRACED = PolicyConfig(inputs=("current", "goal", "shift"), checks=1)


def rasters(seed: int, count: int) -> np.ndarray:
    return BACKEND.observe(BACKEND.random_states(count, np.random.default_rng(seed)), R)


def test_trace_is_each_rasters_walk_once_per_distinct_raster_and_empty_rasters_give_nothing():
    views = rasters(0, 5)
    batch = np.concatenate([views, views[:2], np.zeros((1, R, R), np.uint8)])
    lines, fractions = trace(batch, 12)
    assert lines.shape == (8, 12, 2) and fractions.shape == (8, R, R)
    for k, raster in enumerate(views):
        walk = Trace(raster > 0)
        np.testing.assert_array_equal(lines[k], walk.line(12))
        assert ((fractions[k] >= 0) == (raster > 0)).all()
        np.testing.assert_array_equal(fractions[k][tuple(walk.xy.astype(int).T)], walk.fraction)
    np.testing.assert_array_equal(lines[5:7], lines[:2])
    assert (lines[7] == 0).all() and (fractions[7] == -1).all()


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000))
def test_counterparts_agree_with_a_cell_by_cell_reference(seed):
    views = rasters(seed, 2)
    goal_lines = trace(rasters(seed + 1, 2), 12)[0]
    _, fractions = trace(views, 12)
    point, shifts = counterparts(fractions, goal_lines)
    for t in range(2):
        for r, c in zip(*np.nonzero(views[t])):
            k = int(round(fractions[t, r, c] * 11))
            centre = cell_to_point(r, c, R)
            assert point[t, r, c] == k
            assert np.isclose(shifts[0, t, r, c], np.linalg.norm(centre - goal_lines[t, k]) / 2)
            assert np.isclose(shifts[1, t, r, c], np.linalg.norm(centre - goal_lines[t, 11 - k]) / 2)
    assert (shifts[:, views == 0] == 0).all()


def test_shift_and_checks_go_together():
    for bad in (dict(inputs=("current", "shift")), dict(checks=2), dict(inputs=("shift",), checks=-1),
                dict(inputs=("shift", "pick"), checks=1), dict(inputs=("shift",), checks=1, model="rope")):
        with pytest.raises(ValueError, match="shift|checks|model"):
            PolicyConfig(**bad)


def largest_shift_reference(tasks, actions: int) -> np.ndarray:
    """The traced policy with a kernel that passes the shift map through, task by task: each way
    round the thread cell of the largest shift (first in row-major order), the better prediction
    kept if it beats staying. Scores after each action, (T, K)."""
    n, out = BACKEND.n_nodes, []
    goal_lines = [Trace(g > 0).line(n) for g in BACKEND.observe(tasks.goal, R)]
    for t in range(len(tasks)):
        state, scores = tasks.start[t], []
        goal = goal_lines[t]
        for _ in range(actions):
            walk = Trace(BACKEND.observe(state[None], R)[0] > 0)
            line = walk.line(n)
            best, move = nearness(line, goal), None
            for way in (goal, goal[::-1]):
                cells = sorted(map(tuple, walk.xy.astype(int)))
                f = {tuple(cell): walk.fraction[k] for k, cell in enumerate(walk.xy.astype(int))}
                shift = [np.linalg.norm(cell_to_point(*cell, R) - way[int(round(f[cell] * (n - 1)))]) for cell in cells]
                cell = cells[int(np.argmax(shift))]
                k = int(round(f[cell] * (n - 1)))
                cost = nearness(BACKEND.apply(line[None], np.array([k]), way[k][None])[0], goal)
                if cost < best:
                    best, move = cost, (snap_pick(state, cell_to_point(*cell, R)), way[k])
            if move is not None:
                state = BACKEND.apply(state[None], np.array([move[0]]), move[1][None])[0]
            scores.append(task_score(state, tasks.start[t], tasks.goal[t]))
        out.append(scores)
    return np.array(out)


def test_the_traced_policy_with_a_pass_through_kernel_is_the_largest_shift_rule():
    tasks = make_tasks(BACKEND, 6, moves=1, rng=np.random.default_rng(4))
    kernel = np.zeros((1, 2, 3, 3, 3), np.float32)
    kernel[0, 0, 2, 1, 1] = 1.0
    rollout = Evaluator(BACKEND, policy=TRACED, actions=3).rollout_kernels([kernel], tasks)
    np.testing.assert_allclose(rollout.per_action[0], largest_shift_reference(tasks, 3))


def test_a_population_plays_as_its_members_do_alone_and_a_solved_task_is_left_alone():
    rng = np.random.default_rng(7)
    population = [Ensemble.random(rng, Architecture(((3, 2),), kernel_size=5)) for _ in range(3)]
    tasks = make_tasks(BACKEND, 5, moves=1, rng=np.random.default_rng(8))
    evaluator = Evaluator(BACKEND, policy=PolicyConfig(inputs=("current", "goal", "shift"), checks=2), actions=3)
    together = evaluator.rollout(population, tasks)
    for k, member in enumerate(population):
        alone = evaluator.rollout([member], tasks)
        np.testing.assert_array_equal(alone.per_action[0], together.per_action[k])
    on_world = Evaluator(BACKEND, policy=dataclasses.replace(evaluator.policy, model="world"), actions=3)
    np.testing.assert_array_equal(on_world.rollout(population, tasks).per_action, together.per_action)  # the same model here
    views = BACKEND.observe(tasks.start, R)
    scores = lambda shift: np.random.default_rng(9).normal(size=(3, *shift.shape))
    cell = checked_move(scores, views, trace(views, 12)[0], BACKEND, 2, 3)[0]
    assert (cell == -1).all()  # on the goal already: no move beats staying


def test_the_model_of_the_cable_is_the_kinematic_thread_of_its_nodes_and_spacing():
    assert thread_model(BACKEND) is BACKEND
    cable = make_backend("mujoco", n_nodes=10, spacing=0.05)
    model = thread_model(cable)
    assert (model.n_nodes, model.config.spacing) == (10, 0.05)
    cable.close()


def test_a_margin_holds_back_small_gains_and_the_place_search_never_predicts_worse():
    tasks = make_tasks(BACKEND, 24, moves=1, rng=np.random.default_rng(11))
    views, goal_view = BACKEND.observe(tasks.start, R), BACKEND.observe(tasks.goal, R)
    lines, goal = trace(views, 12)[0], trace(goal_view, 12)[0]
    scores = lambda shift: np.random.default_rng(3).normal(size=(1, *shift.shape))
    predicted = lambda cell, target: nearness(BACKEND.apply(lines, np.where(cell >= 0, _points(views, cell), 0), target), goal)
    plain, held = checked_move(scores, views, goal, BACKEND, 3, 1)[:2], checked_move(scores, views, goal, BACKEND, 3, 1, margin=0.05)[:2]
    gain = nearness(lines, goal) - predicted(*plain)
    assert (held[0][gain <= 0.05] == -1).all() and (held[0][gain > 0.05] == plain[0][gain > 0.05]).all()
    searched = checked_move(scores, views, goal, BACKEND, 3, 1, refine=3)[:2]
    np.testing.assert_array_equal(searched[0], plain[0])
    acted = plain[0] >= 0
    assert (predicted(*searched)[acted] <= predicted(*plain)[acted] + 1e-12).all()
    assert (predicted(*searched)[acted] < predicted(*plain)[acted]).any()


def _points(views, cell):
    """The traced line's point of each picked cell (row * R + col), as checked_move grasps it."""
    lines, fractions = trace(views, 12)
    point, _ = counterparts(fractions, lines)
    return point.reshape(len(cell), -1)[np.arange(len(cell)), np.maximum(cell, 0)]


def test_checks_verified_on_the_world_take_the_worlds_best_of_the_models_best():
    tasks = make_tasks(BACKEND, 24, moves=1, rng=np.random.default_rng(12))
    views, goal = BACKEND.observe(tasks.start, R), trace(BACKEND.observe(tasks.goal, R), 12)[0]
    lines = trace(views, 12)[0]
    scores = lambda shift: np.random.default_rng(5).normal(size=(1, *shift.shape))
    wrong = make_backend("kinematic", n_nodes=12, max_angle=20.0)  # a model that mispredicts the world
    on_world = checked_move(scores, views, goal, BACKEND, 3, 1)
    every = checked_move(scores, views, goal, wrong, 3, 1, world=BACKEND, verify=7)  # 2 x 3 candidates and the chosen one
    np.testing.assert_array_equal(every[0], on_world[0])
    np.testing.assert_array_equal(every[1][every[0] >= 0], on_world[1][on_world[0] >= 0])
    assert not np.array_equal(checked_move(scores, views, goal, wrong, 3, 1)[0], on_world[0])
    for m, margin in ((1, 0.0), (2, 0.03)):
        cell, target, _ = checked_move(scores, views, goal, wrong, 3, 1, margin=margin, world=BACKEND, verify=m)
        acted = cell >= 0
        ends = BACKEND.apply(lines, np.where(acted, _points(views, cell), -1), target)
        assert (nearness(ends, goal)[acted] < nearness(lines, goal)[acted] - margin).all()
    with pytest.raises(ValueError, match="world"):
        checked_move(scores, views, goal, wrong, 3, 1, verify=2)


def test_an_evaluation_records_the_checks_it_played_with():
    from evolve import load_policy

    policy = load_policy("closed-loop-traced-shift-k16-s0")
    changed = policy.checked_on(checks=8, verify=3).evaluate(tasks=4, actions=2)
    assert (changed["checks"], changed["verify"], changed["model"]) == (8, 3, "kinematic")
    plain = policy.evaluate(tasks=4, actions=2)
    assert plain["checks"] == 16 and "verify" not in plain
    everything = policy.checked_on(verify=33).evaluate(tasks=4, actions=2)  # 2 x 16 candidates and the chosen one
    assert everything["policy"]["mean"] == plain["policy"]["mean"]  # the world is the model here


def test_rows_not_acting_are_neither_checked_nor_moved():
    from mjthread.backends.kinematic import KinematicBackend

    class Counting(KinematicBackend):
        moved = 0

        def apply(self, states, node, target):
            Counting.moved += int((np.asarray(node) >= 0).sum())
            return super().apply(states, node, target)

    model = Counting(n_nodes=12)
    tasks = make_tasks(BACKEND, 8, moves=1, rng=np.random.default_rng(21))
    views, goal = BACKEND.observe(tasks.start, R), trace(BACKEND.observe(tasks.goal, R), 12)[0]
    scores = lambda shift: np.random.default_rng(6).normal(size=(1, *shift.shape))
    every = checked_move(scores, views, goal, model, 3, 1, world=model, verify=2)
    acting = np.arange(8) % 2 == 0
    Counting.moved = 0
    some = checked_move(scores, views, goal, model, 3, 1, world=model, verify=2, acting=acting)
    assert (some[0][~acting] == -1).all() and np.array_equal(some[0][acting], every[0][acting])
    np.testing.assert_array_equal(some[1][acting], every[1][acting])
    half = Counting.moved
    Counting.moved = 0
    checked_move(scores, views, goal, model, 3, 1, world=model, verify=2, acting=np.zeros(8, bool))
    assert Counting.moved == 0 < half


def test_smoothing_the_walk_keeps_its_ends_and_shortens_its_staircase():
    views = rasters(31, 16)
    plain, smoothed = trace(views, 12)[0], trace(views, 12, smooth=1)[0]
    np.testing.assert_array_equal(plain, trace(views, 12, smooth=0)[0])
    np.testing.assert_allclose(smoothed[:, [0, -1]], plain[:, [0, -1]])
    length = lambda lines: np.linalg.norm(np.diff(lines, axis=1), axis=-1).sum(axis=1)
    assert (length(smoothed) <= length(plain) + 1e-9).all() and (length(smoothed) < length(plain)).any()


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000))
def test_fractions_along_a_line_are_those_of_each_cells_nearest_point(seed):
    from mjthread.trace import fractions_along

    states = BACKEND.random_states(3, np.random.default_rng(seed))
    on = BACKEND.observe(states, R).astype(bool)
    got = fractions_along(states, on)
    for b in range(3):
        for row, col in zip(*np.nonzero(on[b])):
            nearest = np.argmin([np.hypot(*(cell_to_point(row, col, R) - p)) for p in states[b]])
            assert got[b, row, col] == nearest / 11
    assert (got[~on] == -1).all()


def test_registering_a_line_keeps_the_thread_and_pulls_a_perturbed_one_towards_it():
    from mjthread.trace import register

    states = BACKEND.random_states(32, np.random.default_rng(8))
    views, spacing = BACKEND.observe(states, R), BACKEND.config.spacing
    kept, uncovered = register(views, states, spacing)
    assert distance(kept, states).max() < 0.01 and (uncovered == 0).all()
    noisy = states + np.random.default_rng(9).normal(scale=0.02, size=states.shape)
    pulled, _ = register(views, noisy, spacing)
    assert distance(pulled, states).mean() < 0.7 * distance(noisy, states).mean()
    np.testing.assert_array_equal(pulled, register(views, noisy, spacing)[0])
    assert register(views[:0], states[:0], spacing)[0].shape == (0, 12, 2)
    assert register(np.zeros_like(views[:2]), states[:2], spacing)[1].tolist() == [1.0, 1.0]
    with pytest.raises(ValueError, match="lines"):
        register(views, states[:3], spacing)


def test_checks_start_from_an_estimate_where_one_is_known():
    tasks = make_tasks(BACKEND, 8, moves=1, rng=np.random.default_rng(14))
    views, goal = BACKEND.observe(tasks.start, R)[None], trace(BACKEND.observe(tasks.goal, R), 12)[0]
    scores = lambda shift: np.random.default_rng(7).normal(size=(1, *shift.shape[-3:]))
    unknown = np.full((8, 12, 2), np.nan)
    plain, none_known = checked_move(scores, views, goal, BACKEND, 3, 1), checked_move(scores, views, goal, BACKEND, 3, 1, estimate=unknown)
    for a, b in zip(plain, none_known):
        np.testing.assert_array_equal(a, b)
    estimate = unknown.copy()
    estimate[::2] = tasks.start[::2]  # the truth, on every other row
    cell, target, ends = checked_move(scores, views, goal, BACKEND, 3, 1, estimate=estimate)
    known = (np.arange(8) % 2 == 0) & (cell >= 0)
    assert known.any()
    node = snap_pick(tasks.start[known], cell_to_point(cell[known] // R, cell[known] % R, R), 1.0)
    np.testing.assert_allclose(ends[known], BACKEND.apply(tasks.start[known], node, target[known]))
    assert np.isnan(ends[cell < 0]).all()
    with pytest.raises(ValueError, match="views"):
        checked_move(scores, views[0], goal, BACKEND, 3, 2, estimate=np.full((16, 12, 2), np.nan))


def test_a_lookahead_values_a_move_by_its_best_follow_up_never_worse_than_the_move_alone():
    from evolve.actors import _lookahead

    tasks = make_tasks(BACKEND, 6, moves=2, rng=np.random.default_rng(15))
    goal, starts = tasks.goal, np.broadcast_to(tasks.start, (4, 6, 12, 2))
    predicted = BACKEND.apply(starts.reshape(-1, 12, 2), np.tile(np.arange(4) * 3, 6), goal[:, 5].repeat(4, 0)).reshape(4, 6, 12, 2)
    costs = nearness(predicted, goal)
    costs[3, 0] = np.inf  # no candidate there
    valued = _lookahead(BACKEND, predicted, goal, costs, 2)
    assert (valued <= costs).all() and ((valued < costs).sum(axis=0) <= 2).all()
    assert np.isinf(valued[3, 0]) and (valued < costs).any()


def test_a_tracking_policy_carries_its_prediction_and_plays_the_same_from_the_same_seed():
    from evolve import load_policy

    policy = load_policy("closed-loop-traced-shift-k16-s0")
    tracked = policy.checked_on(track=True, smooth=1, lookahead=2)
    first, again = (tracked.evaluate(tasks=6, actions=3, goals="random") for _ in range(2))
    assert first["policy"]["mean"] == again["policy"]["mean"]
    assert (first["track"], first["smooth"], first["lookahead"]) == (True, 1, 2)
    assert first["policy"]["mean"] != policy.evaluate(tasks=6, actions=3, goals="random")["policy"]["mean"]
    task = make_tasks(BACKEND, 1, moves=1, rng=np.random.default_rng(3))
    episode = tracked.episode(BACKEND.observe(task.goal, R)[0])
    episode.act(BACKEND.observe(task.start, R)[0])
    assert np.isfinite(episode._goal.memory["lines"]).all() or episode.stopped.all()


def test_lookahead_and_refine_do_not_go_together_and_track_is_a_flag():
    with pytest.raises(ValueError, match="lookahead and refine"):
        dataclasses.replace(TRACED, lookahead=2, refine=1)
    with pytest.raises(ValueError, match="track"):
        dataclasses.replace(TRACED, track=1)
