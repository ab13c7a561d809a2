"""The direct encoding: the same GA over the raw kernels instead of CPPNs.

    python -m lab.direct --preset paper-one-step --seed 0 --out results/direct-paper-one-step-s0.json

What the indirect encoding buys: an individual is the CNN's kernels themselves, every
weight free in [-1, 1] (the range a CPPN paints). The GA is the paper's, operator for
operator: the elite (1/8) is kept; a child takes each kernel from one of two random elite
parents; each kernel mutates with probability 0.05, by a Gaussian perturbation of all its
weights (half the mutations; sigma `--sigma`, clipped to [-1, 1]), by replacement with a
random kernel (uniform in [-1, 1]; a quarter) or by a copy of another of the child's
kernels (a quarter). The run draws its initial population, tasks and final evaluation
from the same seeded streams as `evolve train`, so for the same seed and settings both
GAs see the same tasks every generation and are evaluated on the same 512 fresh tasks.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from evolve.baselines import DESCRIPTIONS, baselines
from evolve.config import TrainConfig
from evolve.presets import ConfigError, preset
from evolve.evaluate import Evaluator
from evolve.ga import GAConfig, two_parents, rank
from evolve.scoring import stream
from lab.cli import out_file, parser, run, seed_type
from mjthread import make_backend, make_tasks
from mjthread.files import write_json


def random_population(rng: np.random.Generator, population: int, slots: int, size: int) -> np.ndarray:
    """Kernels (P, slots, size, size) float32, uniform in [-1, 1]."""
    return rng.uniform(-1.0, 1.0, (population, slots, size, size)).astype(np.float32)


def next_generation(population: np.ndarray, fitness: np.ndarray, rng: np.random.Generator, config: GAConfig,
                    sigma: float) -> tuple[np.ndarray, dict]:
    """The elite (best first, unchanged), then children: population (P, slots, k, k) -> the same shape."""
    P, slots = population.shape[:2]
    elite = population[rank(fitness)[: config.elite_count]]
    children = np.empty((P - len(elite), *population.shape[1:]), np.float32)
    counts = dict(modified=0, replaced=0, copied=0)
    for c in range(len(children)):
        a, b = two_parents(rng, len(elite))
        child = np.where((rng.random(slots) < 0.5)[:, None, None], elite[b], elite[a])
        mutate, kind = rng.random(slots) < config.mutation_rate, rng.random(slots)
        for s in np.flatnonzero(mutate):
            if kind[s] < config.modify_share:
                child[s] = np.clip(child[s] + rng.normal(0.0, sigma, child[s].shape), -1.0, 1.0)
                counts["modified"] += 1
            elif kind[s] < config.modify_share + config.replace_share:
                child[s] = rng.uniform(-1.0, 1.0, child[s].shape)
                counts["replaced"] += 1
            elif slots > 1:
                child[s] = child[(s + 1 + int(rng.integers(slots - 1))) % slots]
                counts["copied"] += 1
        children[c] = child
    return np.concatenate([elite, children]), counts




def evolve_direct(config: TrainConfig, *, sigma: float = 0.1, out=sys.stderr) -> dict:
    """Run the direct-encoding GA; returns the result (learning curve and final evaluation)."""
    if config.islands > 1:
        raise ConfigError("islands: the direct-encoding GA breeds one population; set islands = 1")
    backend = make_backend(config.backend, **config.backend_options)
    evaluator = Evaluator(backend, resolution=config.resolution, device=config.device, policy=config.policy_config)
    size = config.architecture.kernel_size_at(config.resolution)
    population = random_population(stream(config.seed, "init"), config.population, config.architecture.slots, size)
    tasks_rng, ga_rng = stream(config.seed, "tasks"), stream(config.seed, "ga")
    curve, began = {"best": [], "median": []}, time.perf_counter()
    for generation in range(config.generations):
        tasks = make_tasks(backend, config.tasks_per_generation, moves=config.moves, rng=tasks_rng, threshold=config.threshold)
        fitness = evaluator.rollout_kernels(config.architecture.per_layer(population), tasks).fitness
        curve["best"].append(float(fitness.min()))
        curve["median"].append(float(np.median(fitness)))
        population, _ = next_generation(population, fitness, ga_rng, config.ga, sigma)
        if out is not None:
            print(f"gen {generation + 1:4d}/{config.generations}  best {fitness.min():.3f}  median {np.median(fitness):.3f}",
                  file=out, flush=True)
    seconds = time.perf_counter() - began
    final_tasks = make_tasks(backend, config.eval_tasks, moves=config.moves, rng=stream(config.seed, "final"),
                             threshold=config.threshold)
    scores = {"policy": evaluator.rollout_kernels(config.architecture.per_layer(population[:1]), final_tasks).scores[0],
              **baselines(backend, final_tasks, seed=config.seed, resolution=config.resolution)}
    return {"encoding": "direct", "config": config.to_dict(), "sigma": sigma, "training_seconds": round(seconds, 1),
            "weights": int(population[0].size), "curve": curve,
            **{name: {"mean": float(s.mean()), "std": float(s.std())} for name, s in scores.items()},
            "baselines": DESCRIPTIONS, "scores": {name: s.tolist() for name, s in scores.items()}}


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.direct", __doc__.split("\n\n")[0])
    p.add_argument("--preset", default="paper-one-step", help="settings to start from (default paper-one-step)")
    p.add_argument("--seed", type=seed_type, default=0, help="seed (default 0)")
    p.add_argument("--generations", type=int, help="generations (default: the preset's)")
    p.add_argument("--sigma", type=float, default=0.1, help="standard deviation of the weight perturbation (default 0.1)")
    p.add_argument("--out", type=out_file, required=True, help="JSON output")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    args = p.parse_args(argv)
    if not 0 < args.sigma < 10:
        raise ValueError(f"--sigma must be in (0, 10), got {args.sigma}")
    settings = {**preset(args.preset), "seed": args.seed}
    if args.generations is not None:
        settings["generations"] = args.generations
    config = TrainConfig.from_dict(settings)
    result = evolve_direct(config, sigma=args.sigma, out=None if args.quiet else sys.stderr)
    write_json(args.out, result)
    print(f"direct encoding: {result['policy']['mean']:.3f} +- {result['policy']['std']:.3f} "
          f"(heuristic {result['heuristic']['mean']:.3f}); wrote {args.out}")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.direct")
