"""The lab's commands keep the library's contract: bad input is one error line, exit 2, nothing written."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("argv, named", [
    (["lab.study", "nope"], "name"),
    (["lab.study", "physics-search", "--variants", "nope"], "--variants"),
    (["lab.sweep", "--tasks", "-1"], "--tasks"),
    (["lab.supervised", "--tasks", "0"], "tasks"),
    (["lab.supervised", "--activation", "tanh"], "--activation"),
    (["lab.direct", "--preset", "nope", "--out", "x.json"], "preset"),
    (["lab.docs", "--bogus"], "--bogus"),
    (["lab.collect", "nowhere"], "nowhere"),
])
def test_bad_lab_input_is_one_line(tmp_path, argv, named):
    done = subprocess.run([sys.executable, "-m", *argv], cwd=ROOT, capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "MUJOCO_GL": "egl"})
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and "error" in lines[0] and named in lines[0], done.stderr
    assert not (ROOT / "x.json").exists()


LAB = sorted(p.stem for p in (ROOT / "lab").glob("*.py") if "def main(" in p.read_text())
"""Every lab command."""


@pytest.mark.parametrize("module", LAB)
def test_every_lab_command_answers_help(module, capsys):
    from test_bad_input import lab_main

    assert lab_main(f"lab.{module}")(["--help"]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith(f"usage: python -m lab.{module}") and captured.err == ""


def test_a_one_step_analysis_refuses_a_two_step_run(tmp_path, capsys):
    from evolve.config import TrainConfig
    from evolve.run import Run
    from test_bad_input import TINY, lab_main

    run = Run.create(tmp_path / "two", TrainConfig.from_dict({**TINY, "moves": 2, "generations": 1}))
    run.train(out=None)
    assert lab_main("lab.pick_place")([str(run.folder)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "one-step runs only" in lines[0], lines
    assert not (ROOT / "results" / "pick-place-two.json").exists()
