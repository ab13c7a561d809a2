"""The model of the cable fitted to its manipulations: lab.cable_data, lab.cable_model, mjthread.models."""

import json

import numpy as np
import pytest

from evolve.actors import thread_model
from evolve.policy import PolicyConfig
from lab import cable_data, cable_model
from mjthread import make_backend
from mjthread.backends.kinematic import KinematicBackend
from mjthread.models import MODELS, fitted_model, model_record


def test_the_shipped_model_is_the_kinematic_thread_with_its_fitted_options_and_provenance():
    assert "cable" in MODELS
    record = model_record("cable")
    model = fitted_model("cable", 12, 0.05)
    assert isinstance(model, KinematicBackend) and (model.n_nodes, model.spacing) == (12, 0.05)
    assert {"max_angle": model.config.max_angle, "substep": model.config.substep} == record["kinematic"]
    assert record["error"]["held_out"] < record["error"]["default_kinematic"]
    assert {"data", "fit", "commit"} <= set(record["provenance"])
    with pytest.raises(ValueError, match="model must be one of"):
        model_record("rope")


def test_a_traced_policy_checks_on_the_fitted_model_by_name():
    cable = make_backend("mujoco", n_nodes=10, spacing=0.05, observation="raster")
    model = thread_model(cable, PolicyConfig(inputs=("shift",), checks=2, model="cable").model)
    assert isinstance(model, KinematicBackend) and (model.n_nodes, model.spacing) == (10, 0.05)
    assert model.config.max_angle == model_record("cable")["kinematic"]["max_angle"]
    cable.close()
    with pytest.raises(ValueError, match="model"):
        PolicyConfig(inputs=("shift",), checks=2, model="rope")


def test_the_data_and_the_fit_are_seeded_and_the_fit_picks_the_best_of_its_grid(tmp_path):
    for run in (1, 2):
        assert cable_data.main(["--count", "10", "--batch", "5", "--seed", "3", "--out", str(tmp_path / f"d{run}.npz")]) == 0
    first, second = np.load(tmp_path / "d1.npz"), np.load(tmp_path / "d2.npz")
    for key in ("starts", "nodes", "targets", "ends", "kinds", "split"):
        np.testing.assert_array_equal(first[key], second[key])
    assert set(first["kinds"]) <= {0, 1, 2, 3} and first["split"].sum() == 2
    model, out = tmp_path / "fit.json", tmp_path / "results.json"
    assert cable_model.main(["--data", str(tmp_path / "d1.npz"), "--model", str(model), "--out", str(out)]) == 0
    results, record = json.loads(out.read_text()), json.loads(model.read_text())
    best = min(results["grid"], key=lambda row: row["train"])
    assert record["kinematic"] == {"max_angle": best["max_angle"], "substep": best["substep"]} == results["chosen"]
    assert record["error"]["held_out"] == results["fitted"]["held_out"]
