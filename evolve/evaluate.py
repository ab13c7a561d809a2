"""Fitness of CNN policies on thread tasks.

A policy plays an episode of K actions (by default K = N, the moves that made the goal),
looking at (current, goal) before each; with a stop rule (`PolicyConfig.stop`) it may end
the episode early. The final state is scored (score = D(final, goal) / D(start, goal), lower
is better; order-free for goals not made by moves), and the score after every action is
kept. Everything here is deterministic given its inputs and draws no random numbers (the random baseline seeds each
task on its own), so an evaluation can be split into chunks of individuals and recombined
exactly (`evolve.executors` does).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Sequence

import numpy as np

from evolve.actors import StopRule, make_actor
from evolve.ensemble import Ensemble, population_kernels
from evolve.paint import PaintCache
from evolve.policy import PolicyConfig
from mjthread import Backend, Tasks, task_score, validate
from mjthread.backends.base import apply_unique, observe_unique


@dataclasses.dataclass
class Rollout:
    """What P policies did on T tasks."""

    scores: np.ndarray
    """Task scores, (P, T)."""
    states: list[np.ndarray]
    """Thread states before each move and after the last, each (P, T, n, 2)."""
    nodes: np.ndarray
    """Picked node per action, (P, T, K); -1 = no manipulation (or stopped)."""
    targets: np.ndarray
    """Place target per action, (P, T, K, 2)."""
    maps: list[np.ndarray]
    """CNN output maps per move, each (P, T, 2, R, R) float32 (only when kept)."""
    simulated: int = 0
    """Distinct manipulations actually simulated (after removing repeats)."""
    timings: dict = dataclasses.field(default_factory=dict)
    """Seconds spent in paint, cnn, observe, decode, simulate."""
    failed: int = 0
    """Simulations that failed (the backend kept the state before the move)."""
    per_action: np.ndarray | None = None
    """Task scores after each action, (P, T, K); the last equals `scores`."""
    taken: np.ndarray | None = None
    """Actions taken before the episode stopped, (P, T) int."""

    @property
    def fitness(self) -> np.ndarray:
        """Mean score per individual, (P,)."""
        return self.scores.mean(axis=1)

    def select(self, index: Sequence[int]) -> "Rollout":
        """The rollout of the individuals at `index` (repeats allowed), in that order."""
        index = np.asarray(index, dtype=np.int64)
        pick = lambda a: None if a is None else a[index]
        return dataclasses.replace(self, scores=pick(self.scores), states=[pick(s) for s in self.states], nodes=pick(self.nodes),
                                   targets=pick(self.targets), maps=[pick(m) for m in self.maps],
                                   per_action=pick(self.per_action), taken=pick(self.taken))


class Evaluator:
    """Runs populations of ensembles on tasks with one backend; caches kernels between calls."""

    def __init__(self, backend: Backend, *, resolution: int = 48, device: str = "cpu",
                 policy: PolicyConfig = PolicyConfig(), actions: int = 0):
        if not all(callable(getattr(backend, method, None)) for method in ("apply", "observe")):
            raise ValueError(f"backend must be a Backend (mjthread.make_backend makes one), got {backend!r}")
        self.backend = backend
        self.resolution = resolution
        self.device = device
        self.policy = policy
        self.actions = validate.integer(actions, "actions", 0, 1000)
        """Actions per episode, K (0: as many as the moves that made each goal)."""
        self.paint_cache = PaintCache()

    def kernel_size(self, ensemble: Ensemble) -> int:
        """Kernel side for this evaluator's resolution."""
        return ensemble.architecture.kernel_size_at(self.resolution)

    def rollout(self, population: Sequence[Ensemble], tasks: Tasks, *, keep_maps: bool = False) -> Rollout:
        """Play every task with every individual (each distinct ensemble once: clones share its play)."""
        distinct = list(dict.fromkeys(population))
        if len(distinct) < len(population):
            place = {ensemble: k for k, ensemble in enumerate(distinct)}
            return self._play(distinct, tasks, keep_maps).select([place[e] for e in population])
        return self._play(population, tasks, keep_maps)

    def _play(self, population: Sequence[Ensemble], tasks: Tasks, keep_maps: bool) -> Rollout:
        start = time.perf_counter()
        kernels = population_kernels(population, self.kernel_size(population[0]), self.paint_cache, device=self.device)
        paint_seconds = time.perf_counter() - start
        result = self.rollout_kernels(kernels, tasks, keep_maps=keep_maps)
        result.timings["paint"] = paint_seconds
        return result

    def rollout_kernels(self, kernels: list[np.ndarray], tasks: Tasks, *, keep_maps: bool = False) -> Rollout:
        """`rollout` from painted kernels, per layer (P, out, in, k, k): each individual's actor
        (`evolve.actors`) plays every task's episode, the stop rule ending it early."""
        backend, R = self.backend, self.resolution
        P, T, n = kernels[0].shape[0], len(tasks), backend.n_nodes
        lap = _Laps("cnn", "observe", "decode", "simulate")
        actor = make_actor(kernels, self.policy, backend, device=self.device)
        actions = self.actions or tasks.moves
        if actions < 1:
            raise ValueError("actions must be >= 1 for goals not made by moves (random, shapes)")
        failures = backend.failures
        goal_view = backend.observe(tasks.goal, R)
        current = np.broadcast_to(tasks.start, (P, T, n, 2))
        states, maps_kept = [current], []
        nodes = np.empty((P, T, actions), np.int64)
        targets = np.empty((P, T, actions, 2))
        per_action = np.empty((P, T, actions))
        taken = np.zeros(P * T, np.int64)
        simulated = 0
        goal, stop = actor.goal(goal_view), StopRule(self.policy, goal_view, P * T)
        for move in range(actions):
            if move == 0:
                observed = backend.observe(tasks.start, R)  # shared by the population (T, R, R)
            else:
                observed = observe_unique(backend, current.reshape(P * T, n, 2), R).reshape(P, T, R, R)
            active = stop.update(np.broadcast_to(observed, (P, T, R, R)))
            lap("observe")
            if not active.any():  # every episode has stopped: the rest of them changes nothing
                nodes[:, :, move:], targets[:, :, move:] = -1, 0.0
                score = task_score(current, tasks.start[None], tasks.goal[None], order_free=tasks.order_free)
                per_action[:, :, move:] = score[..., None]
                states += [current] * (actions - move)
                if keep_maps:
                    maps_kept += [maps_kept[-1] if maps_kept else np.zeros((P, T, 2, R, R), np.float32)] * (actions - move)
                break
            decision = actor.act(observed, goal, states=current.reshape(P * T, n, 2), keep_maps=keep_maps, acting=active)
            lap("cnn")
            if keep_maps:
                maps_kept.append(decision.maps.reshape(P, T, 2, R, R))
            node, target = np.where(active, decision.node, -1), decision.place
            active &= decision.acts  # one that chose to stay sees the same picture next time, and stays again
            taken += node >= 0
            lap("decode")
            after, count = apply_unique(backend, current.reshape(P * T, n, 2), node, target)
            simulated += count
            lap("simulate")
            nodes[:, :, move] = node.reshape(P, T)
            targets[:, :, move] = target.reshape(P, T, 2)
            current = after.reshape(P, T, n, 2)
            states.append(current)
            per_action[:, :, move] = task_score(current, tasks.start[None], tasks.goal[None], order_free=tasks.order_free)
        return Rollout(per_action[:, :, -1], states, nodes, targets, maps_kept, simulated, lap.seconds, backend.failures - failures,
                       per_action, taken.reshape(P, T))


class _Laps:
    """Seconds spent in each named phase of a rollout: `lap(name)` adds the time since the last lap to `name`."""

    def __init__(self, *names: str):
        self.seconds = dict.fromkeys(names, 0.0)
        self._clock = time.perf_counter()

    def __call__(self, name: str) -> None:
        now = time.perf_counter()
        self.seconds[name] += now - self._clock
        self._clock = now
