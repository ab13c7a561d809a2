import numpy as np
import pytest

from evolve import figures
from evolve.cli import main
from evolve.config import TrainConfig
from evolve.run import Run
from evolve.video import VideoLayout
from mjthread.video import video_info
from conftest import TINY



@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs") / "tiny"
    Run.create(folder, TrainConfig.from_dict({**TINY, "moves": 2})).train(out=None)
    return folder


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_video_has_the_frames_and_size_asked_for(run_folder, tmp_path, suffix):
    out = tmp_path / f"policy{suffix}"
    assert main(["video", str(run_folder), "--tasks", "2", "--out", str(out), "--panel", "64",
                 "--frames-per-move", "5", "--hold", "3"]) == 0
    layout = VideoLayout(panel=64, frames_per_move=5, hold=3)
    frames, width, height = video_info(out)
    assert frames == 2 * (2 * 3 + 2 * 5)  # per task: hold on start and end, frames per move
    assert (width, height) == layout.size == (192, 64 + 24)


def test_figures_are_the_pictures_of_this_run(run_folder, tmp_path):
    import mediapy

    from mjthread import make_tasks

    out = tmp_path / "figs"
    assert main(["figures", str(run_folder), "--out", str(out)]) == 0
    run = Run.open(run_folder)
    backend = run.backend()
    tasks = make_tasks(backend, 8, moves=2, rng=np.random.default_rng(0), threshold=0.1)
    ensemble = run.best()
    recomputed = {
        "tasks.png": figures.tasks_figure(tasks),
        "outcomes.png": figures.outcomes_figure(ensemble, run.evaluator(backend), tasks.subset(slice(0, 6))),
        "kernels.png": figures.kernels_figure(ensemble, 5),
    }
    for name, image in recomputed.items():  # the PNG is lossless: what was drawn is what was written
        assert np.array_equal(mediapy.read_image(out / name), image), name
    column = (1 + 3 * 2) * (figures.PANEL + figures.GAP) + figures.CAPTION  # start and goal, then 3 panels per move
    assert recomputed["outcomes.png"].shape[:2] == (column + 2 * figures.GAP, 6 * figures.PANEL + 7 * figures.GAP)
    plot = (int(figures.PLOT_SIZE[1] * figures.PLOT_DPI), int(figures.PLOT_SIZE[0] * figures.PLOT_DPI))
    for name in ("learning.png", "scores.png"):
        assert mediapy.read_image(out / name).shape[:2] == plot


@pytest.mark.parametrize("command", ["video", "figures"])
def test_video_and_figures_use_the_runs_resolution_and_policy(tmp_path, monkeypatch, command):
    from evolve.evaluate import Evaluator

    folder = tmp_path / "r24"
    config = {**TINY, "resolution": 24, "policy": {"pick_on_thread": True}}
    Run.create(folder, TrainConfig.from_dict(config)).train(out=None)
    seen = []
    original = Evaluator.rollout

    def spy(self, *args, **kwargs):
        seen.append((self.resolution, self.policy.pick_on_thread))
        result = original(self, *args, **kwargs)
        assert result.maps[0].shape[-1] == 24
        return result

    monkeypatch.setattr(Evaluator, "rollout", spy)
    argv = [str(folder), "--out", str(tmp_path / ("v.gif" if command == "video" else "figs"))]
    extra = ["--tasks", "1", "--panel", "32", "--frames-per-move", "2", "--hold", "1"] if command == "video" else []
    assert main([command, *argv, *extra]) == 0
    assert seen and set(seen) == {(24, True)}


def test_unwritable_output_gives_one_error_line(run_folder, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["video", str(run_folder), "--out", str(blocker / "x.mp4")]) == 2
    assert main(["figures", str(run_folder), "--out", str(blocker / "figs")]) == 2
    assert main(["video", str(run_folder), "--out", str(tmp_path / "x.avi")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3 and all("error" in line for line in lines)


def test_run_without_checkpoint_gives_one_error_line(tmp_path, capsys):
    Run.create(tmp_path / "empty", TrainConfig.from_dict(TINY))
    assert main(["video", str(tmp_path / "empty"), "--out", str(tmp_path / "v.mp4")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no checkpoint" in err[0]


def test_physics_video_comes_from_the_camera(tmp_path):
    from mjthread.backends.mujoco_camera import rendering_problem

    problem = rendering_problem()
    if problem:
        pytest.skip(problem)
    folder = tmp_path / "physics"
    Run.create(folder, TrainConfig.from_dict({**TINY, "backend": "mujoco", "backend_options": {"n_nodes": 10}})).train(out=None)
    out = tmp_path / "physics.gif"
    assert main(["video", str(folder), "--tasks", "1", "--out", str(out), "--panel", "64", "--frames-per-move", "4", "--hold", "2"]) == 0
    assert video_info(out) == (2 * 2 + 4, 192, 88)
