import json
import shutil

import numpy as np
import pytest

from evolve.cli import main
from evolve.config import ConfigError, TrainConfig
from evolve.evaluate import Evaluator
from evolve.run import Run, RunError

TINY = dict(backend="kinematic", population=4, generations=2, tasks=3, eval_tasks=8, layers=[[2, 2], [2, 2]], kernel_size=5,
            backend_options={"n_nodes": 10})


def tiny(**changes):
    return TrainConfig.from_dict({**TINY, **changes})


def read(folder):
    return {name: (folder / name).read_bytes() for name in ("checkpoint.json", "best.json", "best_kernels.npz", "log.jsonl")}


def assert_same_run(a, b):
    fa, fb = read(a.folder), read(b.folder)
    assert json.loads(fa["checkpoint.json"])["population"] == json.loads(fb["checkpoint.json"])["population"]
    assert fa["best.json"] == fb["best.json"] and fa["best_kernels.npz"] == fb["best_kernels.npz"]
    strip = lambda log: [{k: v for k, v in json.loads(line).items() if k not in ("seconds", "timings")} for line in log.splitlines()]
    assert strip(fa["log.jsonl"]) == strip(fb["log.jsonl"])
    final = [json.loads((r.folder / "final.json").read_text()) for r in (a, b)]
    assert final[0]["policy"] == final[1]["policy"] and final[0]["random"] == final[1]["random"]


@pytest.mark.parametrize("kill_during", [2, 3])
def test_killed_and_resumed_run_ends_bit_identical(tmp_path, monkeypatch, kill_during):
    straight = Run.create(tmp_path / "straight", tiny(generations=4))
    straight.train(out=None)
    killed = Run.create(tmp_path / "killed", tiny(generations=4))
    calls = {"n": 0}
    original = Evaluator.rollout

    def dying(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == kill_during:  # a kill in the middle of this generation
            raise KeyboardInterrupt
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Evaluator, "rollout", dying)
    with pytest.raises(KeyboardInterrupt):
        killed.train(out=None)
    assert killed.checkpoint()["generation"] == kill_during - 1  # only the generation in progress is lost
    monkeypatch.setattr(Evaluator, "rollout", original)
    assert main(["train", "--out", str(killed.folder), "--resume", "--quiet"]) == 0
    assert_same_run(straight, killed)


def test_extending_a_finished_run_equals_running_longer(tmp_path):
    longer = Run.create(tmp_path / "longer", tiny(generations=3))
    longer.train(out=None)
    short = Run.create(tmp_path / "short", tiny(generations=2))
    short.train(out=None)
    assert main(["train", "--out", str(short.folder), "--resume", "--generations", "3", "--quiet"]) == 0
    assert_same_run(longer, Run.open(short.folder))


def test_run_folder_holds_no_pickles(tmp_path):
    run = Run.create(tmp_path / "run", tiny())
    run.train(out=None)
    for path in run.folder.iterdir():
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                assert all(data[k].dtype != object for k in data.files)
        else:
            json.loads(path.read_text()) if path.suffix == ".json" else [json.loads(line) for line in path.read_text().splitlines()]
    final = json.loads((run.folder / "final.json").read_text())
    assert set(final) >= {"policy", "random", "oracle", "oracle_cells"} and final["tasks"] == 8


def test_quick_preset_end_to_end_through_the_cli(tmp_path, capsys):
    out = tmp_path / "quick"
    assert main(["train", "--preset", "quick", "--backend", "kinematic", "--generations", "2", "--population", "4",
                 "--tasks", "4", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "gen    2/2" in err and "policy" in err
    assert main(["evaluate", str(out), "--tasks", "8", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["tasks"] == 8 and 0 <= result["policy"]["mean"] < 10


@pytest.mark.parametrize("argv, match", [
    (["train", "--preset", "nope"], "unknown preset"),
    (["train", "--backend", "kinematic", "--config", "missing.toml"], "missing.toml"),
    (["evaluate", "nowhere"], "not a run folder"),
])
def test_bad_options_give_one_error_line_and_exit_2(tmp_path, capsys, argv, match, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0]


def test_unknown_backend_in_a_config_file(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text('backend = "rope"\n')
    assert main(["train", "--config", str(path), "--out", str(tmp_path / "r")]) == 2
    assert "rope" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_corrupt_or_foreign_checkpoint_is_refused_without_overwriting(tmp_path, capsys):
    run = Run.create(tmp_path / "a", tiny())
    run.train(out=None)
    other = Run.create(tmp_path / "b", tiny(seed=5))
    other.train(out=None)
    before = read(run.folder)
    shutil.copy(other.folder / "checkpoint.json", run.folder / "checkpoint.json")
    foreign = (run.folder / "checkpoint.json").read_bytes()
    assert main(["train", "--out", str(run.folder), "--resume", "--quiet"]) == 2
    assert "another run" in capsys.readouterr().err
    assert (run.folder / "checkpoint.json").read_bytes() == foreign and read(run.folder)["best.json"] == before["best.json"]
    (run.folder / "checkpoint.json").write_text("{not json")
    assert main(["train", "--out", str(run.folder), "--resume", "--quiet"]) == 2
    assert "corrupt" in capsys.readouterr().err


def test_existing_run_is_not_overwritten(tmp_path):
    Run.create(tmp_path / "r", tiny())
    with pytest.raises(RunError, match="already holds a run"):
        Run.create(tmp_path / "r", tiny())


@pytest.mark.parametrize("changes, match", [({"generations": 0}, "generations"), ({"colour": 1}, "unknown setting"),
                                            ({"layers": [[2, 3], [2, 2]]}, "architecture"), ({"cppn": {"grow": 2}}, "grow")])
def test_bad_config_values(changes, match):
    with pytest.raises(ConfigError, match=match):
        tiny(**changes)


def test_training_and_evaluating_on_the_physics_backend_end_to_end(tmp_path, capsys):
    path = tmp_path / "physics.toml"
    path.write_text('population = 4\ngenerations = 2\ntasks = 2\neval_tasks = 3\nlayers = [[2, 2], [2, 2]]\n'
                    'kernel_size = 5\n[backend_options]\nn_nodes = 10\nobservation = "raster"\n')
    out = tmp_path / "physics"
    assert main(["train", "--config", str(path), "--out", str(out), "--quiet"]) == 0  # mujoco is the default
    final = json.loads((out / "final.json").read_text())
    assert final["backend"] == "mujoco" and final["tasks"] == 3 and len(final["scores"]["policy"]) == 3
    log = Run.open(out).log()
    assert len(log) == 2 and all(entry["failed"] == 0 for entry in log)
    capsys.readouterr()
    assert main(["evaluate", str(out), "--tasks", "2", "--backend", "mujoco", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["backend"] == "mujoco"
    assert main(["evaluate", str(out), "--tasks", "2", "--backend", "kinematic", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["backend"] == "kinematic"
