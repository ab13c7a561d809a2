"""lab.inverse: the nearest two-move plans, against sequential moves and goals of known plans."""

import json

import numpy as np

from lab.cli import status
from lab.inverse import main, nearest_plan, searched_plans, traced, two_moves
from lab.orientation import move_distances
from mjthread import make_backend, make_tasks
from mjthread.geometry import distance


def test_two_moves_are_the_moves_one_after_the_other_and_the_search_keeps_what_it_reports():
    backend = make_backend("kinematic", n_nodes=6)
    tasks = make_tasks(backend, 5, moves=2, rng=np.random.default_rng(1))
    k, j = tasks.nodes[:, 0], tasks.nodes[:, 1]
    both = two_moves(backend, tasks.start, k, tasks.targets[:, 0], j, tasks.goal)
    for row in range(5):
        state = tasks.start[row][None]
        for step in range(2):
            state = backend.apply(state, tasks.nodes[row, step][None], tasks.targets[row, step][None])
        np.testing.assert_allclose(both[row], state[0])
    np.testing.assert_allclose(both, tasks.goal)
    value, target = searched_plans(backend, tasks.start, tasks.goal, k, j)
    from_goal_node = distance(two_moves(backend, tasks.start, k, tasks.goal[np.arange(5), k], j, tasks.goal), tasks.goal)
    assert (value <= from_goal_node).all()
    np.testing.assert_allclose(distance(two_moves(backend, tasks.start, k, target, j, tasks.goal), tasks.goal), value)


def test_the_nearest_plan_never_loses_to_the_node_onto_node_pairs_and_reaches_a_one_move_goal():
    backend = make_backend("kinematic", n_nodes=5)
    tasks = make_tasks(backend, 4, moves=1, rng=np.random.default_rng(2))
    value, end = nearest_plan(backend, tasks.start, tasks.goal, candidates=25)
    np.testing.assert_allclose(value, distance(end, tasks.goal))
    assert (value <= move_distances(backend, tasks.start, tasks.goal, 2)[1].reshape(4, -1).min(axis=1) + 1e-12).all()
    np.testing.assert_allclose(value, 0.0, atol=1e-12)


def test_traced_lines_follow_their_states_node_order():
    backend = make_backend("kinematic", n_nodes=32)
    states = backend.random_states(6, np.random.default_rng(3))
    lines = traced(backend, states)
    assert lines.shape == states.shape
    assert (distance(lines, states) <= distance(lines, states[:, ::-1])).all()
    assert distance(lines, states).max() < 0.1


def test_a_tiny_study_writes_every_entry_and_bad_options_give_one_line(tmp_path, capsys):
    out = tmp_path / "i.json"
    assert main(["--tasks", "2", "--seeds", "0", "--nodes", "6", "--candidates", "4", "--out", str(out)]) == 0
    row = json.loads(out.read_text())["rows"][0]
    for kind in ("nodes", "start traced", "goal traced", "both traced"):
        assert 0.0 <= row[kind]["identified"] <= 1.0 and row[kind]["ordered"] >= 0.0
    assert 0.0 <= row["twins"] <= 1.0 and row["differing"] >= 0.0
    assert status(lambda: main(["--candidates", "0", "--out", str(tmp_path / "q.json")]), "i") == 2
    assert len(capsys.readouterr().err.splitlines()) == 1 and not (tmp_path / "q.json").exists()
