import json

from evolve.run import Run
from evolve.scoring import evaluate_ensemble
from lab.cli import status
from lab.transfer import main, transfer
from conftest import tiny


def test_transfer_evaluates_runs_of_both_backends_on_both_on_shared_tasks(tmp_path):
    kinematic = Run.create(tmp_path / "k", tiny(backend_options={}))
    kinematic.train(out=None)
    physics = Run.create(tmp_path / "m", tiny(backend="mujoco", backend_options={"n_nodes": 10, "observation": "raster"}))
    physics.train(out=None)
    result = transfer([kinematic.folder, physics.folder], tasks=3, out=None)
    cells = {(r["trained_on"], r["evaluated_on"]): r for r in result["table"] if "trained_on" in r}
    assert set(cells) == {(a, b) for a in ("kinematic", "mujoco") for b in ("kinematic", "mujoco")}
    assert all(len(next(iter(c["scores"].values()))) == 3 for c in cells.values())
    assert sum("baselines" in r for r in result["table"]) == 2
    # evaluated on its own backend and tasks seed 0, a run scores as `evolve evaluate` does
    own = evaluate_ensemble(kinematic.config, kinematic.best(), kinematic.backend(), tasks=3, seed=0)["scores"]["policy"]
    assert cells[("kinematic", "kinematic")]["scores"][str(kinematic.folder)] == own
    out = tmp_path / "t.json"
    assert main([str(kinematic.folder), "--tasks", "2", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["tasks"] == 2
    assert status(lambda: main([str(tmp_path / "none"), "--out", str(out)]), "python -m lab.transfer") == 2
