"""lab.orientation: the plan search in both node orders, against a slow reference."""

import itertools
import json

import numpy as np

from lab.cli import status
from lab.orientation import best_plan, main, reversed_is_better
from mjthread import make_backend, make_tasks
from mjthread.geometry import distance


def slow_best_plan(model, line, goal, depth):
    """Every plan of up to `depth` node-onto-its-goal-node moves, one task at a time."""
    values = []
    for row in range(len(line)):
        one, best = lambda s, k: model.apply(s[None], np.array([k]), goal[row, k][None])[0], distance(line[row], goal[row])
        for plan in itertools.chain(*(itertools.product(range(line.shape[1]), repeat=d) for d in range(1, depth + 1))):
            state = line[row]
            for k in plan:
                state = one(state, k)
            best = min(best, distance(state, goal[row]))
        values.append(best)
    return np.array(values)


def test_the_plan_search_matches_the_slow_reference_and_never_plans_worse_than_staying():
    backend = make_backend("kinematic", n_nodes=5)
    rng = np.random.default_rng(3)
    lines, goals = backend.random_states(4, rng), backend.random_states(4, rng)
    for depth in (1, 2):
        value, first = best_plan(backend, lines, goals, depth)
        np.testing.assert_allclose(value, slow_best_plan(backend, lines, goals, depth))
        assert (value <= distance(lines, goals) + 1e-12).all() and ((first == -1) == (value == distance(lines, goals))).all()


def test_a_goal_one_move_away_is_found_in_its_own_order_and_a_solved_state_stays():
    backend = make_backend("kinematic", n_nodes=8)
    tasks = make_tasks(backend, 6, moves=1, rng=np.random.default_rng(4))
    value, first = best_plan(backend, tasks.start, tasks.goal, 1)
    np.testing.assert_allclose(value, 0.0, atol=1e-12)
    assert not reversed_is_better(backend, tasks.start, tasks.goal, 1).any()
    assert (best_plan(backend, tasks.goal, tasks.goal, 2)[1] == -1).all()


def test_a_tiny_study_writes_every_entry_and_bad_options_give_one_line(tmp_path, capsys):
    out = tmp_path / "o.json"
    assert main(["--tasks", "2", "--seeds", "0", "--nodes", "8", "--out", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [r["moves"] for r in rows] == [1, 2] and rows[0]["identified"] == 1.0
    for row in rows:
        assert 0.0 <= row["guessed"] <= row["price"]
        assert all(len(row[k]["per_action"]) == row["actions"] for k in ("search", "search, order kept", "search, order given"))
    assert status(lambda: main(["--tasks", "0", "--out", str(tmp_path / "q.json")]), "o") == 2
    assert status(lambda: main(["--seeds", "x", "--out", str(tmp_path / "q.json")]), "o") == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "--tasks" in err[0] and "--seeds" in err[1]
    assert not (tmp_path / "q.json").exists()
