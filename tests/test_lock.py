"""One run per folder: two processes training (or resuming) one folder at once, in either order."""

import json
import subprocess
import sys
import time

import pytest

TINY = ["train", "--backend", "kinematic", "--population", "4", "--set", "tasks=3", "--set", "eval_tasks=8",
        "--set", "layers=[[2,2],[2,2]]", "--set", "kernel_size=5", "--set", "backend_options.n_nodes=10", "--quiet"]


def start(argv, cwd):
    return subprocess.Popen([sys.executable, "-m", "evolve", *argv], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def race(first, second, delay, cwd):
    """Start two commands `delay` seconds apart; their (exit code, stderr) in order."""
    a = start(first, cwd)
    time.sleep(delay)
    b = start(second, cwd)
    return [(p.wait(timeout=300), p.stderr.read()) for p in (a, b)]


def one_refused(results, folder):
    """One command ran; the other refused in one line naming the folder: in use, or (had the first already
    finished) holding a run, or finished."""
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    refused = next(err for code, err in results if code == 2).strip().splitlines()
    assert len(refused) == 1 and str(folder) in refused[0] and "Traceback" not in refused[0], refused
    assert any(why in refused[0] for why in ("in use by another process (pid", "already holds a run", "has finished")), refused


@pytest.mark.parametrize("delay", [0.0, 0.4, 1.5])
@pytest.mark.parametrize("seeds", [(1, 2), (2, 1)])
def test_two_trainings_of_one_folder_leave_one_whole_run(tmp_path, delay, seeds):
    runs = [TINY + ["--generations", "2", "--seed", str(s), "--out", "run"] for s in seeds]
    results = race(*runs, delay, tmp_path)
    one_refused(results, "run")
    winner = seeds[[code for code, _ in results].index(0)]
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    final = json.loads((tmp_path / "run" / "final.json").read_text())
    checkpoint = json.loads((tmp_path / "run" / "checkpoint.json").read_text())
    assert config["seed"] == checkpoint["config"]["seed"] == final["seed"] == winner


@pytest.mark.parametrize("delay", [0.0, 0.8])
def test_two_resumes_of_one_folder_extend_it_once(tmp_path, delay):
    assert start(TINY + ["--generations", "1", "--out", "run"], tmp_path).wait(timeout=300) == 0
    resume = ["train", "--resume", "--out", "run", "--generations", "12", "--quiet"]
    one_refused(race(resume, resume, delay, tmp_path), "run")
    log = [json.loads(line)["generation"] for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert log == list(range(12))
