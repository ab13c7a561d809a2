import json
import shutil

import pytest

from evolve.run import Run, starting_population
from lab.study import STUDIES, main, settings, sources

TINY = dict(
    base=dict(backend="kinematic", population=4, generations=2, tasks=3, eval_tasks=8, kernel_size=5,
              layers=[[2, 2], [2, 2]], backend_options={"n_nodes": 10}),
    seeds=(0, 1),
    variants={"paper": {}, "pick_on_thread": {"policy.pick_on_thread": True},
              "diff_inputs": {"policy.inputs": ["current", "goal", "goal_only"], "layers": [[3, 2], [2, 2]]},
              "paper_x_3": {"generations": 3}, "select": {"select_tasks": 4},
              "warm": {"init_from": "{runs}/tiny/paper-s{seed}"}},
    continues={"paper_x_3": "paper"},
)
"""A study of seconds, registered for these tests only."""


@pytest.fixture(autouse=True)
def tiny_study(monkeypatch):
    monkeypatch.setitem(STUDIES, "tiny", TINY)


def test_tiny_study_trains_every_variant_and_collects_them(tmp_path, capsys):
    out = tmp_path / "tiny.json"
    assert main(["tiny", "--runs", str(tmp_path / "runs"), "--out", str(out), "--jobs", "2"]) == 0
    finished = [line.split()[1] for line in capsys.readouterr().err.splitlines() if line.startswith("finished ")]
    assert sorted(finished) == sorted(set(finished))  # paper-sS, which warm-sS starts from, is trained once
    result = json.loads(out.read_text())
    study = STUDIES["tiny"]
    assert set(result["variants"]) == set(study["variants"]) and result["seeds"] == [0, 1]
    for name, variant in result["variants"].items():
        assert [s["seed"] for s in variant["per_seed"]] == [0, 1]
        pooled = variant["pooled"]["policy"]
        assert pooled["tasks"] == 16 and len(variant["per_seed"][0]["curve"]["best"]) == settings(study, name, 0)["generations"]
        assert all(len(s["machines"]) == 1 for s in variant["per_seed"])
        config = json.loads((tmp_path / "runs" / "tiny" / f"{name}-s1" / "config.json").read_text())
        assert config == {**config, **{k: v for k, v in settings(study, name, 1, tmp_path / "runs").items() if "." not in k}}
    warm = Run.open(tmp_path / "runs" / "tiny" / "warm-s1")  # trained after the run it starts from
    assert warm.config.init_from == str(tmp_path / "runs" / "tiny" / "paper-s1")
    assert starting_population(warm.config) == Run.open(warm.config.init_from).checkpoint()["population"]
    assert result["variants"]["warm"]["per_seed"][1]["start"]["policy"] == result["variants"]["paper"]["per_seed"][1]["policy"]
    chosen = result["variants"]["select"]
    assert chosen["pooled"]["last_best"]["tasks"] == 16 and all(s["candidates"] >= 1 for s in chosen["per_seed"])
    assert chosen["pooled"]["last_best"] == result["variants"]["paper"]["pooled"]["policy"]  # the same search
    first = out.read_text()
    assert main(["tiny", "--runs", str(tmp_path / "runs"), "--out", str(out), "--jobs", "1"]) == 0  # finished runs are kept
    assert json.loads(out.read_text())["variants"] == json.loads(first)["variants"]
    for seed in (0, 1):  # runs deleted, results kept: a re-collection keeps the committed rows
        shutil.rmtree(tmp_path / "runs" / "tiny" / f"select-s{seed}")
    assert main(["tiny", "--runs", str(tmp_path / "runs"), "--out", str(out), "--collect"]) == 0
    assert json.loads(out.read_text())["variants"] == json.loads(first)["variants"]
    shutil.rmtree(tmp_path / "runs" / "tiny" / "paper-s1")  # one seed's folder gone: its committed row stays
    assert main(["tiny", "--runs", str(tmp_path / "runs"), "--out", str(out), "--collect"]) == 0
    kept, whole = json.loads(out.read_text())["variants"]["paper"], json.loads(first)["variants"]["paper"]
    assert kept["per_seed"] == whole["per_seed"]
    for key, pooled in whole["pooled"].items():  # pooled again from the per-seed means and stds
        assert kept["pooled"][key]["tasks"] == pooled["tasks"]
        assert abs(kept["pooled"][key]["mean"] - pooled["mean"]) < 1e-12 and abs(kept["pooled"][key]["std"] - pooled["std"]) < 1e-9
    out.write_text(json.dumps({**json.loads(first), "variants": {}}))  # nothing collected before: that run is unfinished
    assert main(["tiny", "--runs", str(tmp_path / "runs"), "--out", str(out), "--collect"]) == 0
    assert json.loads(out.read_text())["variants"]["paper"]["per_seed"][1]["unfinished"]


def test_a_longer_variant_continues_the_shorter_run_and_matches_a_run_from_scratch(tmp_path):
    from evolve.config import TrainConfig
    from evolve.run import Run

    runs = tmp_path / "runs"
    assert main(["tiny", "--runs", str(runs), "--out", str(tmp_path / "tiny.json"), "--jobs", "1"]) == 0  # sources first
    short, longer = (runs / "tiny" / f"{v}-s1" for v in ("paper", "paper_x_3"))
    read = lambda folder, name: [json.loads(line) for line in (folder / name).read_text().splitlines()]
    assert read(longer, "log.jsonl")[:2] == read(short, "log.jsonl")  # copied, timings and all
    assert len(read(longer, "log.jsonl")) == 3 and not (runs / "tiny" / "paper_x_3-s1.partial").exists()
    scratch = Run.create(tmp_path / "scratch", TrainConfig.from_dict(settings(STUDIES["tiny"], "paper_x_3", 1)))
    scratch.train(out=None)
    ours, theirs = (json.loads((folder / "final.json").read_text()) for folder in (longer, scratch.folder))
    assert ours["scores"] == theirs["scores"]
    assert [e["best"] for e in read(longer, "log.jsonl")] == [e["best"] for e in read(scratch.folder, "log.jsonl")]


def test_a_run_from_another_studys_run_trains_that_run_first(tmp_path):
    runs = tmp_path / "runs"
    source = runs / "one-step-search" / "heuristic_maps-s2"
    jobs = [("x", settings(STUDIES["physics-search"], "kinematic_start", 2, runs), None)]
    assert jobs[0][1]["init_from"] == str(source)
    assert sources(jobs, runs) == [(str(source), settings(STUDIES["one-step-search"], "heuristic_maps", 2, runs), None)]
    outside = [("x", {"init_from": str(tmp_path / "elsewhere" / "r-s0")}, None)]
    assert sources(outside, runs) == []  # not a study's run: left to fail with its name


def test_continues_pairs_differ_in_generations_only():
    import pytest

    from lab.study import check_continues

    study = {**STUDIES["tiny"], "continues": {"pick_on_thread": "paper"}}
    with pytest.raises(ValueError, match="pick_on_thread continues paper"):
        check_continues(study)
    check_continues(STUDIES["tiny"])


def test_variant_overrides_reach_nested_tables():
    data = settings(STUDIES["tiny"], "pick_on_thread", 1)
    assert data["policy"] == {"pick_on_thread": True} and data["seed"] == 1
    assert "policy" not in STUDIES["tiny"]["base"]  # the base is not modified


def test_sweep_scores_every_point_of_a_tiny_grid(tmp_path):
    from lab.sweep import main as sweep

    out = tmp_path / "sweep.json"
    assert sweep(["--n-nodes", "8", "10", "--tasks", "8", "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    points = result["points"]
    assert len(points) == 2 * 2 * 2
    assert {(p["options"]["n_nodes"], p["options"]["extensible"], p["options"]["max_angle"]) for p in points} == \
        {(n, e, a) for n in (8, 10) for e in (False, True) for a in (30.0, 60.0)}
    for p in points:
        for kind in ("1-step", "2-step"):
            assert set(p[kind]) == {"random", "heuristic", "oracle_cells", "initial_distance"}
            assert p[kind]["oracle_cells"]["mean"] < p[kind]["random"]["mean"]
        assert p["two_step_harder"] == (p["2-step"]["heuristic"]["mean"] > p["1-step"]["heuristic"]["mean"])


def test_chosen_variants_train_with_the_runs_they_start_from_and_nothing_else(tmp_path, capsys):
    import pytest

    runs, out = tmp_path / "runs", tmp_path / "tiny.json"
    assert main(["tiny", "--runs", str(runs), "--out", str(out), "--variants", "warm"]) == 0
    assert sorted(p.name for p in (runs / "tiny").iterdir()) == ["paper-s0", "paper-s1", "warm-s0", "warm-s1"]
    variants = json.loads(out.read_text())["variants"]
    assert variants["warm"]["finished"] and variants["paper"]["finished"] and not variants["select"]["finished"]
    with pytest.raises(SystemExit) as stop:
        main(["tiny", "--runs", str(runs), "--out", str(out), "--variants", "warm", "nope"])
    assert stop.value.code == 2 and "--variants: nope not in tiny" in capsys.readouterr().err


def test_the_physics_preset_is_the_study_runs_behind_its_figures():
    from evolve.config import TrainConfig
    from evolve.presets import preset

    physics = preset("improved-one-step-physics")
    for seed in (0, 1, 2):
        as_run = TrainConfig.from_dict(settings(STUDIES["physics-search"], "heuristic_maps", seed))
        assert as_run == TrainConfig.from_dict({**physics, "seed": seed})
        kinematic = TrainConfig.from_dict(settings(STUDIES["one-step-search"], "heuristic_maps", seed))
        assert kinematic == TrainConfig.from_dict({**physics, "backend": "kinematic", "generations": 200, "seed": seed})
        started = TrainConfig.from_dict(settings(STUDIES["physics-search"], "kinematic_start", seed))
        assert started == TrainConfig.from_dict({**physics, "seed": seed, "init_from": f"runs/one-step-search/heuristic_maps-s{seed}"})
