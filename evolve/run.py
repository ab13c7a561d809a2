"""A training run and its folder: config, log, checkpoints, the best policy, the final evaluation.

    RUN/config.json        the resolved TrainConfig
    RUN/environment.json   versions, machine and command the run was started with
    RUN/log.jsonl          one line per generation: fitness statistics, seconds, breeding
    RUN/checkpoint.json    population, RNG states and the next generation (every generation)
    RUN/best.json          the best ensemble so far (genomes: resolution-free)
    RUN/best_kernels.npz   its kernels at the run's resolution, one array per layer
    RUN/final.json         the final evaluation on fresh tasks, with the baselines

Everything is JSON or .npz without pickles, written atomically. A killed run resumes from
its checkpoint, losing at most the generation in progress, and ends bit-identical to a run
that was never interrupted (same seed, backend and device).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from evolve.config import TrainConfig
from evolve.cppn import CPPN
from evolve.ensemble import Ensemble
from evolve.evaluate import Evaluator, oracle, oracle_in_cells, random_policy
from evolve.ga import next_generation
from mjthread import Backend, make_backend, make_tasks
from mjthread.files import write_json, write_npz, write_text

CHECKPOINT_FORMAT = "evolve.checkpoint/1"
"""Tag of checkpoint.json."""
STREAMS = {"init": 0, "tasks": 1, "ga": 2, "final": 3}
"""Independent random streams of a run, spawned from its seed."""


class RunError(ValueError):
    """A run folder or its files cannot be used; the message names the file."""


def stream(seed: int, name: str) -> np.random.Generator:
    """The generator of one named stream of a run with this seed."""
    return np.random.default_rng(np.random.SeedSequence([seed, STREAMS[name]]))


class Run:
    """One run folder. `Run.create` starts a new one, `Run.open` an existing one."""

    def __init__(self, folder: Path, config: TrainConfig):
        self.folder = Path(folder)
        self.config = config

    @classmethod
    def create(cls, folder: str | Path, config: TrainConfig) -> "Run":
        folder = Path(folder)
        if (folder / "config.json").exists() or (folder / "checkpoint.json").exists():
            raise RunError(f"{folder} already holds a run: pass --resume to continue it, or choose another --out")
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunError(f"cannot create run folder {folder}: {exc.strerror or exc}") from None
        write_json(folder / "config.json", config.to_dict())
        write_json(folder / "environment.json", environment())
        return cls(folder, config)

    @classmethod
    def open(cls, folder: str | Path) -> "Run":
        folder = Path(folder)
        path = folder / "config.json"
        if not path.is_file():
            raise RunError(f"{folder} is not a run folder (no config.json)")
        return cls(folder, TrainConfig.from_dict(_read_json(path), where=str(path)))

    # ---- files -------------------------------------------------------------------------

    def checkpoint(self) -> dict | None:
        """The parsed checkpoint (population, rng states, generation), or None before the first."""
        path = self.folder / "checkpoint.json"
        if not path.exists():
            return None
        data = _read_json(path)
        if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
            raise RunError(f"{path} is not an evolve checkpoint")
        if data.get("config") != self.config.to_dict():
            raise RunError(f"{path} belongs to another run: its config differs from {self.folder / 'config.json'}")
        try:
            cppns = [CPPN.from_dict(c, f"{path}: cppns[{k}]") for k, c in enumerate(data["cppns"])]
            population = [Ensemble(tuple(cppns[i] for i in slots), self.config.architecture) for slots in data["population"]]
            generators = {name: _generator(state) for name, state in data["rng"].items()}
            generation = int(data["generation"])
        except (KeyError, TypeError, IndexError, ValueError) as exc:
            raise RunError(f"{path} is corrupt: {exc}") from None
        if len(population) != self.config.population or set(generators) != {"tasks", "ga"}:
            raise RunError(f"{path} is corrupt: wrong population size or random streams")
        return {"generation": generation, "population": population, "rng": generators}

    def best(self) -> Ensemble:
        """The best ensemble saved so far (best.json, else the checkpoint's elite)."""
        path = self.folder / "best.json"
        if path.is_file():
            try:
                return Ensemble.from_json(path.read_text())
            except ValueError as exc:
                raise RunError(f"{path}: {exc}") from None
        state = self.checkpoint()
        if state is None:
            raise RunError(f"{self.folder} has no checkpoint yet: train it first")
        return state["population"][0]

    def log(self) -> list[dict]:
        """The generation log entries."""
        path = self.folder / "log.jsonl"
        if not path.exists():
            return []
        try:
            return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        except json.JSONDecodeError as exc:
            raise RunError(f"{path} is corrupt: {exc}") from None

    def backend(self, name: str | None = None) -> Backend:
        """The run's backend, or another one by name (then with default options)."""
        if name is None or name == self.config.backend:
            return make_backend(self.config.backend, **self.config.backend_options)
        return make_backend(name)

    # ---- training ----------------------------------------------------------------------

    def train(self, *, out=sys.stderr) -> dict:
        """Evolve until config.generations, checkpointing every generation, then evaluate."""
        cfg = self.config
        backend = self.backend()
        evaluator = Evaluator(backend, resolution=cfg.resolution, device=cfg.device)
        state = self.checkpoint()
        if state is None:
            init = stream(cfg.seed, "init")
            population = [Ensemble.random(init, cfg.architecture, cfg.cppn_config) for _ in range(cfg.population)]
            generators, start = {"tasks": stream(cfg.seed, "tasks"), "ga": stream(cfg.seed, "ga")}, 0
        else:
            population, generators, start = state["population"], state["rng"], state["generation"]
        log = [entry for entry in self.log() if entry["generation"] < start]
        _progress(out, f"run {self.folder}: {cfg.backend} backend, {cfg.moves}-move tasks, population {cfg.population}, "
                       f"{cfg.tasks_per_generation} tasks/generation, seed {cfg.seed}"
                       + (f", resuming at generation {start}" if start else ""))
        for generation in range(start, cfg.generations):
            began = time.perf_counter()
            tasks = make_tasks(backend, cfg.tasks_per_generation, moves=cfg.moves, rng=generators["tasks"], threshold=cfg.threshold)
            failures = getattr(backend, "failures", 0)
            rollout = evaluator.rollout(population, tasks)
            fitness = rollout.fitness
            population, breeding = next_generation(population, fitness, generators["ga"], cfg.ga, cfg.cppn_config)
            seconds = time.perf_counter() - began
            entry = {
                "generation": generation, "best": float(fitness.min()), "mean": float(fitness.mean()),
                "median": float(np.median(fitness)), "worst": float(fitness.max()), "seconds": round(seconds, 3),
                "timings": {k: round(v, 3) for k, v in rollout.timings.items()},
                "simulated": rollout.simulated, "failed": getattr(backend, "failures", 0) - failures,
                "no_manipulation": float((rollout.nodes < 0).mean()),
                "mutations": {"modified": breeding.modified, "replaced": breeding.replaced, "copied": breeding.copied},
            }
            log.append(entry)
            self._save(generation + 1, population, generators, log)
            _progress(out, f"{_bar(generation + 1, cfg.generations)} gen {generation + 1:4d}/{cfg.generations}  best {entry['best']:.3f}  median {entry['median']:.3f}  "
                           f"mean {entry['mean']:.3f}  worst {entry['worst']:.3f}  {seconds:5.1f} s "
                           f"(cnn {rollout.timings['cnn']:.1f}, sim {rollout.timings['simulate']:.1f})")
        final = self.evaluate(population[0], backend, tasks=cfg.eval_tasks, seed=cfg.seed)
        final["training_seconds"] = round(sum(e["seconds"] for e in log), 1)
        write_json(self.folder / "final.json", final)
        _progress(out, format_evaluation(final))
        return final

    def _save(self, generation: int, population: list[Ensemble], generators: dict, log: list[dict]) -> None:
        cppns, index = [], {}
        slots = []
        for ensemble in population:
            row = []
            for cppn in ensemble.cppns:
                if cppn not in index:
                    index[cppn] = len(cppns)
                    cppns.append(cppn.to_dict())
                row.append(index[cppn])
            slots.append(row)
        write_json(self.folder / "checkpoint.json", {
            "format": CHECKPOINT_FORMAT, "generation": generation, "config": self.config.to_dict(),
            "rng": {name: g.bit_generator.state for name, g in generators.items()},
            "cppns": cppns, "population": slots,
        })
        write_text(self.folder / "log.jsonl", "".join(json.dumps(entry) + "\n" for entry in log))
        best = population[0]
        write_text(self.folder / "best.json", best.to_json())
        kernels = best.kernels(best.architecture.kernel_size_at(self.config.resolution))
        write_npz(self.folder / "best_kernels.npz", **{f"layer{k}": w for k, w in enumerate(kernels)})

    # ---- evaluation --------------------------------------------------------------------

    def evaluate(self, ensemble: Ensemble, backend: Backend, *, tasks: int, seed: int) -> dict:
        """Score `ensemble` on `tasks` fresh tasks (seeded) beside the baselines: a JSON-ready dict."""
        cfg = self.config
        began = time.perf_counter()
        batch = make_tasks(backend, tasks, moves=cfg.moves, rng=stream(seed, "final"), threshold=cfg.threshold)
        evaluator = Evaluator(backend, resolution=cfg.resolution, device=cfg.device)
        scores = evaluator.rollout([ensemble], batch).scores[0]
        baselines = {
            "random": random_policy(backend, batch, seed=seed, resolution=cfg.resolution),
            "oracle": oracle(backend, batch),
            "oracle_cells": oracle_in_cells(backend, batch, resolution=cfg.resolution),
        }
        every = {"policy": scores, **baselines}
        return {
            "backend": backend.name, "moves": cfg.moves, "tasks": tasks, "seed": seed,
            **{name: _summary(s) for name, s in every.items()},
            "no_manipulation": 1.0, "seconds": round(time.perf_counter() - began, 2),
            "scores": {name: [float(v) for v in s] for name, s in every.items()},
        }


def environment() -> dict:
    """Versions and machine a run was started with (for whoever has to trust its numbers)."""
    import platform

    import mujoco
    import torch

    return {
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": sys.argv, "python": platform.python_version(),
        "platform": platform.platform(), "cpus": os.cpu_count(), "numpy": np.__version__, "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(), "mujoco": mujoco.__version__,
    }


def format_evaluation(result: dict) -> str:
    """A short table of an evaluation dict."""
    lines = [f"evaluation on {result['tasks']} fresh {result['moves']}-move tasks ({result['backend']} backend, "
             f"seed {result['seed']}); score 0 = solved, 1 = unchanged:"]
    for name in ("policy", "random", "oracle", "oracle_cells"):
        s = result[name]
        lines.append(f"  {name:13s} {s['mean']:.3f} +- {s['std']:.3f}  (median {s['median']:.3f})")
    return "\n".join(lines)


def _summary(scores: np.ndarray) -> dict:
    return {"mean": float(np.mean(scores)), "std": float(np.std(scores)), "median": float(np.median(scores))}


def _generator(state: dict) -> np.random.Generator:
    if state.get("bit_generator") not in ("PCG64", "PCG64DXSM", "Philox", "SFC64", "MT19937"):
        raise ValueError(f"unknown bit generator {state.get('bit_generator')!r}")
    bit_generator = getattr(np.random, state["bit_generator"])()
    bit_generator.state = state
    return np.random.Generator(bit_generator)


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except OSError as exc:
        raise RunError(f"cannot read {path}: {exc.strerror or exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RunError(f"{path} is corrupt (not JSON): {exc}") from None


def _bar(done: int, total: int, width: int = 20) -> str:
    filled = int(round(width * done / total))
    return "[" + "#" * filled + "." * (width - filled) + "]"


def _progress(out, text: str) -> None:
    if out is not None:
        print(text, file=out, flush=True)
