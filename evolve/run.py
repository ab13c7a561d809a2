"""A training run and its folder: config, log, checkpoints, the best policy, the final evaluation.

    RUN/config.json        the resolved TrainConfig
    RUN/environment.json   versions, machine and command the run was started with (and each resume's)
    RUN/log.jsonl          one line per generation: fitness statistics, seconds, breeding
    RUN/checkpoint.json    population, RNG states and the next generation (every generation)
    RUN/start.json         with init_from: the run whose last population it started from
    RUN/best.json          the best ensemble so far (genomes: resolution-free)
    RUN/best_kernels.npz   its kernels at the run's resolution, one array per layer
    RUN/final.json         the final evaluation on fresh tasks, with the baselines (and, with
                           select_tasks, how the final policy was chosen)

Everything is JSON or .npz without pickles, written atomically. A killed run resumes from
its checkpoint, losing at most the generation in progress, and ends bit-identical to a run
that was never interrupted (same seed, backend and device).
"""

from __future__ import annotations

import dataclasses
import fcntl
import functools
import json
import os
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import torch

from evolve.config import TrainConfig
from evolve.cppn import CPPN
from evolve.ensemble import Ensemble
from evolve.evaluate import Evaluator
from evolve.executors import ExecutorError, LocalExecutor
from evolve.ga import next_generation, rank
from evolve.lamarck import tune_population
from evolve.progress import Reporter
from evolve.scoring import SUMMARY_KEYS, config_backend, config_evaluator, episode_fitness, evaluate_ensemble, stream
from evolve.threads import ThreadGovernor
from mjthread import Backend, make_backend, make_tasks, provenance, validate
from mjthread.files import read_json, regular_file, write_json, write_npz, write_text

LOG_KEYS = ("generation", "best", "mean", "median", "worst", "seconds")
"""Numeric fields every log.jsonl line holds."""
CHECKPOINT_FORMAT = "evolve.checkpoint/1"
"""Tag of checkpoint.json."""
class RunError(ValueError):
    """A run folder or its files cannot be used; the message names the file."""


_read_json = functools.partial(read_json, error=RunError)


LOCK = ".lock"
"""The run folder's lock file (it holds the pid of the process writing there)."""
_LOCKS: dict[Path, int] = {}
"""The run folders this process holds the lock of: folder -> the lock file's descriptor."""


class Run:
    """One run folder. `Run.create` starts a new one, `Run.open` an existing one."""

    def __init__(self, folder: str | Path, config: TrainConfig):
        if not isinstance(config, TrainConfig):
            raise RunError(f"config must be a TrainConfig (TrainConfig.from_dict makes one), got {type(config).__name__}")
        self.folder = _folder(folder)
        self.config = config

    @classmethod
    def create(cls, folder: str | Path, config: TrainConfig) -> "Run":
        """A new run folder for `config`; everything is checked before the first file is written."""
        if not isinstance(config, TrainConfig):
            raise RunError(f"config must be a TrainConfig (TrainConfig.from_dict makes one), got {type(config).__name__}")
        folder = _folder(folder)
        if (folder / "config.json").exists() or (folder / "checkpoint.json").exists():
            raise RunError(f"{folder} already holds a run: pass --resume to continue it, or choose another --out")
        if folder.exists() and not folder.is_dir():
            raise RunError(f"--out {folder} is a file, not a folder")
        check_runnable(config)
        environment_record = {"run_id": uuid.uuid4().hex, **environment()}
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunError(f"cannot create run folder {folder}: {exc.strerror or exc}") from None
        run = cls(folder, config)
        run.lock()  # before the second look: two processes creating one run race to here
        try:
            if (folder / "config.json").exists():
                raise RunError(f"{folder} already holds a run: pass --resume to continue it, or choose another --out")
            write_json(folder / "config.json", config.to_dict())
            write_json(folder / "environment.json", environment_record)
            if config.init_from:
                write_json(folder / "start.json", start_record(config.init_from))
        finally:
            run.unlock()
        return run

    @classmethod
    def open(cls, folder: str | Path) -> "Run":
        folder = _folder(folder)
        path = folder / "config.json"
        if not path.is_file():
            raise RunError(f"{folder} is not a run folder (no config.json)")
        return cls(folder, TrainConfig.from_dict(_read_json(path), where=str(path)))

    # ---- files -------------------------------------------------------------------------

    @functools.cached_property
    def identity(self) -> str | None:
        """The run's identity (environment.json's run_id, made with the folder), which its checkpoint, log
        lines and final.json carry; None for a folder made before runs had one."""
        return recorded_environment(self.folder).get("run_id")

    def _same_run(self, record: dict, path: Path) -> None:
        """RunError unless `record` (of `path`) carries this run's identity (or either has none)."""
        theirs = record.get("run_id") if isinstance(record, dict) else None
        if theirs is not None and self.identity is not None and theirs != self.identity:
            raise RunError(f"{path} belongs to another run (run_id {str(theirs)[:80]!r}, "
                           f"this folder's is {self.identity!r} in {self.folder / 'environment.json'})")

    def _stamp(self) -> dict:
        """The identity field every file of this run carries ({} for a folder without one)."""
        return {"run_id": self.identity} if self.identity else {}

    def checkpoint(self) -> dict | None:
        """The parsed checkpoint (population, rng states, generation), or None before the first."""
        path = self.folder / "checkpoint.json"
        if not path.exists():
            return None
        data = _read_json(path)
        if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
            raise RunError(f"{path} is not an evolve checkpoint")
        self._same_run(data, path)
        try:  # through TrainConfig, so that fields added since the checkpoint was written take their defaults
            theirs = TrainConfig.from_dict(data["config"]).to_dict() if isinstance(data.get("config"), dict) else None
        except ValueError:
            theirs = None
        fixed = lambda config: {k: v for k, v in config.items() if k != "generations"}  # what a resume may not change
        if theirs is None or fixed(theirs) != fixed(self.config.to_dict()):
            raise RunError(f"{path} belongs to another run: its config differs from {self.folder / 'config.json'}")
        try:
            cppns = [CPPN.from_dict(c, f"{path}: cppns[{k}]") for k, c in enumerate(data["cppns"])]
            population = [self._ensemble(slots, cppns) for slots in data["population"]]
            champions = [(int(c["generation"]), self._ensemble(c["slots"], cppns)) for c in data.get("champions", [])]
            generators = {name: _generator(state) for name, state in data["rng"].items()}
            generation = validate.integer(data["generation"], "generation", 0, self.config.generations)
            memory = np.array(data.get("memory", np.zeros((2, self.config.population)).tolist()), dtype=np.float64)
        except (KeyError, TypeError, IndexError, ValueError, AttributeError) as exc:
            raise RunError(f"{path} is corrupt: {'missing ' if isinstance(exc, KeyError) else ''}{exc}") from None
        streams = {"tasks", "ga"} | ({"lamarck"} if self.config.lamarck_config.steps else set())
        if len(population) != self.config.population or set(generators) != streams:
            raise RunError(f"{path} is corrupt: wrong population size or random streams")
        if memory.shape != (2, self.config.population) or not np.isfinite(memory).all():
            raise RunError(f"{path} is corrupt: memory must be 2 rows of {self.config.population} finite numbers")
        return {"generation": generation, "population": population, "rng": generators, "memory": memory,
                "champions": champions}

    def _ensemble(self, slots, cppns: list[CPPN]) -> Ensemble:
        """The ensemble of one checkpoint row (CPPN indices)."""
        if not isinstance(slots, list) or any(isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(cppns) for i in slots):
            raise ValueError(f"an ensemble row must list CPPN indices in 0..{len(cppns) - 1}")
        return Ensemble(tuple(cppns[i] for i in slots), self.config.architecture)

    def best(self) -> Ensemble:
        """The best ensemble saved so far (best.json, else the checkpoint's elite)."""
        path = self.folder / "best.json"
        if path.exists() or path.is_symlink():
            try:
                return Ensemble.from_json(regular_file(path, error=RunError).read_text())
            except RunError:
                raise
            except (ValueError, OSError) as exc:
                raise RunError(f"{path}: {exc}") from None
        state = self.checkpoint()
        if state is None:
            raise RunError(f"{self.folder} has no checkpoint yet: train it first")
        return state["population"][0]

    def log(self, generations: int | None = None) -> list[dict]:
        """The generation log entries; with `generations`, checked to hold each of the first that many."""
        generations = None if generations is None else validate.integer(generations, "generations", 0, 10**7)
        path = self.folder / "log.jsonl"
        if not path.exists() and not generations:
            return []
        entries = []
        try:
            lines = regular_file(path, error=RunError).read_text().splitlines()
        except (OSError, UnicodeDecodeError) as exc:
            raise RunError(f"cannot read {path}: {exc}") from None
        for number, line in enumerate(lines, 1):
            if not line.strip():
                continue
            try:
                entry = json.loads(line)
            except json.JSONDecodeError as exc:
                raise RunError(f"{path} line {number} is corrupt: {exc}") from None
            self._same_run(entry, path)
            if not isinstance(entry, dict) or not all(isinstance(entry.get(k), (int, float)) and not isinstance(entry.get(k), bool)
                                                       and np.isfinite(entry[k]) for k in LOG_KEYS) or entry["generation"] != len(entries):
                raise RunError(f"{path} line {number} is not generation {len(entries)}'s entry (finite {', '.join(LOG_KEYS)})")
            entries.append(entry)
        if generations and len(entries) < generations:
            raise RunError(f"{path} lacks generations of the first {generations} the run has trained: the log is incomplete")
        return entries

    def check_kernels(self) -> None:
        """best_kernels.npz, if there, holds one (out, in, k, k) array per layer at the run's resolution."""
        path, arch = self.folder / "best_kernels.npz", self.config.architecture
        if not path.exists():
            return
        k = arch.kernel_size_at(self.config.resolution)
        try:
            with np.load(regular_file(path, error=RunError), allow_pickle=False) as data:
                shapes = {name: (data[name].shape, data[name].dtype.kind == "f" and bool(np.isfinite(data[name]).all())) for name in data.files}
        except (OSError, ValueError, EOFError, TypeError) as exc:
            raise RunError(f"{path} is corrupt (not an .npz of arrays): {exc}") from None
        if shapes != {f"layer{n}": ((o, i, k, k), True) for n, (i, o) in enumerate(arch.layers)}:
            raise RunError(f"{path} does not hold this run's kernels (one finite real (out, in, {k}, {k}) array per layer)")

    def final(self) -> dict | None:
        """The final evaluation (final.json), checked to hold per-task scores; None before it exists."""
        path = self.folder / "final.json"
        if not path.exists():
            return None
        data, cfg = _read_json(path), self.config
        self._same_run(data, path)
        try:
            provenance.evaluation(data, data["scores"], SUMMARY_KEYS, required=("tasks", "policy", "backend", "moves"), scored=True)
            validate.agrees({"goals": "moves", "actions": 0, **data}, {k: getattr(cfg, k) for k in ("backend", "moves", "goals", "actions")}, "config.json")
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise RunError(f"{path} is not this run's final evaluation: {'missing ' if isinstance(exc, KeyError) else ''}{exc}") from None
        return data

    def backend(self, name: str | None = None) -> Backend:
        """The run's backend, or another one by name (then with default options)."""
        return config_backend(self.config, name)

    def evaluator(self, backend: Backend) -> Evaluator:
        """An evaluator with the run's resolution, device and policy options."""
        return config_evaluator(self.config, backend)

    def _record_resume(self, generation: int) -> None:
        """Add this machine to environment.json's `resumed` list: a run resumed on another CPU
        may drift from one trained in one go (docs/runs.md)."""
        record = recorded_environment(self.folder)
        record.setdefault("resumed", []).append({"generation": generation, **environment()})
        write_json(self.folder / "environment.json", record)

    def lock(self) -> None:
        """Hold the folder's lock (RUN/.lock, an advisory lock the kernel drops when this process dies) until
        `unlock` or the end of `train`: one process writes to a run folder at a time. RunError naming the
        folder and the holder's pid when another process holds it."""
        key = self.folder.resolve()
        if key in _LOCKS:
            return
        try:
            fd = os.open(self.folder / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise RunError(f"cannot lock run folder {self.folder}: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise RunError(f"{self.folder} is in use by another process (pid {holder}): one run writes to a folder at a time") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        _LOCKS[key] = fd

    def unlock(self) -> None:
        """Let go of the folder's lock (see `lock`)."""
        fd = _LOCKS.pop(self.folder.resolve(), None)
        if fd is not None:
            os.close(fd)

    # ---- training ----------------------------------------------------------------------

    def train(self, *, out=sys.stderr, executor=None, threads: int | None = None, reporter: Reporter | None = None) -> dict:
        """Evolve until config.generations, checkpointing every generation, then evaluate, holding the
        folder's lock throughout (`lock`).

        executor: where each generation is evaluated (`evolve.executors`; default here).
        threads: torch threads in this process; None follows the load (`evolve.threads`) unless
        OMP_NUM_THREADS pins them (results do not depend on threads).
        reporter: where progress goes (default a `Reporter` printing to `out`; None for `out` prints nothing).
        """
        validate.has(out, "out", ("write",), "a text stream such as sys.stderr")
        validate.has(executor, "executor", ("rollout",), "an executor of evolve.executors")
        validate.has(reporter, "reporter", ("started", "generation", "chose", "finished"), "a Reporter")
        if not (self.folder / "config.json").is_file():
            raise RunError(f"{self.folder} is not a run folder (no config.json): Run.create makes one")
        held = self.folder.resolve() in _LOCKS  # by a resume that checked the folder first
        self.lock()
        try:
            return self._train(reporter or Reporter(out), executor, threads)
        finally:
            if not held:
                self.unlock()

    def _train(self, reporter: Reporter, executor, threads) -> dict:
        cfg = self.config
        backend = self.backend()
        executor = executor or LocalExecutor(self.evaluator(backend))
        state = self._starting_state()
        reporter.started(self, state.generation)
        if threads is not None:
            torch.set_num_threads(validate.integer(threads, "threads", 1, 1024))
        governor = ThreadGovernor() if threads is None and "OMP_NUM_THREADS" not in os.environ \
            and isinstance(executor, LocalExecutor) else None
        while state.generation < cfg.generations:
            if governor is not None:  # torch's threads follow the load (results do not depend on them)
                torch.set_num_threads(governor.threads())
            state, entry = self._generation(state, backend, executor)
            self._save(state)
            reporter.generation(entry, cfg.generations)
        return self._finish(state, backend, executor, reporter)

    def _starting_state(self) -> Training:
        """Where training starts: the checkpoint's state, else a random population (or init_from's) at generation 0."""
        cfg, checkpoint = self.config, self.checkpoint()
        if (self.folder / "final.json").is_file() and (checkpoint is None or checkpoint["generation"] >= cfg.generations):
            raise RunError(f"{self.folder} has finished training (final.json): nothing to train; extend generations to go on")
        if checkpoint is None:
            if cfg.init_from:
                population = starting_population(cfg)
            else:
                init = stream(cfg.seed, "init")
                population = [Ensemble.random(init, cfg.architecture, cfg.cppn_config) for _ in range(cfg.population)]
            generators = {"tasks": stream(cfg.seed, "tasks"), "ga": stream(cfg.seed, "ga"),
                          **({"lamarck": stream(cfg.seed, "lamarck")} if cfg.lamarck_config.steps else {})}
            return Training(0, population, generators, np.zeros((2, cfg.population)), [], [])
        start = checkpoint["generation"]
        if start < cfg.generations:
            self._record_resume(start)
        return Training(start, checkpoint["population"], checkpoint["rng"], checkpoint["memory"],
                        [c for c in checkpoint["champions"] if c[0] < start],
                        [entry for entry in self.log(start) if entry["generation"] < start])

    def _generation(self, state: Training, backend: Backend, executor) -> tuple[Training, dict]:
        """One generation from `state`: its tasks, the rollout, fitness, breeding, champions and Lamarckian
        tuning; the state after it and its log entry."""
        cfg, generation, generators = self.config, state.generation, state.generators
        began = time.perf_counter()
        tasks = make_tasks(backend, cfg.tasks_per_generation, moves=cfg.moves, rng=generators["tasks"], threshold=cfg.threshold,
                           goals=cfg.goals, shapes=cfg.shapes, physics=getattr(executor, "physics", None))
        drawn = time.perf_counter()
        try:
            rollout = executor.rollout(state.population, tasks)
        except ExecutorError as exc:
            raise RunError(f"{exc}; {self.folder} keeps its checkpoint after generation {generation}: "
                           f"continue with --resume") from None
        played = time.perf_counter()
        fitness = episode_fitness(cfg, rollout)
        selection, memory = self._selection(fitness, rollout, state.memory)
        migrate = cfg.migration_every > 0 and (generation + 1) % cfg.migration_every == 0
        population, breeding = next_generation(state.population, selection, generators["ga"], cfg.ga, cfg.cppn_config,
                                               migrate=migrate)
        champions = state.champions
        if cfg.select_tasks and (not champions or champions[-1][1] != population[0]):
            champions = [*champions, (generation, population[0])]
        tuning = None
        if cfg.lamarck_config.steps:
            population, tuning = tune_population(population, backend, generators["lamarck"], cfg.lamarck_config,
                                                 cfg.policy_config, moves=cfg.moves, resolution=cfg.resolution,
                                                 threshold=cfg.threshold)
        seconds = time.perf_counter() - began
        serial = {"tasks": drawn - began, "breed": seconds - (played - began)}  # in this process, whatever the executor
        entry = self._log_entry(generation, fitness, rollout, breeding, tuning, seconds, serial)
        return Training(generation + 1, population, generators, memory, champions, [*state.log, entry]), entry

    def _selection(self, fitness: np.ndarray, rollout, memory: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the GA ranks on (fitness, clipped with fitness_clip, averaged with the elite's record with
        elite_memory) and the elite's record after this generation."""
        cfg = self.config
        selection = rollout.scores.clip(max=cfg.fitness_clip).mean(axis=1) if cfg.fitness_clip else fitness
        if not cfg.elite_memory:
            return selection, memory
        memory = memory + np.stack([selection, np.ones_like(selection)])  # an elite's sum and count of scores
        selection = memory[0] / memory[1]
        kept = rank(selection)[: cfg.ga.elite_count]
        return selection, np.concatenate([memory[:, kept], np.zeros((2, cfg.population - kept.size))], axis=1)

    def _log_entry(self, generation: int, fitness: np.ndarray, rollout, breeding, tuning, seconds: float, serial: dict) -> dict:
        """log.jsonl's line for one generation."""
        timings = {**{k: round(v, 3) for k, v in rollout.timings.items()}, **{k: round(v, 3) for k, v in serial.items()},
                   "serial_share": round(sum(serial.values()) / seconds, 3) if seconds > 0 else 0.0}
        entry = {**self._stamp(), "generation": generation, "best": float(fitness.min()), "mean": float(fitness.mean()),
                 "median": float(np.median(fitness)), "worst": float(fitness.max()), "seconds": round(seconds, 3),
                 "timings": timings, "simulated": rollout.simulated, "failed": rollout.failed,
                 "no_manipulation": float((rollout.nodes < 0).mean()),
                 "mutations": {"modified": breeding.modified, "replaced": breeding.replaced, "copied": breeding.copied}}
        if self.config.islands > 1:
            entry["island_best"] = [float(f) for f in fitness.reshape(self.config.islands, -1).min(axis=1)]
        if tuning:
            entry["lamarck"] = tuning
        return entry

    def _finish(self, state: Training, backend: Backend, executor, reporter: Reporter) -> dict:
        """The final policy (the last best, or with select_tasks the best champion on held-out tasks), its
        best files, and its final evaluation written to final.json."""
        cfg = self.config
        chosen, selection = state.population[0], None
        if cfg.select_tasks:
            chosen, selection = self._select(state.champions, backend, executor)
            reporter.chose(selection)
        self._write_best(chosen)  # again: a resume after a kill here finds best.json whole, whatever became of it
        final = evaluate_ensemble(cfg, chosen, backend, tasks=cfg.eval_tasks, seed=cfg.seed,
                                  compare=state.population[0] if selection else None)
        if selection:
            final["selection"] = {**selection, "last_best": final.pop("compare")}
        final["training_seconds"] = round(sum(e["seconds"] for e in state.log), 1)
        write_json(self.folder / "final.json", {**self._stamp(), **final})
        reporter.finished(final)
        return final

    def _select(self, champions: list[tuple[int, Ensemble]], backend: Backend, executor) -> tuple[Ensemble, dict]:
        """The distinct champion of generations >= generations // 2 that scores best on
        `select_tasks` held-out tasks (stream "select", apart from the training and final tasks),
        and the record of the choice. `champions`: (generation, the best after it) where the best
        changed, in order; a champion counts from where it first led."""
        cfg = self.config
        since = cfg.generations // 2
        candidates, seen = [], set()
        ends = [g - 1 for g, _ in champions[1:]] + [cfg.generations - 1]
        for (generation, ensemble), end in zip(champions, ends):
            if end >= since and ensemble not in seen:
                candidates.append((generation, ensemble))
                seen.add(ensemble)
        tasks = make_tasks(backend, cfg.select_tasks, moves=cfg.moves, rng=stream(cfg.seed, "select"), threshold=cfg.threshold,
                           goals=cfg.goals, shapes=cfg.shapes, physics=getattr(executor, "physics", None))
        fitness = episode_fitness(cfg, executor.rollout([e for _, e in candidates], tasks))
        best = int(rank(fitness)[0])
        return candidates[best][1], {
            "tasks": cfg.select_tasks, "since_generation": since, "chosen_generation": candidates[best][0],
            "candidates": [{"generation": g, "score": float(f)} for (g, _), f in zip(candidates, fitness)],
        }

    def _write_best(self, best: Ensemble) -> None:
        write_text(self.folder / "best.json", best.to_json())
        kernels = best.kernels(best.architecture.kernel_size_at(self.config.resolution))
        write_npz(self.folder / "best_kernels.npz", **{f"layer{k}": w for k, w in enumerate(kernels)})

    def _save(self, state: Training) -> None:
        """Write `state` (after state.generation generations). checkpoint.json goes last: it is the
        commit point. A kill before it leaves the previous checkpoint, and resuming from it
        redoes the generation, rewriting the log's last line and the best files identically."""
        cppns, index = [], {}

        def row(ensemble: Ensemble) -> list[int]:
            for cppn in ensemble.cppns:
                if cppn not in index:
                    index[cppn] = len(cppns)
                    cppns.append(cppn.to_dict())
            return [index[cppn] for cppn in ensemble.cppns]

        slots = [row(ensemble) for ensemble in state.population]
        hall = [{"generation": g, "slots": row(ensemble)} for g, ensemble in state.champions]
        write_text(self.folder / "log.jsonl", "".join(json.dumps(entry) + "\n" for entry in state.log))
        self._write_best(state.population[0])
        checkpoint = {"format": CHECKPOINT_FORMAT, **self._stamp(), "generation": state.generation, "config": self.config.to_dict(),
                      "rng": {name: g.bit_generator.state for name, g in state.generators.items()},
                      "cppns": cppns, "population": slots, "memory": state.memory.tolist()}
        if hall:
            checkpoint["champions"] = hall
        write_json(self.folder / "checkpoint.json", checkpoint)


@dataclasses.dataclass(frozen=True)
class Training:
    """Where a run stands between generations: what checkpoint.json holds, and the log so far."""

    generation: int
    """Generations done."""
    population: list
    """The population the next generation evaluates, (population,) ensembles, best first."""
    generators: dict
    """The random streams the generations draw from (tasks, ga, lamarck), advanced in place."""
    memory: np.ndarray
    """With elite_memory, the elite's record: (2, population) sums and counts of its scores."""
    champions: list
    """With select_tasks, (generation, the best after it) wherever the best changed."""
    log: list
    """The log entries so far, one per generation."""


def check_runnable(config: TrainConfig, *, starting: bool = True) -> None:
    """Everything a run needs that the config alone cannot check: the backend, a threshold some
    task exceeds, the device and, for a run not yet started (`starting`), the run in init_from.

    Raises a ValueError naming the option; writes nothing.
    """
    from evolve.policy import torch_device

    backend = make_backend(config.backend, **config.backend_options)
    try:
        make_tasks(backend, 1, moves=config.moves, rng=np.random.default_rng(0), threshold=config.threshold, goals=config.goals, shapes=config.shapes)
    finally:
        backend.close()
    try:
        torch_device(config.device)
    except ValueError as exc:
        raise RunError(str(exc)) from None  # torch_device's message starts with "device"
    if starting and config.init_from:
        starting_population(config)


def starting_population(config: TrainConfig) -> list[Ensemble]:
    """The last population of the finished run in `config.init_from`, (population,) ensembles,
    best first; RunError naming init_from where that run is missing, unfinished or of another
    size or network."""
    try:
        source = Run.open(config.init_from)
        state = source.checkpoint()
    except RunError as exc:
        raise RunError(f"init_from: {exc}") from None
    if state is None or not (source.folder / "final.json").is_file():
        raise RunError(f"init_from: {config.init_from} has not finished training (no final.json): train it first")
    if source.config.population != config.population or source.config.architecture != config.architecture:
        raise RunError(f"init_from: {config.init_from} evolved {source.config.population} networks of layers "
                       f"{[list(layer) for layer in source.config.layers]}, kernel {source.config.kernel_size}; this run needs "
                       f"{config.population} of layers {[list(layer) for layer in config.layers]}, kernel {config.kernel_size}")
    return state["population"]


def start_record(source: str | Path) -> dict:
    """What a run started from (`init_from`): the source's folder, config, final scores and the
    SHA-256 of its checkpoint, so that a retrained source can be told apart."""
    import hashlib

    source = Path(source)
    final = _read_json(source / "final.json")
    return {"init_from": str(source), "checkpoint_sha256": hashlib.sha256((source / "checkpoint.json").read_bytes()).hexdigest(),
            "config": _read_json(source / "config.json"), "scores": {k: final[k] for k in final.get("scores", {}) if k in final}}


def recorded_environment(folder: str | Path) -> dict:
    """A run folder's environment.json (versions, machine, command, resumes), its fields checked; {} if absent."""
    path = Path(folder) / "environment.json"
    return provenance.check(_read_json(path), str(path)) if path.is_file() else {}


def machines(folder: str | Path) -> list[str]:
    """The CPUs a run folder was trained on: where it started, then each resume's (repeats dropped)."""
    record = recorded_environment(folder)
    return list(dict.fromkeys(r.get("cpu") or "unknown" for r in [record, *record.get("resumed", [])])) if record else []


def environment() -> dict:
    """Versions and machine a run was started with (`mjthread.provenance`), torch's threads included."""
    return provenance.record(torch=torch.__version__, torch_threads=torch.get_num_threads(),
                             threads_follow_load="OMP_NUM_THREADS" not in os.environ)


def _generator(state: dict) -> np.random.Generator:
    if state.get("bit_generator") != "PCG64":  # what `stream` makes
        raise ValueError(f"unknown bit generator {state.get('bit_generator')!r} (a run's streams are PCG64)")
    if not _integers({k: v for k, v in state.items() if k != "bit_generator"}) or state.get("has_uint32", 0) not in (0, 1):
        raise ValueError("a random generator's state must hold integers only (has_uint32 0 or 1)")
    bit_generator = getattr(np.random, state["bit_generator"])()
    try:
        bit_generator.state = state
    except (OverflowError, TypeError, ValueError, KeyError) as exc:
        raise ValueError(f"a random generator's state is not one numpy can hold: {exc}") from None
    if bit_generator.state != state:  # numpy wraps out-of-range and truncates fractional numbers silently
        raise ValueError("a random generator's state is out of range or not made of integers")
    return np.random.Generator(bit_generator)


def _integers(value) -> bool:
    """Whether every leaf of a generator state (dicts and lists) is an int, not a bool."""
    if isinstance(value, dict):
        return all(_integers(v) for v in value.values())
    if isinstance(value, list):
        return all(_integers(v) for v in value)
    return isinstance(value, int) and not isinstance(value, bool)


def _folder(folder) -> Path:
    """A run folder's path; RunError for an empty one or one that is not a path."""
    if not isinstance(folder, (str, os.PathLike)) or not str(folder) or "\0" in str(folder):
        raise RunError(f"the run folder must be a non-empty path without NUL bytes, got {folder!r}")
    return Path(folder)
