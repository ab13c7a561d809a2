import kinematic_reference
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjthread import make_backend
from mjthread.geometry import segment_lengths, turning_angles

TOL = 1e-6
border = st.sampled_from([-1.0, 1.0, -1.3, 1.3])
coordinate = st.one_of(st.floats(-1.2, 1.2, allow_nan=False), border)
configs = st.sampled_from([{}, {"n_nodes": 8}, {"n_nodes": 12, "max_angle": 45.0}, {"n_nodes": 20, "spacing": 0.06, "substep": 1.0},
                           {"n_nodes": 16, "extensible": True}, {"n_nodes": 12, "max_angle": 60.0, "extensible": True},
                           {"n_nodes": 32, "max_angle": 179.0, "substep": 100.0}])  # the fitted model of the cable


@st.composite
def manipulations(draw, batch=6):
    options = draw(configs)
    backend = make_backend("kinematic", **options)
    states = backend.random_states(batch, np.random.default_rng(draw(st.integers(0, 2**32 - 1))))
    node = np.array(draw(st.lists(st.integers(-1, backend.n_nodes - 1), min_size=batch, max_size=batch)))
    target = np.array(draw(st.lists(st.tuples(coordinate, coordinate), min_size=batch, max_size=batch)))
    return backend, states, node, target


def assert_valid_threads(backend, states):
    assert np.isfinite(states).all()
    assert (np.abs(states) <= 1.0).all()
    assert (segment_lengths(states) <= backend.spacing * (1 + TOL)).all()
    assert (turning_angles(states) <= np.radians(backend.config.max_angle) + TOL).all()


@given(manipulations())
def test_manipulation_keeps_every_constraint(case):
    backend, states, node, target = case
    result = backend.apply(states, node, target)
    assert_valid_threads(backend, result)
    moved = node >= 0
    rows = np.flatnonzero(moved)
    assert np.allclose(result[rows, node[moved]], np.clip(target[moved], -1, 1), atol=1e-12)
    assert np.array_equal(result[~moved], states[~moved])


@given(manipulations(batch=4))
def test_vectorised_backend_agrees_with_scalar_reference(case):
    backend, states, node, target = case
    expected = kinematic_reference.manipulate(backend.config, states, node, np.clip(target, -1, 1))
    assert np.allclose(backend.apply(states, node, target), expected, atol=1e-9, rtol=0)


@settings(max_examples=12)
@given(manipulations(batch=8), st.permutations(range(8)))
def test_result_of_each_state_does_not_depend_on_the_batch(case, order):
    backend, states, node, target = case
    together = backend.apply(states, node, target)
    order = np.array(order)
    shuffled = backend.apply(states[order], node[order], target[order])
    halves = [backend.apply(states[h], node[h], target[h]) for h in (order[:3], order[3:])]
    assert np.array_equal(together[order], shuffled)
    assert np.array_equal(together[order], np.concatenate(halves))


@given(st.integers(0, 2**32 - 1), configs)
def test_random_states_are_valid_full_length_and_seeded(seed, options):
    backend = make_backend("kinematic", **options)
    states = backend.random_states(16, np.random.default_rng(seed))
    assert states.shape == (16, backend.n_nodes, 2)
    assert_valid_threads(backend, states)
    assert np.allclose(segment_lengths(states), backend.spacing)
    assert np.array_equal(states, backend.random_states(16, np.random.default_rng(seed)))


def test_drag_is_inextensible_away_from_the_edge():
    backend = make_backend("kinematic")
    straight = np.stack([np.linspace(-0.6, 0.6, 32) * 31 * backend.spacing / 1.2, np.zeros(32)], 1)[None]
    for node, target in [(0, (-0.7, 0.3)), (31, (0.2, -0.5)), (16, (0.0, 0.4)), (5, (-0.2, 0.1))]:
        result = backend.apply(straight, np.array([node]), np.array([target], float))
        assert np.allclose(segment_lengths(result), backend.spacing)


def test_pulling_an_end_drags_the_thread_along():
    backend = make_backend("kinematic")
    straight = np.stack([np.linspace(0, 31 * backend.spacing, 32) - 0.6, np.zeros(32)], 1)[None]
    result = backend.apply(straight, np.array([0]), np.array([[-0.9, 0.0]]))
    assert np.allclose(result[0, :, 1], 0.0, atol=1e-12)
    assert np.allclose(result[0, :, 0], straight[0, :, 0] - 0.3)


def test_drag_frames_end_in_the_result_and_keep_the_constraints():
    backend = make_backend("kinematic", n_nodes=10)
    rng = np.random.default_rng(3)
    states = backend.random_states(3, rng)
    node, target = np.array([0, 4, 9]), rng.uniform(-1, 1, (3, 2))
    frames = backend.drag_frames(states, node, target)
    assert np.array_equal(frames[-1], backend.apply(states, node, target))
    for frame in frames:
        assert_valid_threads(backend, frame)


def test_unknown_backend_lists_the_valid_ones():
    with pytest.raises(ValueError, match="kinematic"):
        make_backend("rope")


@pytest.mark.parametrize("options", [{"n_nodes": 1}, {"max_angle": 0.0}, {"spacing": -1.0}, {"substep": 101.0}, {"colour": 1}])
def test_bad_options_are_rejected(options):
    with pytest.raises(ValueError):
        make_backend("kinematic", **options)


def test_extensible_thread_only_ever_shortens_and_pushing_crumples_it():
    rng = np.random.default_rng(5)
    exact, loose = make_backend("kinematic", n_nodes=16), make_backend("kinematic", n_nodes=16, extensible=True)
    states = exact.random_states(64, rng)
    node, target = rng.integers(0, 16, 64), rng.uniform(-0.9, 0.9, (64, 2))
    a, b = exact.apply(states, node, target), loose.apply(states, node, target)
    inside = (np.abs(a) < 0.99).all(axis=(1, 2))
    assert np.allclose(segment_lengths(a[inside]), exact.spacing)  # away from the wall: exactly the spacing
    lengths = segment_lengths(b)
    assert (lengths <= loose.spacing * (1 + 1e-9)).all() and lengths.sum(axis=1).mean() < 0.95 * 15 * loose.spacing
    pulled = loose.apply(states[:1], np.array([0]), states[:1, 0] + (states[:1, 0] - states[:1, 1]) * 3)
    assert np.allclose(segment_lengths(pulled), loose.spacing)  # pulling an end away straightens, never stretches
