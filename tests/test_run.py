import json
import shutil

import numpy as np
import pytest

from evolve.cli import main
from evolve.presets import ConfigError
from evolve.evaluate import Evaluator
from conftest import assert_same_run, read, tiny
from evolve.run import Run, RunError

def kill_and_resume(monkeypatch, run, kill_during):
    """Train `run` until a KeyboardInterrupt in the middle of evaluation number `kill_during`, then resume it through the CLI."""
    original, calls = Evaluator.rollout, {"n": 0}

    def dying(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == kill_during:
            raise KeyboardInterrupt
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Evaluator, "rollout", dying)
    with pytest.raises(KeyboardInterrupt):
        run.train(out=None)
    checkpoint = run.checkpoint()
    monkeypatch.setattr(Evaluator, "rollout", original)
    assert main(["train", "--out", str(run.folder), "--resume", "--quiet"]) == 0
    return checkpoint


@pytest.mark.parametrize("kill_during", [2, 3])
def test_killed_and_resumed_run_ends_bit_identical(tmp_path, monkeypatch, kill_during):
    straight = Run.create(tmp_path / "straight", tiny(generations=4))
    straight.train(out=None)
    killed = Run.create(tmp_path / "killed", tiny(generations=4))
    checkpoint = kill_and_resume(monkeypatch, killed, kill_during)  # a kill in the middle of this generation
    assert checkpoint["generation"] == kill_during - 1  # only the generation in progress is lost
    assert_same_run(straight, killed)
    resumed = json.loads((killed.folder / "environment.json").read_text())["resumed"]
    assert [r["generation"] for r in resumed] == [kill_during - 1] and resumed[0]["cpu"]
    assert "resumed" not in json.loads((straight.folder / "environment.json").read_text())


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
    names = sorted(p.name for p in run.folder.iterdir())
    assert names == [".lock", "best.json", "best_kernels.npz", "checkpoint.json", "config.json", "environment.json", "final.json",
                     "log.jsonl"]
    for path in run.folder.iterdir():
        if path.name == ".lock":  # the pid of the process that last wrote there
            assert path.read_text().strip().isdigit()
        elif path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                assert data.files == ["layer0", "layer1"] and all(data[k].dtype == np.float32 for k in data.files)
        elif path.suffix == ".json":
            assert isinstance(json.loads(path.read_text()), dict)
        else:
            assert [json.loads(line)["generation"] for line in path.read_text().splitlines()] == [0, 1]
    environment = json.loads((run.folder / "environment.json").read_text())
    assert {"mjthread", "git_commit", "mujoco", "dm_control", "torch", "numpy", "cpu"} <= set(environment)


def test_final_json_is_a_recomputation_not_a_claim(tmp_path):
    from evolve.baselines import DESCRIPTIONS, baselines
    from evolve.scoring import stream
    from mjthread import make_tasks

    run = Run.create(tmp_path / "run", tiny(eval_tasks=16, policy={"pick_on_thread": False}))
    run.train(out=None)
    final = json.loads((run.folder / "final.json").read_text())
    backend = run.backend()
    tasks = make_tasks(backend, 16, moves=1, rng=stream(0, "final"), threshold=0.1)
    rollout = run.evaluator(backend).rollout([run.best()], tasks)
    assert final["scores"]["policy"] == rollout.scores[0].tolist()
    assert final["no_manipulation"] == float((rollout.nodes[0] < 0).mean())
    for name, scores in baselines(backend, tasks, seed=0).items():
        assert final["scores"][name] == scores.tolist()
        assert final[name]["mean"] == float(np.mean(scores)) and final[name]["std"] == float(np.std(scores))
    assert final["baselines"] == DESCRIPTIONS and final["tasks"] == 16
    log = run.log()
    assert final["training_seconds"] == round(sum(e["seconds"] for e in log), 1)


def test_quick_preset_end_to_end_through_the_cli(tmp_path, capsys):
    out = tmp_path / "quick"
    assert main(["train", "--preset", "quick", "--backend", "kinematic", "--generations", "2", "--population", "4",
                 "--tasks", "4", "--set", "eval_tasks=32", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "gen    2/2" in err and "policy" in err and "heuristic" in err
    assert main(["evaluate", str(out), "--tasks", "32", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    final = json.loads((out / "final.json").read_text())
    for name in ("policy", "heuristic", "random", "oracle", "oracle_cells"):  # the same tasks give the same scores
        assert result["scores"][name] == final["scores"][name]
    assert final["policy"]["mean"] < final["random"]["mean"] and final["oracle"]["mean"] <= final["oracle_cells"]["mean"]
    assert main(["evaluate", str(out), "--tasks", "8", "--moves", "2", "--json"]) == 0  # a one-step policy on two-step tasks
    two = json.loads(capsys.readouterr().out)
    assert two["moves"] == 2 and len(two["scores"]["policy"]) == 8 and two["scores"]["policy"] != result["scores"]["policy"][:8]


def test_settings_precedence_is_preset_then_file_then_flags_then_set(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text('backend = "kinematic"\ngenerations = 5\npopulation = 6\n[backend_options]\nn_nodes = 12\n')
    out = tmp_path / "r"
    assert main(["train", "--preset", "quick", "--config", str(path), "--generations", "1", "--set", "population=4",
                 "--set", "eval_tasks=4", "--set", "layers=[[4,2]]", "--set", "kernel_size=3", "--out", str(out), "--quiet"]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["tasks"] == 16  # the preset's, untouched
    assert config["backend"] == "kinematic" and config["backend_options"] == {"n_nodes": 12}  # the file's
    assert config["generations"] == 1 and config["population"] == 4  # the flag's and --set's
    again = tmp_path / "again"
    assert main(["train", "--config", str(out / "config.json"), "--out", str(again), "--quiet"]) == 0  # a run's own config
    assert json.loads((again / "config.json").read_text()) == config
    assert json.loads((again / "final.json").read_text())["scores"] == json.loads((out / "final.json").read_text())["scores"]


@pytest.mark.parametrize("argv, match", [
    (["train", "--preset", "nope"], "unknown preset"),
    (["train", "--backend", "kinematic", "--config", "missing.toml"], "missing.toml"),
    (["evaluate", "nowhere"], "not a run folder"),
    (["train", "--backend", "kinematic", "--set", "init_from=nowhere", "--out", "r"], "init_from: nowhere is not a run folder"),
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


@pytest.mark.parametrize("name", ["checkpoint.json", "final.json", "log.jsonl"])
def test_a_file_of_another_run_with_the_same_config_is_refused(tmp_path, capsys, name):
    """Same config, same seed: only the run identity tells the two apart."""
    run, twin = (Run.create(tmp_path / f, tiny()) for f in ("a", "b"))
    run.train(out=None)
    twin.train(out=None)
    identities = {json.loads((r.folder / "checkpoint.json").read_text())["run_id"] for r in (run, twin)}
    assert len(identities) == 2 and Run.open(run.folder).identity in identities
    shutil.copy(twin.folder / name, run.folder / name)
    reader = {"checkpoint.json": Run.checkpoint, "final.json": Run.final, "log.jsonl": Run.log}[name]
    with pytest.raises(RunError, match=f"{name} belongs to another run"):
        reader(Run.open(run.folder))
    assert main(["shelve", str(run.folder), "--out", str(tmp_path / "shelf")]) == 2
    assert "belongs to another run" in capsys.readouterr().err


@pytest.mark.parametrize("change", [lambda s: s["state"].update(state=2**200), lambda s: s["state"].update(inc=-3),
                                    lambda s: s["state"].update(state=1.5), lambda s: s["state"].update(state=True),
                                    lambda s: s.update(has_uint32=7), lambda s: s.update(uinteger=2**40),
                                    lambda s: s.update(bit_generator="MT19937"), lambda s: s.pop("state")])
def test_a_generator_state_out_of_range_is_refused_not_truncated(tmp_path, capsys, change):
    run = Run.create(tmp_path / "r", tiny(generations=1))
    run.train(out=None)
    path = run.folder / "checkpoint.json"
    data = json.loads(path.read_text())
    change(data["rng"]["ga"])
    path.write_text(json.dumps(data))
    with pytest.raises(RunError, match="checkpoint.json is corrupt"):
        Run.open(run.folder).checkpoint()
    assert main(["train", "--out", str(run.folder), "--resume", "--generations", "2", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "checkpoint.json is corrupt" in err[0]
    assert json.loads(path.read_text()) == data


def test_a_damaged_best_json_is_whole_again_after_the_final_evaluation_resumes(tmp_path, monkeypatch):
    """Killed during the final evaluation (the last generation checkpointed) with best.json damaged since."""
    straight = Run.create(tmp_path / "a", tiny())
    straight.train(out=None)
    run = Run.create(tmp_path / "b", tiny())
    monkeypatch.setattr("evolve.run.evaluate_ensemble", lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt))
    with pytest.raises(KeyboardInterrupt):
        run.train(out=None)
    monkeypatch.undo()
    assert not (run.folder / "final.json").exists()
    (run.folder / "best.json").write_text('{"cppns": [')
    assert main(["train", "--out", str(run.folder), "--resume", "--quiet"]) == 0
    assert_same_run(straight, run)


def test_existing_run_is_not_overwritten(tmp_path):
    Run.create(tmp_path / "r", tiny())
    with pytest.raises(RunError, match="already holds a run"):
        Run.create(tmp_path / "r", tiny())


@pytest.mark.parametrize("changes, match", [({"generations": 0}, "generations"), ({"colour": 1}, "unknown setting"),
                                            ({"layers": [[2, 3], [2, 2]]}, "layers: layer 0 gives 3 maps"), ({"cppn": {"grow": 2}}, "grow"),
                                            ({"select_tasks": -1}, "select_tasks"), ({"islands": 3}, "islands"),
                                            ({"islands": 2, "elite_memory": True}, "elite_memory"),
                                            ({"migration_every": 5}, "migration_every")])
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


def test_elite_memory_ranks_elites_by_their_mean_and_resumes_bit_identical(tmp_path, monkeypatch):
    straight = Run.create(tmp_path / "straight", tiny(generations=4, elite_memory=True))
    straight.train(out=None)
    memory = np.array(json.loads((straight.folder / "checkpoint.json").read_text())["memory"])
    elite = straight.config.ga.elite_count
    assert memory.shape == (2, 4) and (memory[1, :elite] >= 1).all() and (memory[:, elite:] == 0).all()
    assert (memory[1, :elite] <= 4).all() and np.array_equal(memory[1], np.round(memory[1])) and (memory[0, :elite] > 0).all()
    killed = Run.create(tmp_path / "killed", tiny(generations=4, elite_memory=True))
    kill_and_resume(monkeypatch, killed, 3)
    assert_same_run(straight, killed)
    plain = Run.create(tmp_path / "plain", tiny(generations=4))
    plain.train(out=None)
    assert read(plain.folder)["checkpoint.json"] != read(straight.folder)["checkpoint.json"]  # the option changes the search


def test_a_run_with_migrating_islands_resumes_bit_identical(tmp_path, monkeypatch):
    islands = dict(population=8, islands=2, migration_every=2, generations=4)
    straight = Run.create(tmp_path / "straight", tiny(**islands))
    straight.train(out=None)
    killed = Run.create(tmp_path / "killed", tiny(**islands))
    kill_and_resume(monkeypatch, killed, 4)  # after the migration of generation 2
    assert_same_run(straight, killed)
    log = straight.log()
    assert all(len(e["island_best"]) == 2 and min(e["island_best"]) == e["best"] for e in log)
    plain = Run.create(tmp_path / "plain", tiny(**{**islands, "islands": 1, "migration_every": 0}))
    plain.train(out=None)
    assert read(plain.folder)["checkpoint.json"] != read(straight.folder)["checkpoint.json"]


def test_a_run_started_from_another_runs_last_population(tmp_path):
    from evolve.run import starting_population
    from evolve.scoring import stream
    from mjthread import make_tasks

    source = Run.create(tmp_path / "source", tiny(generations=2))
    with pytest.raises(RunError, match="init_from: .* has not finished"):
        Run.create(tmp_path / "early", tiny(init_from=str(source.folder)))
    source.train(out=None)
    with pytest.raises(RunError, match="init_from: .* evolved 4 networks"):
        Run.create(tmp_path / "bigger", tiny(init_from=str(source.folder), population=6))
    config = tiny(init_from=str(source.folder), seed=3)
    population = starting_population(config)
    assert population == source.checkpoint()["population"]
    a, b = (Run.create(tmp_path / name, config) for name in ("a", "b"))
    import hashlib
    start = json.loads((a.folder / "start.json").read_text())
    assert start["checkpoint_sha256"] == hashlib.sha256((source.folder / "checkpoint.json").read_bytes()).hexdigest()
    assert start["scores"]["policy"] == json.loads((source.folder / "final.json").read_text())["policy"]
    for run in (a, b):
        run.train(out=None)
    assert_same_run(a, b)
    backend = a.backend()  # generation 0 evaluated the source's population on this run's first tasks
    tasks = make_tasks(backend, 3, moves=1, rng=stream(3, "tasks"), threshold=config.threshold)
    fitness = a.evaluator(backend).rollout(population, tasks).fitness
    assert a.log()[0]["best"] == float(fitness.min()) and a.log()[0]["median"] == float(np.median(fitness))
    shutil.rmtree(source.folder)  # a started run resumes from its own checkpoint; an unstarted one needs the source
    assert main(["train", "--out", str(a.folder), "--resume", "--generations", "3", "--quiet"]) == 0
    assert len(a.log()) == 3
    with pytest.raises(RunError, match="init_from: .* is not a run folder"):
        Run.create(tmp_path / "c", config)


def test_a_run_from_before_a_config_field_existed_still_resumes(tmp_path):
    run = Run.create(tmp_path / "old", tiny(generations=2))
    run.train(out=None)
    for name in ("config.json", "checkpoint.json"):  # as written before `elite_memory` and `policy` existed
        path = run.folder / name
        data = json.loads(path.read_text())
        target = data["config"] if name == "checkpoint.json" else data
        del target["elite_memory"], target["policy"]
        path.write_text(json.dumps(data))
    assert main(["train", "--out", str(run.folder), "--resume", "--generations", "3", "--quiet"]) == 0
    assert Run.open(run.folder).checkpoint()["generation"] == 3


def test_select_tasks_picks_the_champion_best_on_held_out_tasks_without_changing_the_search(tmp_path, monkeypatch):
    from evolve.scoring import stream
    from mjthread import make_tasks

    config = tiny(generations=6, population=6, select_tasks=8, mutation_rate=0.5)
    run = Run.create(tmp_path / "select", config)
    run.train(out=None)
    plain = Run.create(tmp_path / "plain", tiny(generations=6, population=6, mutation_rate=0.5))
    plain.train(out=None)
    checkpoint, plain_checkpoint = run.checkpoint(), plain.checkpoint()
    assert checkpoint["population"] == plain_checkpoint["population"] and plain_checkpoint["champions"] == []
    champions = checkpoint["champions"]
    assert champions[-1][1] == checkpoint["population"][0]
    assert all(a[0] < b[0] and a[1] != b[1] for a, b in zip(champions, champions[1:]))

    final = json.loads((run.folder / "final.json").read_text())
    selection = final["selection"]
    # the candidates: every champion still leading at generation 3 or later, each scored alone
    ends = [g - 1 for g, _ in champions[1:]] + [5]
    candidates = [(g, e) for (g, e), end in zip(champions, ends) if end >= 3]
    assert [c["generation"] for c in selection["candidates"]] == [g for g, _ in candidates]
    backend = run.backend()
    held_out = make_tasks(backend, 8, moves=1, rng=stream(0, "select"), threshold=0.1)
    scores = [float(run.evaluator(backend).rollout([e], held_out).fitness[0]) for _, e in candidates]
    assert [c["score"] for c in selection["candidates"]] == pytest.approx(scores, abs=1e-12)
    best = int(np.argmin(scores))
    assert selection["chosen_generation"] == candidates[best][0] and run.best() == candidates[best][1]
    final_tasks = make_tasks(backend, 8, moves=1, rng=stream(0, "final"), threshold=0.1)
    last = run.evaluator(backend).rollout([checkpoint["population"][0]], final_tasks)
    assert selection["last_best"]["scores"] == pytest.approx(last.scores[0].tolist(), abs=1e-12)
    assert plain.final()["scores"]["policy"] == selection["last_best"]["scores"]

    for kill_during in (4, 7):  # in a generation, in the selection
        killed = Run.create(tmp_path / f"killed{kill_during}", config)
        kill_and_resume(monkeypatch, killed, kill_during)
        assert_same_run(run, killed)
        assert killed.final()["selection"] == selection and killed.checkpoint()["champions"] == champions


def test_the_log_holds_the_serial_share_of_each_generation(tmp_path):
    run = Run.create(tmp_path / "run", tiny())
    run.train(out=None)
    for entry in run.log():
        t = entry["timings"]
        assert {"tasks", "breed", "serial_share"} <= set(t) and 0 <= t["serial_share"] <= 1
        assert t["tasks"] + t["breed"] <= entry["seconds"] + 1e-3


def test_a_reporter_of_ones_own_hears_every_step(tmp_path):
    """Run.train's progress goes through a replaceable reporter: the start, each generation's log entry, the choice
    of champion and the final evaluation, the same entries log.jsonl holds."""
    heard = []

    class Listener:
        def started(self, run, start):
            heard.append(("started", start))

        def generation(self, entry, total):
            heard.append(("generation", entry["generation"], total, entry["best"]))

        def chose(self, selection):
            heard.append(("chose", selection["chosen_generation"]))

        def finished(self, final):
            heard.append(("finished", final["policy"]["mean"]))

    run = Run.create(tmp_path / "r", tiny(select_tasks=3))
    final = run.train(reporter=Listener())
    log = run.log()
    assert heard[0] == ("started", 0) and heard[-1] == ("finished", final["policy"]["mean"])
    assert heard[1:3] == [("generation", e["generation"], 2, e["best"]) for e in log]
    assert heard[3] == ("chose", final["selection"]["chosen_generation"])
    with pytest.raises(ValueError, match="reporter"):
        Run.create(tmp_path / "s", tiny()).train(reporter=object())
