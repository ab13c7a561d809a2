import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mjthread import distance, task_score
from mjthread.geometry import cell_size, cell_to_point, point_to_cell, segment_lengths, turning_angles

coords = st.floats(-1.0, 1.0, allow_nan=False)


@given(st.integers(1, 200), st.integers(0, 10_000))
def test_cell_centres_map_back_to_their_cell(resolution, seed):
    rng = np.random.default_rng(seed)
    row, col = rng.integers(0, resolution, size=(2, 50))
    back = point_to_cell(cell_to_point(row, col, resolution), resolution)
    assert np.array_equal(back[0], row) and np.array_equal(back[1], col)


@given(coords, coords, st.sampled_from([16, 48, 96]))
def test_point_lies_inside_its_cell(x, y, resolution):
    row, col = point_to_cell(np.array([x, y]), resolution)
    centre = cell_to_point(row, col, resolution)
    half = cell_size(resolution) / 2
    assert abs(centre[0] - x) <= half + 1e-12 and abs(centre[1] - y) <= half + 1e-12


def test_grid_convention_top_left_is_row0_col0():
    assert point_to_cell(np.array([-1.0, 1.0]), 48) == (0, 0)
    assert point_to_cell(np.array([1.0, -1.0]), 48) == (47, 47)
    assert point_to_cell(np.array([0.99, 0.99]), 48) == (0, 47)  # +y up: top row, right column


def test_distance_is_mean_node_distance_batched():
    a = np.zeros((3, 4, 2))
    b = a.copy()
    b[1, :, 0] = 1.0
    b[2, 0, :] = [3.0, 4.0]
    assert np.allclose(distance(a, b), [0.0, 1.0, 5.0 / 4])
    assert distance(a[0], b[1]).shape == ()


def test_distance_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="distance"):
        distance(np.zeros((4, 2)), np.zeros((5, 2)))


def test_task_score_zero_when_solved_one_when_unchanged():
    rng = np.random.default_rng(0)
    start, goal = rng.uniform(-1, 1, (2, 5, 8, 2))
    assert np.allclose(task_score(goal, start, goal), 0)
    assert np.allclose(task_score(start, start, goal), 1)


def test_turning_angles_of_known_shapes():
    straight = np.stack([np.linspace(0, 1, 5), np.zeros(5)], 1)
    assert np.allclose(turning_angles(straight), 0)
    corner = np.array([[0, 0], [1, 0], [1, 1]], float)
    assert np.allclose(turning_angles(corner), np.pi / 2)
    assert np.allclose(segment_lengths(corner), 1)
    collapsed = np.array([[0, 0], [0, 0], [1, 1]], float)
    assert turning_angles(collapsed)[0] == 0.0
