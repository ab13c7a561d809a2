"""lab.traced_rules: the walk orders a raster's thread cells as the nodes lie along the thread."""

import numpy as np

from lab.traced_rules import R, Trace, ends_match
from mjthread import make_backend


def test_a_straight_thread_is_traced_node_by_node_from_one_end():
    xs = np.linspace(-0.6, 0.6, 32)
    state = np.stack([xs, np.full(32, 0.01)], axis=1)
    trace = Trace(make_backend("kinematic").observe(state[None], R)[0] > 0)
    fractions = np.array([trace.at(p) for p in state])
    assert np.all(np.diff(fractions) >= 0) or np.all(np.diff(fractions) <= 0)  # two nodes may share a cell
    assert {fractions[0], fractions[-1]} == {0.0, 1.0}


def test_random_threads_are_traced_within_a_node_or_so_and_match_themselves_end_to_end():
    backend = make_backend("kinematic")
    states = backend.random_states(40, np.random.default_rng(3))
    n = states.shape[1]
    errors = []
    for state, raster in zip(states, backend.observe(states, R) > 0):
        trace = Trace(raster)
        got = np.array([trace.at(p) for p in state])
        true = np.arange(n) / (n - 1)
        errors.append(min(np.abs(got - true).mean(), np.abs(got - (1 - true)).mean()))
        assert ends_match(trace, trace)
        assert np.isclose(trace.line(n)[0], state[[0, -1]], atol=2 * 2 / R).all(axis=1).any()
    assert np.median(errors) < 1.0 / (n - 1)
