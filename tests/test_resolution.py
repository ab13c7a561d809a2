import json

import numpy as np

from lab.cli import status
from lab.resolution import RESOLUTIONS, main, study_run
from evolve.run import Run
from mjthread import make_backend, rasterize
from conftest import tiny


def test_every_resolution_keeps_shapes_and_decoding_and_48_is_the_runs_own_evaluation(tmp_path):
    run = Run.create(tmp_path / "run", tiny(kernel_size=9))
    final = run.train(out=None)
    result = study_run(run.folder, RESOLUTIONS)
    assert [(r["raster"], r["resolution"]) for r in result["rows"]] == [(a, b) for a in ("nodes", "segments") for b in RESOLUTIONS]
    assert [r["kernel_size"] for r in result["rows"][:5]] == [5, 7, 9, 13, 17]
    for row in result["rows"]:
        assert len(row["scores"]["policy"]) == 8 and np.isfinite(row["scores"]["policy"]).all()
    at48 = next(r for r in result["rows"] if r["raster"] == "nodes" and r["resolution"] == 48)
    assert at48["scores"]["policy"] == final["scores"]["policy"] and at48["scores"]["heuristic"] == final["scores"]["heuristic"]
    out = tmp_path / "r.json"
    assert main([str(run.folder), "--resolutions", "24", "48", "--out", str(out)]) == 0
    assert len(json.loads(out.read_text())["runs"][0]["rows"]) == 4
    assert status(lambda: main([str(tmp_path / "nowhere"), "--out", str(out)]), "python -m lab.resolution") == 2


def test_segment_raster_connects_the_thread_at_fine_resolutions_and_contains_the_node_raster():
    states = make_backend("kinematic").random_states(20, np.random.default_rng(0))
    for R in (24, 48, 96):
        nodes, segments = rasterize(states, R), rasterize(states, R, segments=True)
        assert (segments >= nodes).all()
    fine = rasterize(states, 96, segments=True)
    for image in fine:  # 8-connected: one component
        cells = {tuple(c) for c in np.argwhere(image)}
        seen, todo = set(), [next(iter(cells))]
        while todo:
            r, c = todo.pop()
            if (r, c) in seen:
                continue
            seen.add((r, c))
            todo += [(r + a, c + b) for a in (-1, 0, 1) for b in (-1, 0, 1) if (r + a, c + b) in cells]
        assert seen == cells


def test_a_shelf_policy_at_48_replays_its_recorded_evaluation():
    from evolve import shelf
    recorded = shelf.load("improved-two-step-s0").scores
    result = study_run("improved-two-step-s0", [48])
    at48 = next(r for r in result["rows"] if r["raster"] == "nodes")
    assert result["run"] == "improved-two-step-s0"
    np.testing.assert_allclose(at48["scores"]["policy"], recorded["policy"], atol=1e-6)
    np.testing.assert_allclose(at48["scores"]["heuristic"], recorded["heuristic"], atol=1e-6)
