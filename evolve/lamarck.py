"""Lamarckian tuning: gradient steps on the CPPN parameters of the best individuals.

The GA keeps the structure (trees, functions, inputs); backprop through a differentiable
painter (`evolve.paint.TorchPainter`) adjusts every connection weight, input scale and
input shift, as DPPNs do. The loss is that of `evolve.labels`: the
cross-entropy of the pick map against the moved node's cell and of the place map against
its target's cell, on labelled tasks drawn fresh each generation. These labels are ones the
paper's GA never sees, so a run that tunes is reported apart from the GA-only results.

A tuned copy never replaces its original: the copies of the `individuals` best take the
places of the last children, and selection decides between them on the next tasks.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np
import torch

from evolve.ensemble import Ensemble
from evolve.paint import TorchPainter
from evolve.policy import PolicyConfig
from evolve.labels import batch_maps, loss, samples
from mjthread import Backend, make_tasks, validate


@dataclasses.dataclass(frozen=True)
class LamarckConfig:
    """How the best individuals are tuned each generation; steps = 0 turns tuning off (the paper's)."""

    steps: int = 0
    """Adam steps per tuned individual per generation (0: no tuning)."""
    individuals: int = 1
    """How many of the best individuals get a tuned copy each generation."""
    tasks: int = 64
    """Fresh labelled tasks per generation (one sample per generating move)."""
    batch: int = 64
    """Samples per step, drawn in turn from the generation's samples."""
    learning_rate: float = 0.01
    """Adam's step size on the CPPN parameters."""

    def __post_init__(self):
        for name, low in (("steps", 0), ("individuals", 1), ("tasks", 1), ("batch", 1)):
            validate.integer(getattr(self, name), name, low, 10**7)
        if not 0 < validate.number(self.learning_rate, "learning_rate", 0.0, 1.0, open_high=True):
            raise ValueError(f"learning_rate must be in (0, 1), got {self.learning_rate!r}")


def tune(ensemble: Ensemble, rasters: np.ndarray, labels: np.ndarray, config: LamarckConfig, policy: PolicyConfig,
         kernel_size: int) -> tuple[Ensemble, float, float]:
    """A tuned copy of `ensemble`, with the loss before and after.

    rasters: (S, 2, R, R) uint8 (state before the move, goal); labels: (S, 2) flat cells
    (pick, place), as `evolve.labels.samples` makes them.
    """
    arch = ensemble.architecture
    painter = TorchPainter(ensemble.cppns, dtype=torch.float64, requires_grad=True)
    optimiser = torch.optim.Adam(painter.parameters, lr=config.learning_rate)
    x_all, mask_all = batch_maps(policy, torch.as_tensor(rasters))
    y_all = torch.as_tensor(labels)

    def objective(index) -> torch.Tensor:
        flat = painter.paint(kernel_size).float()
        weights = arch.per_layer(flat)
        return loss(weights, x_all[index], y_all[index], policy.activation, None if mask_all is None else mask_all[index])

    everything = torch.arange(len(y_all))
    with torch.no_grad():
        before = objective(everything).item()
    for step in range(config.steps):
        index = torch.arange(step * config.batch, (step + 1) * config.batch) % len(y_all)
        optimiser.zero_grad()
        objective(index).backward()
        optimiser.step()
    with torch.no_grad():
        after = objective(everything).item()
    return Ensemble(tuple(painter.cppns()), arch), before, after


def tune_population(population: Sequence[Ensemble], backend: Backend, rng: np.random.Generator, config: LamarckConfig,
                    policy: PolicyConfig, *, moves: int, resolution: int, threshold: float) -> tuple[list[Ensemble], dict]:
    """The population with tuned copies of its first `individuals` (the elite, best first) in place
    of its last ones, and a log entry (the mean loss before and after tuning)."""
    tasks = make_tasks(backend, config.tasks, moves=moves, rng=rng, threshold=threshold)
    rasters, labels = samples(backend, tasks, resolution)
    kernel_size = population[0].architecture.kernel_size_at(resolution)
    population, losses = list(population), []
    count = min(config.individuals, len(population) // 2)
    for k in range(count):
        tuned, before, after = tune(population[k], rasters, labels, config, policy, kernel_size)
        population[len(population) - 1 - k] = tuned
        losses.append((before, after))
    return population, {"loss_before": float(np.mean([b for b, _ in losses])), "loss_after": float(np.mean([a for _, a in losses]))}
