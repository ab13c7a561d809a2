"""The CUDA path (run by bench/device_check.sh on a machine with a GPU; skipped elsewhere)."""

import json

import numpy as np
import pytest
import torch

from evolve import Ensemble, cnn_forward
from evolve.ensemble import population_kernels
from evolve.cli import main
from mjthread import make_backend, make_tasks, rasterize

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")


def test_painting_on_the_gpu_matches_the_cpu_painter():
    population = [Ensemble.random(np.random.default_rng(k)) for k in range(4)]
    for cpu, gpu in zip(population_kernels(population), population_kernels(population, device="cuda")):
        assert gpu.device.type == "cuda" and np.allclose(gpu.cpu().numpy(), cpu, atol=1e-5)


def test_cnn_on_the_gpu_agrees_with_the_cpu_up_to_float32_rounding():
    rng = np.random.default_rng(0)
    population = [Ensemble.random(rng) for _ in range(4)]
    tasks = make_tasks(make_backend("kinematic"), 16, moves=1, rng=rng)
    obs = np.stack([rasterize(tasks.start), rasterize(tasks.goal)], axis=1)
    kernels = population_kernels(population)
    cpu = cnn_forward(kernels, obs).numpy()
    gpu = cnn_forward(kernels, obs, device="cuda")
    assert gpu.device.type == "cuda"
    assert np.allclose(gpu.cpu().numpy(), cpu, atol=1e-5, rtol=1e-3)


def test_training_with_device_cuda_runs_end_to_end(tmp_path):
    out = tmp_path / "run"
    assert main(["train", "--backend", "kinematic", "--device", "cuda", "--population", "4", "--generations", "2",
                 "--tasks", "3", "--set", "eval_tasks=8", "--set", "kernel_size=5", "--set", "layers=[[2,2],[2,2]]",
                 "--set", "backend_options.n_nodes=10", "--out", str(out), "--quiet"]) == 0
    final = json.loads((out / "final.json").read_text())
    assert len(final["scores"]["policy"]) == 8
