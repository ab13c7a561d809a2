"""Threads from specs: mjthread.thread_from (random, a shape at a pose, a state file, a drawing)."""

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mjthread import make_backend, thread_from
from mjthread.files import write_image
from mjthread.geometry import order_free_distance, segment_lengths, turning_angles
from mjthread.render import line_drawing
from mjthread.shapes import SHAPES, named_shape

BACKEND = make_backend("kinematic")


def write_drawing(path, points: np.ndarray, size: int = 480, width: float = 6.0, **colours) -> str:
    """A one-stroke drawing of `points` (m, 2) written as a picture to `path`."""
    write_image(path, line_drawing(points, size, width, **colours))
    return str(path)


def test_random_is_seeded():
    a, b = (thread_from("random", BACKEND, rng=np.random.default_rng(4)) for _ in range(2))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, BACKEND.random_states(1, np.random.default_rng(4))[0])
    assert not np.array_equal(a, thread_from("random", BACKEND, rng=np.random.default_rng(5)))


@settings(max_examples=40, deadline=None)
@given(name=st.sampled_from(SHAPES), x=st.floats(-0.2, 0.2), y=st.floats(-0.2, 0.2), degrees=st.floats(-360, 360))
def test_a_shape_at_a_pose_has_its_centroid_heading_steps_and_bends(name, x, y, degrees):
    state = thread_from(f"shape:{name}@{x},{y},{degrees}", BACKEND)
    np.testing.assert_allclose(state.mean(axis=0), [x, y], atol=1e-9)
    first = state[1] - state[0]
    np.testing.assert_allclose(first / BACKEND.spacing, [np.cos(np.radians(degrees)), np.sin(np.radians(degrees))], atol=1e-9)
    np.testing.assert_allclose(segment_lengths(state), BACKEND.spacing, rtol=1e-9)
    assert turning_angles(state).max() <= BACKEND.angle_limit + 1e-9


def test_a_shape_without_a_pose_is_placed_at_random_and_seeded():
    a = thread_from("shape:u", BACKEND, rng=np.random.default_rng(1))
    np.testing.assert_array_equal(a, thread_from("shape:u", BACKEND, rng=np.random.default_rng(1)))
    u = named_shape("u", 32, BACKEND.spacing, BACKEND.angle_limit, pose=(0, 0, 0))
    centred = lambda s: s - s.mean(axis=0)
    assert np.allclose(np.sort(np.linalg.norm(centred(a), axis=1)), np.sort(np.linalg.norm(centred(u), axis=1)))


@pytest.mark.parametrize("suffix", [".json", ".npy", "-object.json"])
def test_a_state_file_round_trips(tmp_path, suffix):
    state = BACKEND.random_states(1, np.random.default_rng(2))[0]
    path = tmp_path / f"s{suffix}"
    if suffix == ".npy":
        np.save(path, state)
    else:
        path.write_text(json.dumps({"state": state.tolist()} if "object" in suffix else state.tolist()))
    np.testing.assert_array_equal(thread_from(str(path), BACKEND), state)


def test_a_drawing_becomes_a_thread_of_the_backend(tmp_path):
    shape = named_shape("s", 32, BACKEND.spacing, BACKEND.angle_limit, pose=(0.1, 0.0, 70.0))
    state = thread_from(write_drawing(tmp_path / "s.png", shape, size=1200, width=14), BACKEND)
    assert state.shape == (32, 2) and order_free_distance(state, shape) < 0.03
    np.testing.assert_allclose(segment_lengths(state), BACKEND.spacing, rtol=1e-9)


def test_on_the_cable_a_thread_is_settled():
    cable = make_backend("mujoco", n_nodes=12, observation="raster")
    drawn = named_shape("arc", 12, cable.spacing, cable.angle_limit, pose=(0, 0, 0))
    state = thread_from("shape:arc@0,0,0", cable)
    np.testing.assert_array_equal(state, cable.settle(drawn[None])[0])
    assert np.abs(state - drawn).max() < 0.05
    cable.close()


def bad_state(tmp_path, change):
    state = BACKEND.random_states(1, np.random.default_rng(2))[0].tolist()
    path = tmp_path / "bad.json"
    path.write_text(change(state) if callable(change) else change)
    return str(path)


@pytest.mark.parametrize("spec, match", [
    ("", "must be a spec"), ("circle", "not a spec"), ("shape:heart", "unknown shape 'heart'"), ("shape:u@1,2", "x,y,degrees"),
    ("shape:u@a,b,c", "x,y,degrees"), ("shape:u@nan,0,0", "x,y,degrees"), ("shape:line@0.9,0,0", "leaves the field"),
    ("missing.json", "No such file"), ("notes.txt", "not a spec"),
])
def test_bad_specs_name_the_spec(spec, match):
    with pytest.raises(ValueError, match=match) as info:
        thread_from(spec, BACKEND)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("change, match", [
    (lambda s: json.dumps(s[:-1]), r"must be \(32, 2\)"),
    (lambda s: json.dumps([[x, y, 0] for x, y in s]), r"must be \(32, 2\)"),
    (lambda s: json.dumps([[x + 1.5, y] for x, y in s]), "outside the field"),
    (lambda s: json.dumps(s).replace(str(s[3][0]), "NaN", 1), "NaN"),
    (lambda s: json.dumps([[x * 1.2, y * 1.2] for x, y in s]), "one spacing"),
    (lambda s: json.dumps({"nodes": s}), "list of"),
    (lambda s: "[" * 100000 + "]" * 100000, "not a state file"),
    ("{", "not a state file"),
    (lambda s: json.dumps([["a", "b"]] * 32), "list of"),
])
def test_bad_state_files_say_what_is_wrong(tmp_path, change, match):
    with pytest.raises(ValueError, match=match) as info:
        thread_from(bad_state(tmp_path, change), BACKEND)
    assert "\n" not in str(info.value) and "bad.json" in str(info.value)
