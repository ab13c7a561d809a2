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
