import numpy as np
import pytest

from evolve import Architecture, Ensemble
from evolve.baselines import oracle, oracle_in_cells, random_policy
from evolve.evaluate import Evaluator
from mjthread.backends.base import apply_unique
from mjthread import make_backend, make_tasks, task_score

ARCH = Architecture(((2, 3), (3, 2)), kernel_size=5)


def setup(moves, seed=0, P=4, T=6):
    rng = np.random.default_rng(seed)
    backend = make_backend("kinematic", n_nodes=12)
    tasks = make_tasks(backend, T, moves=moves, rng=rng)
    return backend, tasks, [Ensemble.random(rng, ARCH) for _ in range(P)]


def test_rollout_scores_the_final_state_of_each_individual():
    backend, tasks, pop = setup(moves=2)
    rollout = Evaluator(backend).rollout(pop, tasks)
    assert rollout.scores.shape == (4, 6) and len(rollout.states) == 3
    assert np.allclose(rollout.scores, task_score(rollout.states[-1], tasks.start[None], tasks.goal[None]))
    for move in range(2):
        before, after = rollout.states[move], rollout.states[move + 1]
        for p in range(4):
            expected = backend.apply(before[p], rollout.nodes[p, :, move], rollout.targets[p, :, move])
            assert np.array_equal(after[p], expected)


def test_chunks_of_individuals_and_tasks_give_the_same_numbers():
    backend, tasks, pop = setup(moves=2, P=4, T=6)
    evaluator = Evaluator(backend)
    whole = evaluator.rollout(pop, tasks).scores
    parts = np.block([[evaluator.rollout(pop[p], tasks.subset(t)).scores for t in (slice(0, 2), slice(2, 6))]
                      for p in (slice(0, 3), slice(3, 4))])
    assert np.array_equal(whole, parts)


def test_fft_evaluation_splits_exactly_over_individuals():
    # with FFT kernels the per-frequency products are exact per individual; splitting the
    # tasks changes matrix shapes and so the float32 rounding (not the draws)
    rng = np.random.default_rng(3)
    backend = make_backend("kinematic", n_nodes=12)
    tasks = make_tasks(backend, 5, moves=1, rng=rng)
    pop = [Ensemble.random(rng, Architecture(((2, 2), (2, 2)), kernel_size=9)) for _ in range(5)]
    evaluator = Evaluator(backend)
    whole = evaluator.rollout(pop, tasks).scores
    assert np.array_equal(whole, np.concatenate([evaluator.rollout(pop[s], tasks).scores for s in (slice(0, 2), slice(2, 5))]))


def test_evaluation_is_deterministic_and_cache_independent():
    backend, tasks, pop = setup(moves=1)
    a = Evaluator(backend).rollout(pop, tasks).scores
    warm = Evaluator(backend)
    warm.rollout(pop[::-1], tasks)
    assert np.array_equal(a, warm.rollout(pop, tasks).scores)


def test_apply_unique_simulates_repeats_once():
    backend, tasks, _ = setup(moves=1, T=3)
    states = np.repeat(tasks.start, 4, axis=0)
    node = np.tile([0, 5, -1, 5], 3)
    target = np.zeros((12, 2))
    result, count = apply_unique(backend, states, node, target)
    assert count == 6 and np.array_equal(result, backend.apply(states, node, target))


def test_oracle_solves_kinematic_tasks_and_beats_the_random_policy():
    for moves in (1, 2):
        backend, tasks, _ = setup(moves=moves, T=16)
        assert np.allclose(oracle(backend, tasks), 0.0)
        cells = oracle_in_cells(backend, tasks)
        rand = random_policy(backend, tasks, seed=0)
        assert cells.mean() < 0.3 < rand.mean()
        assert np.array_equal(rand[5:], random_policy(backend, tasks.subset(slice(5, None)), seed=0, index=range(5, 16)))


def test_the_pick_map_shows_the_place_map_the_grasped_node_as_a_second_pass_would():
    import torch

    from cnn_reference import reference_forward
    from evolve.policy import PolicyConfig, decode, input_maps
    from mjthread.geometry import point_to_cell

    rng = np.random.default_rng(3)
    backend = make_backend("kinematic", n_nodes=12)
    tasks = make_tasks(backend, 5, moves=2, rng=rng)
    R, P, names = 16, 3, ("current", "goal", "pick")
    kernels = rng.normal(size=(P, 2, 3, 9, 9)).astype(np.float32)
    kernels[:, 1, 2] *= 20  # a strong pick kernel: the place must move with the pick
    policy = PolicyConfig(inputs=names, pick_on_thread=True)
    rollout = Evaluator(backend, resolution=R, policy=policy).rollout_kernels([kernels], tasks)
    for p in range(P):  # the slow reference: each move, the CNN twice, the pick map one-hot on the grasped node
        state = tasks.start
        for move in range(2):
            view = backend.observe(state, R)
            x = input_maps(view, backend.observe(tasks.goal, R), names)
            first = reference_forward([kernels[p:p + 1]], x)[0]
            node, _ = decode(first, state, pick_mask=view)
            rows, cols = point_to_cell(state[np.arange(5), node], R)
            x[np.arange(5), 2, rows, cols] = 1.0
            second = reference_forward([kernels[p:p + 1]], x)[0]
            again, target = decode(torch.stack([first[:, 0], second[:, 1]], dim=1), state, pick_mask=view)
            assert np.array_equal(again, node) and np.array_equal(rollout.nodes[p, :, move], node)
            assert np.allclose(rollout.targets[p, :, move], target)
            state = backend.apply(state, node, target)
    plain = Evaluator(backend, resolution=R, policy=PolicyConfig(inputs=names, pick_on_thread=True))
    kernels[:, 1, 2] = 0  # without its pick kernel the place map is the one-pass map
    no_pick = plain.rollout_kernels([kernels], tasks)
    one_pass = Evaluator(backend, resolution=R, policy=PolicyConfig(inputs=names[:2], pick_on_thread=True))
    assert np.array_equal(no_pick.targets, one_pass.rollout_kernels([kernels[:, :, :2]], tasks).targets)


@pytest.mark.parametrize("actions", [0, 3])
def test_clones_share_one_play_and_change_no_number(actions):
    from evolve.ensemble import population_kernels
    from evolve.policy import PolicyConfig
    from mjthread import make_backend, make_tasks

    backend = make_backend("kinematic", n_nodes=10)
    tasks = make_tasks(backend, 5, moves=1, rng=np.random.default_rng(4))
    arch = Architecture(((2, 2), (2, 2)), 5)
    a, b = (Ensemble.random(np.random.default_rng(k), arch) for k in (1, 2))
    evaluator = Evaluator(backend, policy=PolicyConfig(stop="observed" if actions else "never"), actions=actions)
    population = [a, b, a, a]
    shared = evaluator.rollout(population, tasks, keep_maps=True)
    alone = evaluator.rollout_kernels(population_kernels(population, 5), tasks, keep_maps=True)  # every clone played
    for name in ("scores", "nodes", "targets", "per_action", "taken"):
        assert np.array_equal(getattr(shared, name), getattr(alone, name)), name
    assert all(np.array_equal(x, y) for x, y in zip(shared.states, alone.states))
    assert all(np.array_equal(x, y) for x, y in zip(shared.maps, alone.maps))
    assert shared.simulated <= alone.simulated
