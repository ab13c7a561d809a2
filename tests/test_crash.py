"""A SIGKILL at any write of a generation's save resumes to a run bit-identical to an uninterrupted one."""

import json
import os
import signal
import subprocess
import sys
import textwrap

import pytest

from evolve.cli import main
from evolve.run import Run
from conftest import assert_same_run, tiny

SAVE_WRITES = ("log.jsonl", "best.json", "best_kernels.npz", "checkpoint.json")
"""The files one generation's save writes, in order."""

KILLER = textwrap.dedent("""
    import os, signal, sys
    from pathlib import Path
    import mjthread.files as files
    from evolve.config import TrainConfig
    from evolve.run import Run

    folder, generation, name, phase = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
    real = os.replace
    seen = {}

    def replace(src, dst):
        dst_name = Path(dst).name
        seen[dst_name] = seen.get(dst_name, 0) + 1
        hit = dst_name == name and seen[dst_name] == generation
        if hit and phase == "before":
            os.kill(os.getpid(), signal.SIGKILL)
        real(src, dst)
        if hit and phase == "after":
            os.kill(os.getpid(), signal.SIGKILL)

    files.os.replace = replace
    Run.open(folder).train(out=None)
""")


@pytest.mark.parametrize("phase", ["before", "after"])
@pytest.mark.parametrize("name", SAVE_WRITES)
def test_kill_at_each_write_of_a_save_resumes_bit_identical(tmp_path, name, phase):
    straight = Run.create(tmp_path / "straight", tiny(generations=3))
    straight.train(out=None)
    killed = Run.create(tmp_path / "killed", tiny(generations=3))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    done = subprocess.run([sys.executable, "-c", KILLER, str(killed.folder), "2", name, phase], env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == -signal.SIGKILL, done.stderr  # it really died at that write
    assert not (killed.folder / "final.json").exists()
    assert main(["train", "--out", str(killed.folder), "--resume", "--quiet"]) == 0
    assert_same_run(straight, killed)
    lines = (killed.folder / "log.jsonl").read_text().splitlines()
    assert [json.loads(line)["generation"] for line in lines] == [0, 1, 2]


def test_kill_while_writing_the_final_evaluation_resumes_to_it(tmp_path):
    straight = Run.create(tmp_path / "straight", tiny(generations=2))
    straight.train(out=None)
    killed = Run.create(tmp_path / "killed", tiny(generations=2))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    done = subprocess.run([sys.executable, "-c", KILLER, str(killed.folder), "1", "final.json", "before"], env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == -signal.SIGKILL, done.stderr
    assert main(["train", "--out", str(killed.folder), "--resume", "--quiet"]) == 0
    assert_same_run(straight, killed)
