"""One contract, every backend: what `mjthread.Backend` promises, checked on each registered one."""

import numpy as np
import pytest

from mjthread import BACKENDS, Backend, make_backend
from mjthread.geometry import segment_lengths

N = 10
OPTIONS = {"kinematic": {"n_nodes": N}, "mujoco": {"n_nodes": N, "observation": "raster"}}
PLACEMENT = {"kinematic": 1e-12, "mujoco": 0.03}
"""How close each backend puts the grasped node to its target."""


@pytest.fixture(scope="module", params=sorted(BACKENDS))
def backend(request):
    made = make_backend(request.param, **OPTIONS[request.param])
    yield made
    made.close()


def test_every_backend_is_a_backend_with_the_advertised_name(backend):
    assert isinstance(backend, Backend) and BACKENDS[backend.name]
    assert backend.n_nodes == N and backend.spacing > 0 and backend.failures == 0


def test_random_states_are_seeded_inside_the_field_and_full_length(backend):
    a = backend.random_states(5, np.random.default_rng(3))
    b = backend.random_states(5, np.random.default_rng(3))
    assert a.shape == (5, N, 2) and np.array_equal(a, b)
    assert (np.abs(a) <= 1).all()
    assert np.allclose(segment_lengths(a), backend.spacing, rtol=0.02)


def test_shape_states_are_seeded_holdable_goals(backend):
    a = backend.shape_states(6, np.random.default_rng(4))
    b = backend.shape_states(6, np.random.default_rng(4))
    assert a.shape == (6, N, 2) and np.array_equal(a, b) and (np.abs(a) <= 1).all()
    assert np.allclose(segment_lengths(a), backend.spacing, rtol=0.02)


def test_apply_moves_the_node_leaves_no_ops_alone_and_keeps_its_inputs(backend):
    rng = np.random.default_rng(1)
    states = backend.random_states(4, rng)
    node = np.array([0, -1, N - 1, 4])
    target = np.array([[0.2, 0.1], [0.0, 0.0], [-0.3, 0.4], [1.5, -2.0]])  # the last one is clipped into the field
    copies = states.copy(), node.copy(), target.copy()
    result = backend.apply(states, node, target)
    assert all(np.array_equal(a, b) for a, b in zip(copies, (states, node, target)))
    assert result.shape == states.shape and (np.abs(result) <= 1).all()
    assert np.array_equal(result[1], states[1])
    moved = np.flatnonzero(node >= 0)
    gap = np.linalg.norm(result[moved, node[moved]] - np.clip(target[moved], -1, 1), axis=1)
    assert gap.max() <= PLACEMENT[backend.name]
    assert (segment_lengths(result) <= backend.spacing * 1.02).all()


def test_observe_is_a_binary_image_of_the_thread(backend):
    states = backend.random_states(3, np.random.default_rng(2))
    for resolution in (24, 48):
        view = backend.observe(states, resolution)
        assert view.shape == (3, resolution, resolution) and view.dtype == np.uint8
        assert set(np.unique(view)) <= {0, 1} and (view.sum(axis=(1, 2)) >= 2).all()


def test_pictures_for_people(backend):
    states = backend.random_states(2, np.random.default_rng(4))
    images = backend.render(states, size=32)
    assert images.shape == (2, 32, 32, 3) and images.dtype == np.uint8 and images.std() > 0
    frames = backend.manipulation_images(states[0], 3, np.array([0.1, 0.2]), count=5, size=32)
    assert frames.shape == (5, 32, 32, 3)
    assert not np.array_equal(frames[0], frames[-1])  # the thread moved
    still = backend.manipulation_images(states[0], -1, np.array([0.1, 0.2]), count=3, size=32)
    assert all(np.array_equal(still[0], f) for f in still)
    backend.close()
    backend.close()  # idempotent, and the backend stays usable
    assert backend.render(states[:1], size=16).shape == (1, 16, 16, 3)


@pytest.mark.parametrize(
    "states, node, target, match",
    [
        (np.zeros((2, N, 3)), [0, 0], np.zeros((2, 2)), "states"),
        (np.full((2, N, 2), np.nan), [0, 0], np.zeros((2, 2)), "states"),
        (np.full((2, N, 2), 1.5), [0, 0], np.zeros((2, 2)), "states"),
        (np.zeros((2, N - 1, 2)), [0, 0], np.zeros((2, 2)), "states"),
        (np.zeros((2, N, 2)), [0, N], np.zeros((2, 2)), "node"),
        (np.zeros((2, N, 2)), [0, -2], np.zeros((2, 2)), "node"),
        (np.zeros((2, N, 2)), [0.5, 1.0], np.zeros((2, 2)), "node"),
        (np.zeros((2, N, 2)), [0], np.zeros((2, 2)), "node"),
        (np.zeros((2, N, 2)), [0, 0], np.zeros((2, 3)), "target"),
        (np.zeros((2, N, 2)), [0, 0], np.full((2, 2), np.nan), "target"),
    ],
)
def test_bad_input_names_the_argument(backend, states, node, target, match):
    with pytest.raises(ValueError, match=match):
        backend.apply(states, np.asarray(node), target)
