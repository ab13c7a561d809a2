"""Where a generation is evaluated: in this process, in a pool of local worker processes, or on Ray.

An executor plays a population on a batch of tasks and returns the same `Rollout` as
`Evaluator.rollout`. Work splits by individuals only (each chunk plays all tasks), so the
fitness is bit-identical for every executor and worker count: the evaluation draws no random
numbers, and a chunk of individuals computes exactly the numbers it would in the whole
population. Each worker builds its own backend and evaluator once, from an `EvaluatorSpec`.
Pool executors also run the physics of the generation's goals (`physics`, for
`make_tasks(physics=...)`) split by rows; the random draws stay in the parent.

Faults: a chunk whose worker dies, raises or runs past `timeout` seconds is retried (on a
fresh worker) up to `retries` times; the generation's result is the same as without the
failure. A chunk that keeps failing raises `ExecutorError`, and the run stops before it
saves the generation, so `--resume` starts again from the last checkpoint.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import multiprocessing
from typing import Sequence

import numpy as np

from evolve.ensemble import Ensemble
from evolve.evaluate import Evaluator, Rollout
from evolve.policy import PolicyConfig
from evolve.presets import EXECUTORS, MIN_TIMEOUT
from mjthread import Tasks, make_backend, validate



class ExecutorError(RuntimeError):
    """A chunk of the evaluation failed on every try."""


@dataclasses.dataclass(frozen=True)
class EvaluatorSpec:
    """Everything a worker needs to build the run's evaluator."""

    backend: str
    """Backend name."""
    backend_options: dict
    """Backend constructor options."""
    resolution: int = 48
    """Cells per side of the CNN's maps."""
    device: str = "cpu"
    """Torch device of the CNN."""
    policy: PolicyConfig = PolicyConfig()
    """Input maps, activation and decoding of the policy."""
    threads: int = 1
    """Torch threads per worker."""
    actions: int = 0
    """Actions per episode (0: as many as each task's moves)."""

    def build(self) -> Evaluator:
        return Evaluator(make_backend(self.backend, **self.backend_options), resolution=self.resolution,
                         device=self.device, policy=self.policy, actions=self.actions)


class LocalExecutor:
    """Evaluates in this process (the default)."""

    workers = 1
    physics = None
    """make_tasks simulates the goals with the run's own backend."""

    def __init__(self, evaluator: Evaluator):
        self.evaluator = evaluator

    def rollout(self, population: Sequence[Ensemble], tasks: Tasks) -> Rollout:
        return self.evaluator.rollout(population, tasks)

    def close(self) -> None:
        pass


def chunks(count: int, pieces: int) -> list[slice]:
    """`count` individuals in at most `pieces` contiguous, nearly equal slices."""
    bounds = np.linspace(0, count, min(count, pieces) + 1).round().astype(int)
    return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]


def merge_rollouts(parts: Sequence[Rollout]) -> Rollout:
    """One rollout from the rollouts of consecutive chunks of individuals (timings: summed over workers)."""
    timings = {k: sum(p.timings.get(k, 0.0) for p in parts) for k in parts[0].timings}
    return Rollout(scores=np.concatenate([p.scores for p in parts]),
                   states=[np.concatenate(s) for s in zip(*(p.states for p in parts))],
                   nodes=np.concatenate([p.nodes for p in parts]), targets=np.concatenate([p.targets for p in parts]),
                   maps=[], simulated=sum(p.simulated for p in parts), timings=timings,
                   failed=sum(p.failed for p in parts))


def worker_physics(executor) -> "WorkerPhysics | None":
    """The goals' physics on the executor's workers, except on the kinematic thread (cheaper here than shipped)."""
    return None if executor.spec.backend == "kinematic" else WorkerPhysics(executor)


class WorkerPhysics:
    """A backend's `settle` and `apply` with the rows split across an executor's workers (each
    row's physics depends on that row alone, so the states are the same as in one process)."""

    def __init__(self, executor):
        self.executor = executor

    def settle(self, states: np.ndarray) -> np.ndarray:
        return self._split("settle", states)

    def apply(self, states: np.ndarray, node: np.ndarray, target: np.ndarray) -> np.ndarray:
        return self._split("apply", states, node, target)

    def _split(self, method: str, *arrays: np.ndarray) -> np.ndarray:
        pieces = chunks(len(arrays[0]), self.executor.workers)
        return np.concatenate(self.executor.run(method, [tuple(a[p] for a in arrays) for p in pieces],
                                                [f"goal rows {p.start}..{p.stop - 1}" for p in pieces]))


_worker: dict = {}


def _on_worker(spec: EvaluatorSpec, method: str, *args):
    """A worker's job: the evaluator's `rollout` or its backend's `settle` or `apply` of `args`,
    with the evaluator built once per process (and spec)."""
    if _worker.get("spec") != spec:
        import torch

        torch.set_num_threads(spec.threads)
        _worker.update(spec=spec, evaluator=spec.build())
    evaluator = _worker["evaluator"]
    return evaluator.rollout(*args) if method == "rollout" else getattr(evaluator.backend, method)(*args)


class ProcessExecutor:
    """A pool of local worker processes (spawned, each with its own backend and torch threads)."""

    def __init__(self, spec: EvaluatorSpec, workers: int, *, timeout: float = 600.0, retries: int = 2):
        workers = validate.integer(workers, "--workers", 1, 10**6)
        self.spec, self.workers, self.timeout, self.retries = spec, workers, timeout, retries
        self.physics = worker_physics(self)
        self._pool = None

    def _fresh_pool(self):
        self._stop_pool()
        self._pool = concurrent.futures.ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"))

    def _stop_pool(self):
        if self._pool is not None:
            for process in list(getattr(self._pool, "_processes", {}).values()):
                process.kill()  # a hung worker would otherwise keep the pool's shutdown waiting
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def rollout(self, population: Sequence[Ensemble], tasks: Tasks) -> Rollout:
        pieces = chunks(len(population), self.workers)
        return merge_rollouts(self.run("rollout", [(population[p], tasks) for p in pieces],
                                [f"evaluation chunk {k} (individuals {p.start}..{p.stop - 1})" for k, p in enumerate(pieces)]))

    def run(self, method: str, jobs: list[tuple], labels: list[str]) -> list:
        """`_on_worker(spec, method, *job)` of each job, in order, retried as the module says."""
        results: dict[int, object] = {}
        tries = dict.fromkeys(range(len(jobs)), 0)
        errors: dict[int, str] = {}
        while len(results) < len(jobs):
            if self._pool is None:
                self._fresh_pool()
            pending = {self._pool.submit(_on_worker, self.spec, method, *jobs[k]): k for k in range(len(jobs)) if k not in results}
            done, late = concurrent.futures.wait(pending, timeout=self.timeout)
            broken = bool(late)
            for future in done:
                k = pending[future]
                try:
                    results[k] = future.result()
                except Exception as exc:  # a dead worker breaks the whole pool: every unfinished job is retried
                    errors[k] = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
                    broken = True
            for future in late:
                errors[pending[future]] = f"no result within {self.timeout:g} s (--chunk-timeout)"
            for k in set(pending.values()) - set(results):
                tries[k] += 1
                if tries[k] > self.retries:
                    self._stop_pool()
                    raise ExecutorError(f"{labels[k]} failed {tries[k]} times, last: {errors.get(k, 'worker lost')}")
            if broken:
                self._stop_pool()
        return [results[k] for k in range(len(jobs))]

    def close(self) -> None:
        self._stop_pool()


class RayExecutor:
    """Ray tasks, on a running cluster (`address`) or on a local Ray started with `workers` CPUs.

    Ray retries a task whose worker dies (`max_retries`); a task past `timeout` is cancelled
    and retried here. Token authentication is left as Ray configures it.
    """

    def __init__(self, spec: EvaluatorSpec, workers: int, *, address: str | None = None, timeout: float = 600.0,
                 retries: int = 2):
        try:
            import ray
        except ImportError:
            raise ValueError('--executor ray needs Ray: pip install "mjthread[ray]"') from None
        workers = validate.integer(workers, "--workers", 1, 10**6)
        self.ray, self.spec, self.workers, self.timeout, self.retries = ray, spec, workers, timeout, retries
        self.physics = worker_physics(self)
        self._started = not ray.is_initialized()
        if self._started:
            options = dict(address=address) if address else dict(num_cpus=workers, include_dashboard=False)
            ray.init(**options, log_to_driver=False, configure_logging=False)
        self._job = ray.remote(num_cpus=spec.threads, max_retries=retries, retry_exceptions=True)(_on_worker)
        self._spec_ref = ray.put(spec)

    def rollout(self, population: Sequence[Ensemble], tasks: Tasks) -> Rollout:
        pieces = chunks(len(population), self.workers)
        tasks_ref = self.ray.put(tasks)
        return merge_rollouts(self.run("rollout", [(list(population[p]), tasks_ref) for p in pieces],
                                [f"evaluation chunk {k}" for k in range(len(pieces))]))

    def run(self, method: str, jobs: list[tuple], labels: list[str]) -> list:
        """`_on_worker(spec, method, *job)` of each job as Ray tasks, in order; a task past `timeout`
        is cancelled and retried."""
        ray = self.ray
        results: dict[int, object] = {}
        for attempt in range(self.retries + 1):
            refs = {self._job.remote(self._spec_ref, method, *jobs[k]): k for k in range(len(jobs)) if k not in results}
            ready, late = ray.wait(list(refs), num_returns=len(refs), timeout=self.timeout)
            last = None
            for ref in ready:
                try:
                    results[refs[ref]] = ray.get(ref)
                except Exception as exc:
                    last = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            for ref in late:
                ray.cancel(ref, force=True)
                last = f"no result within {self.timeout:g} s (--chunk-timeout)"
            if len(results) == len(jobs):
                return [results[k] for k in range(len(jobs))]
        missing = [labels[k] for k in range(len(jobs)) if k not in results]
        raise ExecutorError(f"{', '.join(missing)} failed {self.retries + 1} times, last: {last}")

    def close(self) -> None:
        if self._started and self.ray.is_initialized():
            self.ray.shutdown()


def make_executor(name: str, spec: EvaluatorSpec, *, workers: int = 1, address: str | None = None,
                  timeout: float = 600.0, retries: int = 2):
    """The executor called `name` (one of EXECUTORS); `timeout` (>= MIN_TIMEOUT) seconds per chunk."""
    validate.number(timeout, "--chunk-timeout", MIN_TIMEOUT, 10.0**7)
    if name == "local":
        return LocalExecutor(spec.build())
    if name == "processes":
        return ProcessExecutor(spec, workers, timeout=timeout, retries=retries)
    if name == "ray":
        return RayExecutor(spec, workers, address=address, timeout=timeout, retries=retries)
    raise ValueError(f"--executor must be one of {', '.join(EXECUTORS)}, got {name!r}")
