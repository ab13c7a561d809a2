"""Executors: the same fitness and checkpoints everywhere, and faults that change nothing."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from evolve.cli import main
from evolve.ensemble import Ensemble
from evolve.executors import EvaluatorSpec, ProcessExecutor, RayExecutor, chunks, make_executor
from faults import CrashOnceSpec, FailingSpec
from evolve.run import Run, RunError
from mjthread import make_tasks
from conftest import read, tiny

BACKENDS = {"kinematic": {"n_nodes": 10}, "mujoco": {"n_nodes": 10, "observation": "raster", "threads": 1}}


@given(st.integers(1, 200), st.integers(1, 16))
def test_chunks_cover_the_population_in_order_and_nearly_equal(count, pieces):
    parts = chunks(count, pieces)
    assert len(parts) == min(count, pieces) and parts[0].start == 0 and parts[-1].stop == count
    assert all(a.stop == b.start for a, b in zip(parts, parts[1:]))
    sizes = [p.stop - p.start for p in parts]
    assert min(sizes) >= 1 and max(sizes) - min(sizes) <= 1


def config(backend, **changes):
    return tiny(backend=backend, backend_options=BACKENDS[backend], **changes)


def spec_of(cfg):
    return EvaluatorSpec(cfg.backend, cfg.backend_options, cfg.resolution, cfg.device, cfg.policy_config)


@pytest.fixture(scope="module")
def ray_session(tmp_path_factory):
    """One local Ray for the module; a worker finding the marker missing dies once (armed by deleting it)."""
    pytest.importorskip("ray")
    from ray import cloudpickle

    import faults

    cloudpickle.register_pickle_by_value(faults)  # Ray's workers need not import the tests
    marker = tmp_path_factory.mktemp("ray") / "crashed"
    marker.touch()
    executor = RayExecutor(spec_of(config("kinematic")), 2)
    yield executor, marker
    executor.close()
    cloudpickle.unregister_pickle_by_value(faults)


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """The reference: each backend's tiny run evaluated in this process."""
    runs = {}
    for backend in BACKENDS:
        run = Run.create(tmp_path_factory.mktemp("local") / backend, config(backend))
        run.train(out=None)
        runs[backend] = run
    return runs


def assert_same_files(a, b):
    fa, fb = read(a.folder), read(b.folder)
    unstamped = lambda text: {k: v for k, v in json.loads(text).items() if k != "run_id"}  # each run has its own identity
    assert unstamped(fa["checkpoint.json"]) == unstamped(fb["checkpoint.json"]) and fa["best.json"] == fb["best.json"]
    # the work done differs: a chunk simulates again what another chunk's individuals share
    strip = lambda log: [{k: v for k, v in json.loads(line).items() if k not in ("seconds", "timings", "simulated", "run_id")}
                         for line in log.splitlines()]
    assert strip(fa["log.jsonl"]) == strip(fb["log.jsonl"])


@pytest.mark.parametrize("backend", list(BACKENDS))
@pytest.mark.parametrize("crash", [False, True])
def test_processes_give_bit_identical_runs_even_when_a_worker_dies(tmp_path, straight, backend, crash):
    marker = tmp_path / "crashed"
    run = Run.create(tmp_path / "run", config(backend))
    executor = ProcessExecutor(CrashOnceSpec.of(spec_of(run.config), marker) if crash else spec_of(run.config), 2)
    try:
        run.train(out=None, executor=executor)
    finally:
        executor.close()
    assert marker.exists() == crash  # the crash happened, and changed nothing
    assert_same_files(straight[backend], run)


@pytest.mark.parametrize("backend", list(BACKENDS))
def test_ray_gives_bit_identical_runs_even_when_a_worker_dies(tmp_path, ray_session, straight, backend):
    session, marker = ray_session
    run = Run.create(tmp_path / "run", config(backend))
    marker.unlink()  # the next chunk's worker dies once; Ray retries it
    run.train(out=None, executor=RayExecutor(CrashOnceSpec.of(spec_of(run.config), marker), 2))
    assert marker.exists()
    assert_same_files(straight[backend], run)


def test_fitness_is_the_same_for_every_worker_count(straight):
    run = straight["kinematic"]
    population = [Ensemble.random(np.random.default_rng(k), run.config.architecture) for k in range(5)]
    backend = run.backend()
    tasks = make_tasks(backend, 4, moves=1, rng=np.random.default_rng(0))
    expected = run.evaluator(backend).rollout(population, tasks)
    for workers in (1, 2, 3):
        executor = ProcessExecutor(spec_of(run.config), workers)
        try:
            got = executor.rollout(population, tasks)
        finally:
            executor.close()
        assert np.array_equal(got.scores, expected.scores) and np.array_equal(got.nodes, expected.nodes)
        assert got.simulated >= expected.simulated


@pytest.mark.parametrize("goals", ["moves", "random", "shapes"])
def test_goal_physics_on_workers_makes_the_same_tasks(goals):
    spec = spec_of(config("mujoco"))
    backend = spec.build().backend
    expected = make_tasks(backend, 5, moves=2, rng=np.random.default_rng(3), goals=goals)
    executor = ProcessExecutor(spec, 2)
    try:
        assert executor.physics is not None
        got = make_tasks(backend, 5, moves=2, rng=np.random.default_rng(3), goals=goals, physics=executor.physics)
    finally:
        executor.close()
    assert np.array_equal(got.start, expected.start) and np.array_equal(got.goal, expected.goal)
    assert ProcessExecutor(spec_of(config("kinematic")), 2).physics is None  # cheaper in the parent


def test_a_chunk_that_keeps_failing_stops_the_run_after_its_checkpoint_and_resume_continues(tmp_path, capsys, straight):
    folder = tmp_path / "run"
    cfg = config("kinematic")
    Run.create(folder, tiny(**{**json.loads(json.dumps(cfg.to_dict())), "generations": 1})).train(out=None)
    run = Run.open(folder)
    run = Run(folder, dataclasses.replace(run.config, generations=2))
    executor = ProcessExecutor(FailingSpec.of(spec_of(run.config)), 2)
    try:
        with pytest.raises(RunError, match="failed 3 times.*always fails.*--resume"):
            run.train(out=None, executor=executor)
    finally:
        executor.close()
    assert Run.open(folder).checkpoint()["generation"] == 1
    assert main(["train", "--out", str(folder), "--resume", "--generations", "2", "--quiet"]) == 0
    assert_same_files(straight["kinematic"], Run.open(folder))


def test_ray_missing_gives_one_line_and_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    monkeypatch.chdir(tmp_path)
    code = main(["train", "--backend", "kinematic", "--executor", "ray", "--out", "run"])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and 'pip install "mjthread[ray]"' in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_make_executor_names_the_choices():
    with pytest.raises(ValueError, match="--executor"):
        make_executor("slurm", spec_of(config("kinematic")))


def test_sigterm_stops_the_trainer_and_its_workers_and_keeps_the_checkpoint(tmp_path):
    out = tmp_path / "run"
    command = [sys.executable, "-m", "evolve", "train", "--backend", "kinematic", "--population", "4", "--tasks", "3",
               "--generations", "1000000", "--set", "kernel_size=5", "--set", "layers=[[2, 2], [2, 2]]",
               "--set", "backend_options.n_nodes=10", "--out", str(out), "--quiet", "--executor", "processes", "--workers", "2"]
    trainer = subprocess.Popen(command, stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    children = Path(f"/proc/{trainer.pid}/task/{trainer.pid}/children")
    deadline = time.monotonic() + 120
    while not ((out / "checkpoint.json").exists() and len(children.read_text().split()) >= 2):  # the workers are up
        assert trainer.poll() is None and time.monotonic() < deadline, "the trainer did not get going"
        time.sleep(0.1)
    workers = [int(pid) for pid in children.read_text().split()]
    trainer.send_signal(signal.SIGTERM)
    _, stderr = trainer.communicate(timeout=60)
    assert trainer.returncode == 130 and "interrupted; resume with --resume" in stderr, stderr
    alive = lambda pid: Path(f"/proc/{pid}").exists() and Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    while any(alive(pid) for pid in workers):
        assert time.monotonic() < deadline, f"workers {[p for p in workers if alive(p)]} outlived their trainer"
        time.sleep(0.1)
    assert Run.open(out).checkpoint()["generation"] >= 1
