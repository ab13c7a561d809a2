"""lab.traced_planner: the model-based planner on traced lines."""

import json

import numpy as np

from lab.cli import status
from lab.traced_planner import main, nearness, planner_move
from mjthread import make_backend


def test_the_planner_stays_put_on_a_solved_state_and_otherwise_predicts_no_worse_than_staying():
    backend = make_backend("kinematic")
    lines = backend.random_states(6, np.random.default_rng(5))
    node, _, predicted = planner_move(backend, lines, lines)
    assert (node == -1).all() and np.allclose(predicted, 0.0)
    goals = backend.random_states(6, np.random.default_rng(6))
    node, target, predicted = planner_move(backend, lines, goals)
    assert (predicted <= nearness(lines, goals) + 1e-12).all()
    moved = node >= 0
    after = backend.apply(lines[moved], node[moved], target[moved])
    np.testing.assert_allclose(nearness(after, goals[moved]), predicted[moved])


def test_a_tiny_study_writes_every_entry_and_bad_options_give_one_line(tmp_path, capsys):
    out = tmp_path / "p.json"
    assert main(["--tasks", "4", "--seeds", "0", "--actions", "2", "--out", str(out)]) == 0
    seed = json.loads(out.read_text())["seeds"][0]
    assert set(seed) == {"seed", "planner", "heuristic", "greedy_oracle", "largest shift checked k=1", "largest shift checked k=4"}
    assert all(len(seed[k]["per_action"]) == 2 for k in ("planner", "heuristic", "greedy_oracle"))
    assert status(lambda: main(["--tasks", "0", "--out", str(tmp_path / "q.json")]), "p") == 2
    assert status(lambda: main(["--policies", "nope", "--out", str(tmp_path / "q.json")]), "p") == 2
    assert status(lambda: main(["--tasks", "2", "--out", ""]), "p") == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3 and "--tasks" in err[0] and "nope" in err[1] and "--out" in err[2]
    assert not (tmp_path / "q.json").exists()
