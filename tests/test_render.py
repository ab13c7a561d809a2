import numpy as np

from mjthread import make_backend, rasterize
from mjthread.cli import main
from mjthread.render import GOAL, START, draw_thread, blank, task_panel


def test_drawn_thread_pixels_fall_in_the_raster_cells():
    state = make_backend("kinematic").random_states(1, np.random.default_rng(5))[0]
    image = draw_thread(blank(48 * 4), state, START, width=1.0)
    drawn = (image == START).all(axis=-1).reshape(48, 4, 48, 4).any(axis=(1, 3))
    raster = rasterize(state, 48).astype(bool)
    assert (raster <= drawn).all()  # every node's cell shows thread
    padded = np.pad(raster, 1)
    near = np.zeros_like(raster)
    for dr in (0, 1, 2):
        for dc in (0, 1, 2):
            near |= padded[dr:dr + 48, dc:dc + 48]
    assert (drawn <= near).all()  # thread pixels lie in the raster's cells or next to them


def test_task_panel_shows_both_states():
    start = np.stack([np.linspace(-0.5, 0.5, 10), np.full(10, 0.5)], 1)
    goal = start * [1, -1]
    panel = task_panel(start, goal, size=96)
    assert panel.shape == (96, 96, 3)
    assert (panel == START).all(-1)[:48].any() and (panel == GOAL).all(-1)[48:].any()


def test_tasks_command_writes_a_png(tmp_path):
    import mediapy

    out = tmp_path / "tasks.png"
    assert main(["tasks", "--count", "3", "--columns", "3", "--size", "64", "--out", str(out)]) == 0
    image = mediapy.read_image(out)
    assert image.shape[:2] == (64 + 8, 3 * 64 + 16) and image.std() > 0


def test_tasks_command_reports_bad_input(tmp_path, capsys):
    assert main(["tasks", "--moves", "0", "--out", str(tmp_path / "x.png")]) == 2
    assert "moves" in capsys.readouterr().err
    assert main(["tasks", "--out", str(tmp_path / "missing" / "deeper" / "x.png"), "--count", "1"]) == 0
