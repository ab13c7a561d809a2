import json

import numpy as np
import pytest

from evolve.ensemble import Architecture, Ensemble
from evolve.lamarck import LamarckConfig, tune, tune_population
from evolve.policy import PolicyConfig
from evolve.run import Run
from evolve.labels import samples
from mjthread import make_backend, make_tasks
from conftest import assert_same_run, tiny
from test_run import kill_and_resume

FOUR = PolicyConfig(inputs=("current", "goal", "current_only", "goal_only"), activation="relu",
                    pick_on_thread=True, place_on_goal=True)


def labelled(count=8, seed=0):
    backend = make_backend("kinematic", n_nodes=10)
    return backend, samples(backend, make_tasks(backend, count, moves=1, rng=np.random.default_rng(seed)), 16)


def test_tuning_keeps_the_structure_and_lowers_the_loss_on_its_samples():
    _, (rasters, labels) = labelled()
    ensemble = Ensemble.random(np.random.default_rng(1), Architecture(((4, 2), (2, 2)), 5))
    tuned, before, after = tune(ensemble, rasters, labels, LamarckConfig(steps=30, batch=8, learning_rate=0.05), FOUR, 5)
    assert after < before
    strip = lambda tree: tree if isinstance(tree, int) else (tree[0], strip(tree[3]), strip(tree[4]))
    assert [strip(c.tree) for c in tuned.cppns] == [strip(c.tree) for c in ensemble.cppns]
    assert tuned.cppns != ensemble.cppns and tuned.architecture == ensemble.architecture


def test_tuned_copies_replace_the_last_children_and_the_elite_stays():
    backend, _ = labelled()
    population = [Ensemble.random(np.random.default_rng(k), Architecture(((4, 2),), 5)) for k in range(6)]
    config = LamarckConfig(steps=3, individuals=2, tasks=4, batch=4)
    out, info = tune_population(population, backend, np.random.default_rng(0), config, FOUR, moves=1, resolution=16,
                                threshold=0.1)
    assert len(out) == 6 and out[:4] == population[:4] and out[4] != population[4] and out[5] != population[5]
    assert set(info) == {"loss_before", "loss_after"}
    again, _ = tune_population(population, backend, np.random.default_rng(0), config, FOUR, moves=1, resolution=16,
                               threshold=0.1)
    assert again == out  # seeded


def test_a_tuning_run_logs_its_losses_and_resumes_bit_identical(tmp_path, monkeypatch):
    settings = dict(layers=[[4, 2]], policy={"inputs": list(FOUR.inputs), "pick_on_thread": True},
                    lamarck={"steps": 2, "individuals": 1, "tasks": 3, "batch": 3})
    straight = Run.create(tmp_path / "straight", tiny(generations=3, **settings))
    straight.train(out=None)
    log = [json.loads(line) for line in (straight.folder / "log.jsonl").read_text().splitlines()]
    assert all(entry["lamarck"]["loss_after"] > 0 for entry in log)
    killed = Run.create(tmp_path / "killed", tiny(generations=3, **settings))
    kill_and_resume(monkeypatch, killed, 3)
    assert_same_run(straight, killed)


@pytest.mark.parametrize("changes, match", [({"steps": -1}, "steps"), ({"learning_rate": 2.0}, "learning_rate"),
                                            ({"individuals": 0}, "individuals")])
def test_bad_tuning_settings_name_the_field(changes, match):
    with pytest.raises(ValueError, match=match):
        tiny(lamarck=changes)
