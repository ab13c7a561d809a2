import numpy as np

from evolve.baselines import DESCRIPTIONS, baselines, heuristic, heuristic_action
from mjthread import make_backend, make_tasks
from mjthread.geometry import cell_to_point, snap_pick


def test_heuristic_picks_the_thread_cell_farthest_from_the_goal_and_places_on_the_goal_cell_farthest_from_the_thread():
    current = np.zeros((1, 8, 8), np.uint8)
    goal = np.zeros((1, 8, 8), np.uint8)
    current[0, 2, 1:6] = 1  # a horizontal thread in row 2, columns 1..5
    goal[0, 2, 4:6] = 1  # the goal shares columns 4..5 of it ...
    goal[0, 3:7, 5] = 1  # ... and hangs down column 5 to row 6
    pick, place = heuristic_action(current, goal)
    assert divmod(int(pick[0]), 8) == (2, 1)  # the left end: farthest from every goal cell
    assert divmod(int(place[0]), 8) == (6, 5)  # the bottom of the hanging part: farthest from the thread


def test_heuristic_ties_take_the_first_cell_and_empty_rasters_do_nothing():
    current = np.zeros((2, 6, 6), np.uint8)
    goal = np.zeros((2, 6, 6), np.uint8)
    current[0, 0, 0] = current[0, 0, 5] = 1  # 5 and 7.07 cells from the goal cell (5, 0)
    goal[0, 5, 0] = 1
    pick, place = heuristic_action(current, goal)
    assert divmod(int(pick[0]), 6) == (0, 5) and divmod(int(place[0]), 6) == (5, 0)
    symmetric = np.zeros((1, 6, 6), np.uint8)
    symmetric[0, 0, 0] = symmetric[0, 0, 2] = 1
    target = np.zeros((1, 6, 6), np.uint8)
    target[0, 0, 1] = 1
    assert heuristic_action(symmetric, target)[0][0] == 0  # equally far: the first in row-major order
    assert heuristic_action(current, goal)[0][1] == -1 and heuristic_action(current, goal)[1][1] == -1  # row 1 is empty


def test_heuristic_plays_through_the_backend_and_beats_random():
    backend = make_backend("kinematic", n_nodes=16)
    tasks = make_tasks(backend, 64, moves=1, rng=np.random.default_rng(0))
    scores = heuristic(backend, tasks)
    every = baselines(backend, tasks, seed=0)
    assert set(every) == set(DESCRIPTIONS) and np.array_equal(every["heuristic"], scores)
    assert scores.mean() < every["random"].mean() and every["oracle"].max() < 1e-9
    assert every["oracle_cells"].mean() < scores.mean()


def test_heuristic_moves_the_picked_node_to_the_place_cell():
    backend = make_backend("kinematic", n_nodes=12)
    tasks = make_tasks(backend, 8, moves=1, rng=np.random.default_rng(1))
    pick, place = heuristic_action(backend.observe(tasks.start), backend.observe(tasks.goal))
    ok = pick >= 0
    assert ok.all()
    score = heuristic(backend, tasks)
    centres = cell_to_point(place // 48, place % 48)
    node = snap_pick(tasks.start, cell_to_point(pick // 48, pick % 48))
    after = backend.apply(tasks.start, node, centres)
    assert np.allclose(score, np.linalg.norm(after - tasks.goal, axis=-1).mean(-1) / tasks.initial_distance)
