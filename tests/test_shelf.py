"""The shelf of trained policies: policy files, `--policy`, `evolve policies | verify | shelve | compare`."""

import json

import numpy as np
import pytest

from evolve import shelf
from evolve.cli import main
from evolve.config import TrainConfig
from evolve.run import Run
from conftest import TINY

REPO = shelf.HERE.parent.parent


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny finished run and its policy file on a personal shelf folder."""
    root = tmp_path_factory.mktemp("shelf")
    run = Run.create(root / "run", TrainConfig.from_dict(TINY))
    run.train(out=None)
    folder = root / "mine"
    folder.mkdir()
    results = root / "tiny-s0.json"
    results.write_text("{}")
    assert main(["shelve", str(run.folder), "--name", "tiny-s0", "--out", str(folder), "--results", str(results)]) == 0
    return run, folder / "tiny-s0.json"


@pytest.fixture
def personal(trained, monkeypatch):
    monkeypatch.setenv("EVOLVE_SHELF", str(trained[1].parent))
    return trained


def test_policy_file_round_trips(trained):
    run, path = trained
    policy = shelf.read(path)
    again = shelf.Policy.from_dict(json.loads(json.dumps(policy.to_dict())), "copy")
    assert again == policy and again.to_dict() == json.loads(path.read_text())
    assert policy.ensemble == run.best() and policy.config == run.config
    final = run.final()
    assert policy.evaluation["policy"] == final["policy"] and policy.evaluation["heuristic"] == final["heuristic"]
    assert policy.evaluation["tasks"] == 8 and policy.evaluation["seed"] == run.config.seed
    assert policy.provenance["results"].endswith("tiny-s0.json") and len(policy.provenance["curve"]["best"]) == 2
    assert policy.scores["policy"] == [round(v, 6) for v in final["scores"]["policy"]]


def test_evaluate_by_policy_equals_evaluate_by_run(trained, capsys):
    run, path = trained
    outputs = []
    for source in ([str(run.folder)], ["--policy", str(path)]):
        assert main(["evaluate", *source, "--tasks", "6", "--seed", "3", "--json"]) == 0
        result = json.loads(capsys.readouterr().out)
        result.pop("seconds")
        outputs.append(result)
    assert outputs[0] == outputs[1]


def test_default_evaluation_reproduces_the_recorded_one(trained):
    run, path = trained
    measured = shelf.read(path).evaluate()
    assert measured["scores"]["policy"] == run.final()["scores"]["policy"]


def test_policies_lists_the_personal_shelf(personal, capsys):
    assert main(["policies", "--json"]) == 0
    entries = {e["name"]: e for e in json.loads(capsys.readouterr().out)}
    entry = entries["tiny-s0"]
    assert {"name", "backend", "moves", "tasks", "seed", "mean", "heuristic"} <= set(entry)
    assert (entry["backend"], entry["moves"], entry["tasks"], entry["seed"]) == ("kinematic", 1, 8, 0)
    assert main(["policies"]) == 0
    assert "tiny-s0" in capsys.readouterr().out


def test_verify_passes_and_fails(personal, tmp_path, monkeypatch, capsys):
    _, path = personal
    assert main(["verify", "tiny-s0"]) == 0
    assert "within 0.01" in capsys.readouterr().out
    assert main(["verify", "tiny-s0", "--seed", "5", "--tolerance", "100"]) == 0
    assert "tiny: 1 seeds pooled" in capsys.readouterr().out
    data = json.loads(path.read_text())
    data["evaluation"]["policy"]["mean"] += 0.5
    (tmp_path / "tiny-s0.json").write_text(json.dumps(data))
    assert main(["verify", str(tmp_path / "tiny-s0.json")]) == 1
    assert "tiny-s0" in capsys.readouterr().err


def test_compare_puts_the_shelf_policy_beside_the_run(personal, tmp_path, capsys):
    run, _ = personal
    assert main(["compare", str(run.folder), "--policy", "tiny-s0", "--video", str(tmp_path / "shelf.gif")]) == 0
    out = capsys.readouterr().out
    line = next(text for text in out.splitlines() if "shelf policy" in text)
    mean = np.mean(run.final()["scores"]["policy"])  # the same policy on the same tasks
    assert "tiny-s0" in line and f"{mean:.3f}" in line
    assert (tmp_path / "shelf.gif").stat().st_size > 0


def test_best_chooses_the_lowest_recorded_mean(personal, tmp_path, monkeypatch):
    _, path = personal
    data = json.loads(path.read_text())
    data["name"], data["evaluation"]["policy"]["mean"] = "tiny-better", -1.0
    (path.parent / "tiny-better.json").write_text(json.dumps(data))
    try:
        assert shelf.best("kinematic", 1).name == "tiny-better"
        assert shelf.best("kinematic", 7) is None
    finally:
        (path.parent / "tiny-better.json").unlink()


def test_every_shipped_policy_loads_and_paints():
    names = shelf.files()
    shipped = sorted(shelf.HERE.glob("*.json"))
    for path in shipped:
        policy = shelf.read(path)
        assert policy.name == path.stem
        e = policy.evaluation
        assert {"backend", "moves", "tasks", "seed", "policy", "heuristic"} <= set(e)
        assert len(policy.scores["policy"]) == e["tasks"] and np.isclose(np.mean(policy.scores["policy"]), e["policy"]["mean"], atol=1e-5)
        assert (REPO / policy.provenance["results"]).is_file()
        curve = e["policy"].get("per_action")
        if curve:  # a closed-loop policy: its stop rule keeps each action from raising the mean by more than 0.01
            assert len(curve) == e["actions"] and all(b <= a + 0.01 for a, b in zip(curve, curve[1:])), policy.name
        kernels = policy.ensemble.kernels(5)
        assert [k.shape[:2] for k in kernels] == [(o, i) for i, o in policy.config.layers]
        assert all(np.isfinite(k).all() for k in kernels)
    assert set(p.stem for p in shipped) <= set(names)


def _error(argv, capsys):
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    return err


def test_bad_names_and_files_give_one_line(personal, tmp_path, capsys):
    _, path = personal
    assert "did you mean tiny-s0" in _error(["evaluate", "--policy", "tiny-s1"], capsys)
    assert "policies" in _error(["evaluate", "--policy", "nothing-like-it"], capsys)
    (tmp_path / "cut.json").write_text(path.read_text()[:100])
    assert "corrupt" in _error(["evaluate", "--policy", str(tmp_path / "cut.json")], capsys)
    (tmp_path / "other.json").write_text(json.dumps({"format": "evolve.ensemble/1"}))
    assert "not a policy file" in _error(["video", "--policy", str(tmp_path / "other.json"), "--out", str(tmp_path / "v.gif")], capsys)
    data = json.loads(path.read_text())
    data["config"]["kernel_size"] = 7
    (tmp_path / "net.json").write_text(json.dumps(data))
    assert "kernel" in _error(["figures", "--policy", str(tmp_path / "net.json"), "--out", str(tmp_path / "f")], capsys)
    assert "No such file" in _error(["evaluate", "--policy", str(tmp_path / "gone.json")], capsys)
    assert "one of the two" in _error(["evaluate", str(path.parent), "--policy", "tiny-s0"], capsys)
    assert "one of the two" in _error(["evaluate"], capsys)
    assert not (tmp_path / "f").exists() and not (tmp_path / "v.gif").exists()


def test_shelve_refuses_an_unfinished_run(tmp_path, capsys):
    run = Run.create(tmp_path / "run", TrainConfig.from_dict(TINY))
    assert "train it first" in _error(["shelve", str(run.folder), "--out", str(tmp_path)], capsys)
    run.train(out=None)
    (run.folder / "final.json").unlink()
    assert "not finished" in _error(["shelve", str(run.folder), "--out", str(tmp_path)], capsys)
    assert "--out" in _error(["shelve", str(run.folder)], capsys)
    assert not list(tmp_path.glob("*.json"))
