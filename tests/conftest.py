"""Shared by the tests: MuJoCo's GL, hypothesis' profile, and the tiny run every run test trains."""

import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")

from hypothesis import HealthCheck, settings  # noqa: E402

from evolve.config import TrainConfig  # noqa: E402

settings.register_profile("ci", max_examples=30, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci")

TINY = dict(backend="kinematic", population=4, generations=2, tasks=3, eval_tasks=8, layers=[[2, 2], [2, 2]], kernel_size=5,
            backend_options={"n_nodes": 10})
"""The tiny run's settings: 4 individuals, 2 generations, a two-layer CNN of 5 x 5 kernels, a 10-node thread."""


def tiny(**changes):
    """The tiny run's TrainConfig, with `changes`."""
    return TrainConfig.from_dict({**TINY, **changes})


def read(folder):
    """A run folder's checkpoint, best files and log, as bytes."""
    return {name: (folder / name).read_bytes() for name in ("checkpoint.json", "best.json", "best_kernels.npz", "log.jsonl")}


def assert_same_run(a, b):
    """Two runs trained the same: population, best files, log (less timings and identity), final scores."""
    fa, fb = read(a.folder), read(b.folder)
    assert json.loads(fa["checkpoint.json"])["population"] == json.loads(fb["checkpoint.json"])["population"]
    assert fa["best.json"] == fb["best.json"] and fa["best_kernels.npz"] == fb["best_kernels.npz"]
    strip = lambda log: [{k: v for k, v in json.loads(line).items() if k not in ("seconds", "timings", "run_id")} for line in log.splitlines()]
    assert strip(fa["log.jsonl"]) == strip(fb["log.jsonl"])
    final = [json.loads((r.folder / "final.json").read_text()) for r in (a, b)]
    assert final[0]["policy"] == final[1]["policy"] and final[0]["random"] == final[1]["random"]
