import numpy as np
import pytest
import torch

from evolve import Architecture, Ensemble, cnn_forward, decode
from evolve.ensemble import population_kernels
from cnn_reference import reference_forward
from mjthread import make_backend, rasterize
from mjthread.geometry import cell_to_point


def random_kernels(rng, P, layers, k):
    return [rng.uniform(-1, 1, (P, o, i, k, k)).astype(np.float32) for i, o in layers]


def binary_obs(rng, shape, density=0.05):
    return (rng.random(shape) < density).astype(np.uint8)


def clear_argmax(maps, margin=1e-4):
    """Maps whose best cell beats the runner-up by a relative margin (argmax well defined in float32)."""
    flat = maps.flatten(-2)
    top = flat.topk(2, dim=-1).values
    return (top[..., 0] - top[..., 1]) > margin * top[..., 0]


@pytest.mark.parametrize("method", ["fft", "direct"])
@pytest.mark.parametrize("shared", [True, False])
@pytest.mark.parametrize("R, k", [(16, 5), (20, 9), (48, 17)])
def test_batched_cnn_matches_per_individual_conv2d(method, shared, R, k):
    rng = np.random.default_rng(R + k)
    P, T = (2, 2) if R == 48 else (3, 4)
    kernels = random_kernels(rng, P, ((2, 4), (4, 3), (3, 2)), k)
    obs = binary_obs(rng, (T, 2, R, R) if shared else (P, T, 2, R, R))
    maps = cnn_forward(kernels, obs, method=method)
    expected = reference_forward(kernels, obs)
    assert maps.shape == (P, T, 2, R, R) and maps.dtype == torch.float32
    assert torch.allclose(maps, expected, rtol=1e-4, atol=1e-7)
    assert torch.allclose(maps.sum(dim=(-2, -1)), torch.ones(P, T, 2), atol=1e-5)
    clear = clear_argmax(expected)
    agree = maps.flatten(-2).argmax(-1) == expected.flatten(-2).argmax(-1)
    assert clear.float().mean() >= 0.5 and agree[clear].all()


@pytest.mark.parametrize("activation", ["softmax", "relu"])
def test_many_chunks_of_individuals_and_tasks_match_the_reference(monkeypatch, activation):
    import evolve.policy as policy

    one_task = 4 * 24 * 13 * 8  # bytes of one task's largest spectrum: 4 maps of 24 x 13 frequencies
    monkeypatch.setattr(policy, "CHUNK_BYTES", 3 * one_task)  # one individual per chunk, tasks in blocks of 3
    rng = np.random.default_rng(11)
    kernels = random_kernels(rng, 5, ((3, 4), (4, 2)), 9)
    obs = binary_obs(rng, (7, 3, 20, 20))
    expected = reference_forward(kernels, obs, activation=activation)
    assert torch.allclose(cnn_forward(kernels, obs, activation=activation), expected, rtol=1e-4, atol=1e-7)
    one = [k[:1] for k in kernels]
    chunked = cnn_forward(one, obs, activation=activation)
    assert torch.allclose(chunked, expected[:1], rtol=1e-4, atol=1e-7)
    monkeypatch.setattr(policy, "CHUNK_BYTES", 2**30)
    assert torch.equal(chunked, cnn_forward(one, obs, activation=activation))  # task blocks change no number


@pytest.mark.parametrize("seed", range(4))
def test_scaled_distance_maps_rank_as_the_heuristic(seed):
    from evolve.baselines import heuristic_action
    from evolve.policy import input_maps

    rng = np.random.default_rng(seed)
    current = (rng.random((8, 12, 12)) < 0.1).astype(np.uint8)
    goal = (rng.random((8, 12, 12)) < 0.1).astype(np.uint8)
    current[0], goal[1] = goal[0], 0  # no thread cell off the goal; an empty goal
    maps = input_maps(current, goal, ("current_from_goal", "goal_from_current"))
    assert maps.min() == 0 and maps.max(axis=(-2, -1))[2:].min() == 1 and (maps[:, 0] * (1 - current)).max() == 0
    assert maps[0].max() == 0 and maps[1, 1].max() == 0  # nothing to rank stays all zero
    assert np.array_equal(maps[1, 0], current[1])  # with no goal every thread cell is as far
    pick, place = heuristic_action(current, goal)
    flat = maps.reshape(8, 2, -1)
    for b in range(2, 8):  # the heuristic's cells hold the largest value (ties may put another cell first)
        assert flat[b, 0, pick[b]] == 1 and flat[b, 1, place[b]] == 1


def test_input_maps_and_masked_decoding():
    from evolve.policy import input_maps

    current = np.zeros((1, 4, 4), np.uint8)
    goal = np.zeros((1, 4, 4), np.uint8)
    current[0, 1, 1:3] = 1
    goal[0, 1, 2:4] = 1
    maps = input_maps(current, goal, ("current", "goal", "current_only", "goal_only", "x", "y"))
    assert maps.shape == (1, 6, 4, 4) and maps.dtype == np.float32
    distances = input_maps(current, goal, ("current_distance", "goal_distance"))  # field units: a cell is 0.5
    assert distances.shape == (1, 2, 4, 4) and distances[0, 0, 1, 1] == 0 and distances[0, 0, 1, 0] == 0.5
    assert distances[0, 1, 1, 0] == 1.0 and np.isclose(distances[0, 1, 3, 3], 2 * 0.5)
    assert maps[0, 2].sum() == 1 and maps[0, 2, 1, 1] == 1 and maps[0, 3].sum() == 1 and maps[0, 3, 1, 3] == 1
    assert np.allclose(maps[0, 4, 0], [-0.75, -0.25, 0.25, 0.75]) and np.allclose(maps[0, 5, :, 0], [0.75, 0.25, -0.25, -0.75])
    scores = np.zeros((1, 2, 4, 4))
    scores[0, :, 3, 3] = 5.0  # the unrestricted argmax lies off the thread and off the goal
    scores[0, 0, 1, 2] = scores[0, 1, 1, 3] = 1.0
    state = cell_to_point(np.array([1, 1, 1]), np.array([1, 2, 2]), 4)[None]
    free = decode(scores, state, snap=0.1)
    node, target = decode(scores, state, snap=0.1, pick_mask=current, place_mask=goal)
    assert free[0][0] == -1 and node[0] == 1 and np.allclose(target[0], cell_to_point(1, 3, 4))
    empty = np.zeros_like(current)
    assert np.array_equal(decode(scores, state, pick_mask=empty)[1], free[1])  # no allowed cell: unrestricted


@pytest.mark.parametrize("shared", [True, False])
@pytest.mark.parametrize("activation", ["softmax", "relu"])
def test_an_individuals_maps_do_not_depend_on_the_rest_of_the_batch(shared, activation):
    rng = np.random.default_rng(5)
    kernels = random_kernels(rng, 6, ((3, 4), (4, 4), (4, 2)), 9)
    obs = binary_obs(rng, (5, 3, 20, 20) if shared else (6, 5, 3, 20, 20))
    whole = cnn_forward(kernels, obs, activation=activation)
    for parts in ((1, 1, 1, 1, 1, 1), (2, 4), (1, 3, 2), (5, 1)):  # any split, singles included (executors' chunks)
        bounds = np.cumsum((0,) + parts)
        pieces = [cnn_forward([w[a:b] for w in kernels], obs if shared else obs[a:b], activation=activation)
                  for a, b in zip(bounds[:-1], bounds[1:])]
        assert torch.equal(torch.cat(pieces), whole)


def test_shared_first_layer_maps_are_computed_once_per_distinct_kernel_row_without_changing_a_number(monkeypatch):
    import evolve.policy as policy

    rng = np.random.default_rng(9)
    kernels = random_kernels(rng, 6, ((2, 3), (3, 2)), 9)
    kernels[0][3:] = kernels[0][:3]  # a bred population: individuals share first-layer rows
    kernels[0][:, 2] = kernels[0][:, 0]
    obs = binary_obs(rng, (4, 2, 20, 20))
    maps, index = policy._distinct_first_maps(torch.as_tensor(kernels[0]), torch.fft.rfft2(torch.as_tensor(obs, dtype=torch.float32), s=(24, 24)),
                                              20, 9, policy._softmax_maps, chunk=policy.CHUNK_BYTES)
    assert maps.shape == (6, 4, 20, 20) and index.shape == (6, 3)
    deduplicated = cnn_forward(kernels, obs)
    monkeypatch.setattr(policy, "_distinct_first_maps", lambda *args, **kwargs: None)
    assert torch.equal(deduplicated, cnn_forward(kernels, obs))
    assert torch.allclose(deduplicated, reference_forward(kernels, obs), rtol=1e-4, atol=1e-7)


def test_table_one_network_decodes_like_the_reference():
    rng = np.random.default_rng(7)
    population = [Ensemble.random(rng) for _ in range(2)]
    backend = make_backend("kinematic")
    states = backend.random_states(3, rng)
    obs = np.stack([rasterize(states), rasterize(states[::-1])], axis=1)
    kernels = population_kernels(population)
    maps, expected = cnn_forward(kernels, obs), reference_forward(kernels, obs)
    assert torch.allclose(maps, expected, rtol=1e-4, atol=1e-7)
    for p in range(2):
        fast, slow = decode(maps[p], states), decode(expected[p], states)
        clear = clear_argmax(expected[p]).all(dim=-1).numpy()
        assert np.array_equal(fast[0][clear], slow[0][clear]) and np.array_equal(fast[1][clear], slow[1][clear])


def test_same_ensemble_runs_at_twice_the_resolution():
    rng = np.random.default_rng(0)
    population = [Ensemble.random(rng, Architecture(((2, 2), (2, 2)))) for _ in range(2)]
    k = population[0].architecture.kernel_size_at(96)
    states = make_backend("kinematic").random_states(2, rng)
    obs = np.stack([rasterize(states, 96), rasterize(states[::-1], 96)], axis=1)
    maps = cnn_forward(population_kernels(population, size=k), obs)
    assert maps.shape == (2, 2, 2, 96, 96)
    node, target = decode(maps[0], states)
    assert node.shape == (2,) and (np.abs(target) < 1).all()


def test_decode_takes_the_first_maximum_and_snaps_to_the_nearest_node():
    R = 8
    states = np.array([[[-0.875, 0.875], [-0.625, 0.875]]])  # nodes at the centres of cells (0, 0) and (0, 1)
    maps = np.zeros((1, 2, R, R))
    maps[0, 0, 0, 1] = maps[0, 0, 5, 5] = 1.0  # tie: the first in row-major order wins
    maps[0, 1, 3, 4] = 2.0
    node, target = decode(maps, states)
    assert node[0] == 1 and np.allclose(target[0], cell_to_point(3, 4, R))


def test_decode_empty_maps_pick_cell_zero():
    states = np.array([[[-0.95, 0.95], [-0.9, 0.95]], [[0.5, 0.5], [0.6, 0.5]]])
    node, target = decode(np.zeros((2, 2, 48, 48)), states)
    assert list(node) == [0, -1]  # cell (0, 0) is near the first thread only
    assert np.allclose(target, cell_to_point(0, 0, 48))


def test_decode_far_pick_means_no_manipulation():
    maps = np.zeros((1, 2, 48, 48))
    maps[0, 0, 47, 47] = 1
    states = np.array([[[0.0, 0.0], [0.04, 0.0]]])
    assert decode(maps, states)[0][0] == -1


@pytest.mark.parametrize("obs, match", [
    (np.zeros((4, 3, 16, 16), np.uint8), "observations"),
    (np.zeros((4, 2, 16, 15), np.uint8), "observations"),
    (np.zeros((4, 2, 16, 16), np.int32), "bool, uint8 or float"),
    (np.zeros((5, 4, 2, 16, 16), np.uint8), "individuals"),
    (np.full((4, 2, 16, 16), np.nan), "NaN"),
])
def test_bad_observations(obs, match):
    kernels = random_kernels(np.random.default_rng(0), 3, ((2, 2),), 3)
    with pytest.raises(ValueError, match=match):
        cnn_forward(kernels, obs)


@pytest.mark.parametrize("layers, match", [(((2, 4), (3, 2)), "gives 4 maps"), (((1, 2),), "observations must be")])
def test_kernels_that_do_not_chain(layers, match):
    kernels = random_kernels(np.random.default_rng(0), 2, layers, 3)
    with pytest.raises(ValueError, match=match):
        cnn_forward(kernels, np.zeros((1, 2, 8, 8), np.uint8))


def test_bad_kernel_shapes_and_methods():
    with pytest.raises(ValueError, match="odd"):
        cnn_forward([np.zeros((1, 2, 2, 4, 4), np.float32)], np.zeros((1, 2, 8, 8), np.uint8))
    with pytest.raises(ValueError, match="method"):
        cnn_forward([np.zeros((1, 2, 2, 3, 3), np.float32)], np.zeros((1, 2, 8, 8), np.uint8), method="winograd")
    with pytest.raises(ValueError, match="decode|maps"):
        decode(np.zeros((2, 3, 8, 8)), np.zeros((2, 4, 2)))


def test_pick_term_is_the_convolution_of_a_one_hot_map():
    from evolve.policy import pick_term

    rng = np.random.default_rng(5)
    R, k, B = 12, 7, 6
    w = rng.normal(size=(B, k, k)).astype(np.float32)
    rows, cols = rng.integers(0, R, B), rng.integers(0, R, B)
    rows[0], cols[0] = 0, R - 1  # a corner: the kernel reaches past the field
    term = pick_term(w, rows, cols, R)
    for b in range(B):
        x = torch.zeros((1, 1, R, R))
        x[0, 0, rows[b], cols[b]] = 1
        expected = torch.nn.functional.conv2d(x, torch.as_tensor(w[b])[None, None], padding=k // 2)[0, 0]
        assert np.allclose(term[b], expected.numpy(), atol=1e-6)
