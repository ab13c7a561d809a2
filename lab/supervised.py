"""The supervised ceiling of the architecture: the same fully convolutional CNN with free
weights, trained by backprop on the moves that made each task's goal.

    python -m lab.supervised --tasks 12800 --epochs 4 --activation relu --out results/supervised.json
    python -m lab.supervised --backend mujoco --tasks 6400 ...   # on the cable

Each training sample is one generating move, with the loss of `evolve.labels`. Hidden
layers are followed by the paper's per-map softmax or by ReLU. The trained CNN is then scored like any policy, through
`evolve.evaluate.Evaluator`, on fresh tasks beside the baselines. These labels are ones the
paper's GA never sees: the result bounds what the architecture can do, it is not a GA result.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np
import torch

from evolve.baselines import DESCRIPTIONS, baselines
from evolve.config import assign
from evolve.ensemble import MAX_KERNEL, Architecture
from evolve.evaluate import Evaluator
from evolve.labels import batch_maps, loss, samples
from evolve.policy import ACTIVATIONS, INPUT_MAPS, PolicyConfig
from evolve.scoring import stream
from lab.cli import out_file, parser, run, seed_type, tasks_type
from mjthread import BACKENDS, Backend, make_backend, make_tasks, validate
from mjthread.cli import bounded_int
from mjthread.files import write_json


@dataclasses.dataclass(frozen=True)
class SupervisedConfig:
    """A supervised training run of the CNN architecture."""

    tasks: int = 12_800
    """Training tasks (the GA's budget: 64 tasks x 200 generations)."""
    moves: int = 1
    """Moves per task; every generating move is a sample."""
    epochs: int = 4
    """Passes over the training samples."""
    batch: int = 64
    """Samples per gradient step."""
    learning_rate: float = 1e-3
    """Adam's step size."""
    activation: str = "relu"
    """After each hidden layer: "softmax" per map (the paper's) or "relu"."""
    layers: tuple = ((2, 8), (8, 8), (8, 8), (8, 2))
    """(in, out) maps per convolution (Table I)."""
    kernel_size: int = 17
    """Kernel side."""
    inputs: tuple = ("current", "goal")
    """Input maps of the first layer, names from `evolve.policy.INPUT_MAPS`."""
    pick_on_thread: bool = False
    """Train and decode the pick map over the cells the thread occupies only."""
    place_on_goal: bool = False
    """Train and decode the place map over the cells the goal occupies only."""
    resolution: int = 48
    """Cells per side of the maps."""
    seed: int = 0
    """Seed of the training tasks, the initial weights and the sample order."""

    def __post_init__(self):
        validate.choice(self.activation, "activation", ACTIVATIONS)
        for name in ("tasks", "moves", "epochs", "batch", "kernel_size", "resolution"):
            validate.positive_int(getattr(self, name), name)
        validate.integer(self.seed, "seed", 0, validate.MAX_SEED)
        if not 0 < validate.number(self.learning_rate, "learning_rate") < 1:
            raise ValueError(f"learning_rate must be in (0, 1), got {self.learning_rate!r}")
        Architecture(self.layers, self.kernel_size)
        object.__setattr__(self, "inputs", self.policy_config.inputs)
        if "pick" in self.inputs:
            raise ValueError("inputs: the pick map is not a supervised input (it holds the policy's own pick)")
        if self.layers[0][0] != len(self.inputs):
            raise ValueError(f"layers: the first layer takes {self.layers[0][0]} maps but there are "
                             f"{len(self.inputs)} inputs ({', '.join(self.inputs)})")

    @property
    def policy_config(self) -> PolicyConfig:
        return PolicyConfig(inputs=self.inputs, activation=self.activation,
                            pick_on_thread=self.pick_on_thread, place_on_goal=self.place_on_goal)


def initial_weights(config: SupervisedConfig, generator: torch.Generator) -> list[torch.Tensor]:
    """He-initialised kernels per layer, (out, in, k, k) float32, requiring gradients."""
    k = config.kernel_size
    return [(torch.randn(o, i, k, k, generator=generator) * (2.0 / (i * k * k)) ** 0.5).requires_grad_()
            for i, o in config.layers]


def train(config: SupervisedConfig, backend: Backend, *, out=sys.stderr) -> tuple[list[np.ndarray], list[float]]:
    """Train; returns the kernels per layer (out, in, k, k) float32 and the mean loss of each epoch."""
    rng = np.random.default_rng(np.random.SeedSequence([config.seed, 7]))
    tasks = make_tasks(backend, config.tasks, moves=config.moves, rng=rng)
    inputs, labels = samples(backend, tasks, config.resolution)
    generator = torch.Generator().manual_seed(config.seed)
    weights = initial_weights(config, generator)
    optimiser = torch.optim.Adam(weights, lr=config.learning_rate)
    x_all, y_all = torch.as_tensor(inputs), torch.as_tensor(labels)
    losses = []
    for epoch in range(config.epochs):
        order = torch.randperm(len(x_all), generator=generator)
        total, began = 0.0, time.perf_counter()
        for start in range(0, len(order), config.batch):
            index = order[start:start + config.batch]
            optimiser.zero_grad()
            x, mask = batch_maps(config.policy_config, x_all[index])
            value = loss(weights, x, y_all[index], config.activation, mask)
            value.backward()
            optimiser.step()
            total += value.item() * len(index)
        losses.append(total / len(order))
        if out is not None:
            print(f"epoch {epoch + 1}/{config.epochs}: loss {losses[-1]:.3f} ({time.perf_counter() - began:.0f} s)", file=out, flush=True)
    return [w.detach().numpy().astype(np.float32) for w in weights], losses


def evaluate_kernels(kernels: list[np.ndarray], backend: Backend, *, policy: PolicyConfig, tasks: int, seed: int, moves: int,
             resolution: int = 48) -> dict:
    """Scores of the trained CNN on fresh tasks (its own decoding, and with the pick restricted to the thread)."""
    batch = make_tasks(backend, tasks, moves=moves, rng=stream(seed, "final"))
    result = {}
    for name, policy in (("supervised", policy),
                         ("supervised_pick_on_thread", dataclasses.replace(policy, pick_on_thread=True))):
        rollout = Evaluator(backend, resolution=resolution, policy=policy).rollout_kernels([k[None] for k in kernels], batch)
        result[name] = rollout.scores[0]
    result.update(baselines(backend, batch, seed=seed, resolution=resolution))
    return result


def kernel_side(text: str) -> int:
    """An argparse type: an odd kernel side, 1..MAX_KERNEL."""
    value = bounded_int(1, MAX_KERNEL)(text)
    if value % 2 == 0:
        raise argparse.ArgumentTypeError(f"must be odd, got {value}")
    return value


def layer_maps(text: str) -> tuple[int, int]:
    """An argparse type: the IN,OUT maps of one convolution."""
    parts = text.split(",")
    if len(parts) != 2 or not all(part.strip().isdigit() and int(part) >= 1 for part in parts):
        raise argparse.ArgumentTypeError(f"expected IN,OUT, two integers >= 1, got {text!r}")
    return int(parts[0]), int(parts[1])


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.supervised", __doc__.split("\n\n")[0])
    p.add_argument("--tasks", type=tasks_type, default=12_800, help="training tasks (default 12800)")
    p.add_argument("--moves", type=bounded_int(1, 100), default=1, help="moves per task, 1..100 (default 1)")
    p.add_argument("--epochs", type=bounded_int(1, 10**6), default=4, help="passes over the samples (default 4)")
    p.add_argument("--activation", choices=ACTIVATIONS, default="relu", help="after hidden layers (default relu)")
    p.add_argument("--seed", type=seed_type, default=0, help="training seed (default 0)")
    p.add_argument("--eval-tasks", type=tasks_type, default=512, help="fresh evaluation tasks (default 512)")
    p.add_argument("--eval-seed", type=seed_type, default=0, help="seed of the evaluation tasks, as a run's final.json (default 0)")
    p.add_argument("--backend", choices=sorted(BACKENDS), default="kinematic",
                   help="the thread the tasks are made and scored on (default kinematic)")
    p.add_argument("--backend-option", action="append", default=[], metavar="KEY=VALUE",
                   help="backend option as TOML, e.g. n_nodes=16 or extensible=true (repeatable)")
    p.add_argument("--layers", nargs="+", type=layer_maps, default=[(2, 8), (8, 8), (8, 8), (8, 2)], metavar="IN,OUT",
                   help="maps per convolution (default Table I: 2,8 8,8 8,8 8,2)")
    p.add_argument("--kernel-size", type=kernel_side, default=17, help="kernel side, odd (default 17)")
    p.add_argument("--inputs", nargs="+", default=["current", "goal"], choices=INPUT_MAPS, metavar="MAP",
                   help=f"input maps of the first layer, from {', '.join(INPUT_MAPS)} (default current goal)")
    p.add_argument("--pick-on-thread", action="store_true", help="pick only among the thread's cells")
    p.add_argument("--place-on-goal", action="store_true", help="place only among the goal's cells")
    p.add_argument("--out", type=out_file, help="JSON output")
    args = p.parse_args(argv)
    options = {}
    for item in args.backend_option:
        assign(options, item, flag="--backend-option")
    config = SupervisedConfig(tasks=args.tasks, moves=args.moves, epochs=args.epochs, activation=args.activation,
                              seed=args.seed, layers=tuple(args.layers), kernel_size=args.kernel_size, inputs=tuple(args.inputs),
                              pick_on_thread=args.pick_on_thread, place_on_goal=args.place_on_goal)
    backend = make_backend(args.backend, **options)
    began = time.perf_counter()
    kernels, losses = train(config, backend)
    seconds = time.perf_counter() - began
    scores = evaluate_kernels(kernels, backend, policy=config.policy_config, tasks=args.eval_tasks, seed=args.eval_seed,
                      moves=config.moves, resolution=config.resolution)
    result = {"config": {**dataclasses.asdict(config), "layers": [list(layer) for layer in config.layers],
                         "inputs": list(config.inputs),
                         "backend": args.backend, "backend_options": options}, "losses": losses,
              "training_seconds": round(seconds, 1), "eval_tasks": args.eval_tasks, "eval_seed": args.eval_seed,
              **{name: {"mean": float(s.mean()), "std": float(s.std())} for name, s in scores.items()},
              "baselines": DESCRIPTIONS, "scores": {name: s.tolist() for name, s in scores.items()}}
    for name in ("supervised", "supervised_pick_on_thread", "heuristic", "random", "oracle_cells"):
        print(f"{name:26s} {result[name]['mean']:.3f} +- {result[name]['std']:.3f}")
    if args.out:
        write_json(args.out, result)
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.supervised")
