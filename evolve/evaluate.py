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
import torch

from evolve.ensemble import Ensemble, population_kernels
from evolve.paint import PaintCache
from evolve.policy import PolicyConfig, cnn_forward, decode, input_maps, pick_term
from mjthread import Backend, Tasks, task_score, validate
from mjthread.backends.base import apply_unique, observe_unique
from mjthread.geometry import point_to_cell
from mjthread.raster import raster_mismatch
from mjthread.trace import checked_move, thread_model, trace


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
        """`rollout` from painted kernels, per layer (P, out, in, k, k)."""
        backend, R = self.backend, self.resolution
        P, T, n = kernels[0].shape[0], len(tasks), backend.n_nodes
        timings = dict.fromkeys(("cnn", "observe", "decode", "simulate"), 0.0)
        clock = time.perf_counter()

        def lap(name):
            nonlocal clock
            now = time.perf_counter()
            timings[name] += now - clock
            clock = now

        policy = self.policy
        pick_input = policy.inputs.index("pick") if "pick" in policy.inputs else None
        if pick_input is not None and len(kernels) != 1:
            raise ValueError(f"the pick input map needs a one-layer CNN, got {len(kernels)} layers")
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
        active, mismatch = np.ones(P * T, bool), None
        taken = np.zeros(P * T, np.int64)
        simulated = 0
        if policy.checks:
            model, goal_lines = thread_model(backend, policy.model), trace(goal_view, n)[0]
        for move in range(actions):
            if move == 0:
                observed = backend.observe(tasks.start, R)  # shared by the population (T, R, R)
                views = np.broadcast_to(observed, (P, T, R, R))
            else:
                views = observed = observe_unique(backend, current.reshape(P * T, n, 2), R).reshape(P, T, R, R)
            if policy.stop == "observed":  # go on while the last action shrank the mismatch the policy sees
                seen = raster_mismatch(views, goal_view).reshape(P * T)
                active &= (seen > policy.stop_below) & (True if mismatch is None else seen < mismatch)
                mismatch = seen
            lap("observe")
            if not active.any():  # every episode has stopped: the rest of them changes nothing
                nodes[:, :, move:], targets[:, :, move:] = -1, 0.0
                score = task_score(current, tasks.start[None], tasks.goal[None], order_free=tasks.order_free)
                per_action[:, :, move:] = score[..., None]
                states += [current] * (actions - move)
                if keep_maps:
                    maps_kept += [maps_kept[-1] if maps_kept else np.zeros((P, T, 2, R, R), np.float32)] * (actions - move)
                break
            if policy.checks:  # the traced policy: its pick map on each way round's shift map, checked
                pick_scores = lambda shift: cnn_forward(kernels, input_maps(observed, goal_view, policy.inputs, shift=shift),
                                                        device=self.device, activation=policy.activation)[:, :, 0].cpu().numpy()
                node, target, picked = checked_move(pick_scores, observed, goal_lines, current, model, policy.checks)
                lap("cnn")
                if keep_maps:
                    maps_kept.append(_action_maps(picked, target, node >= 0, R).reshape(P, T, 2, R, R))
            else:
                maps = cnn_forward(kernels, input_maps(observed, goal_view, policy.inputs), device=self.device,
                                   activation=policy.activation, logits=pick_input is not None)
                lap("cnn")
                flat_maps = maps.reshape(P * T, 2, R, R)
                masks = dict(pick_mask=views.reshape(P * T, R, R) if policy.pick_on_thread else None,
                             place_mask=np.broadcast_to(goal_view, (P, T, R, R)).reshape(P * T, R, R)
                             if policy.place_on_goal else None)
                node, target = decode(flat_maps, current.reshape(P * T, n, 2), **masks)
                if pick_input is not None:  # the place map again, now seeing the grasped node's cell
                    flat_maps = _place_after_pick(flat_maps.cpu().numpy(), kernels[0][:, 1, pick_input],
                                                  current.reshape(P * T, n, 2), node)
                    node, target = decode(flat_maps, current.reshape(P * T, n, 2), **masks)
                    if keep_maps:  # maps as without the pick map: softmaxed
                        maps = torch.softmax(torch.as_tensor(flat_maps).reshape(P, T, 2, R * R), dim=-1).reshape(P, T, 2, R, R)
                if keep_maps:
                    maps_kept.append(maps.cpu().numpy())
            node = np.where(active, node, -1)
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
        return Rollout(per_action[:, :, -1], states, nodes, targets, maps_kept, simulated, timings, backend.failures - failures,
                       per_action, taken.reshape(P, T))


def _action_maps(cell: np.ndarray, target: np.ndarray, acted: np.ndarray, R: int) -> np.ndarray:
    """One-hot maps of the traced policy's pick cell (B,) and place target (B, 2) where it acted: (B, 2, R, R)."""
    maps, rows = np.zeros((len(cell), 2, R * R), np.float32), np.flatnonzero(acted)
    place = np.ravel_multi_index(point_to_cell(target[rows], R), (R, R))
    maps[rows, 0, cell[rows]], maps[rows, 1, place] = 1.0, 1.0
    return maps.reshape(-1, 2, R, R)


def _place_after_pick(logits: np.ndarray, kernels: np.ndarray, states: np.ndarray, node: np.ndarray) -> np.ndarray:
    """logits (B, 2, R, R) with the grasped node's one-hot cell added to the place map's input
    through each individual's place kernel on the pick map, kernels (P, k, k); B = P x T."""
    B, R = logits.shape[0], logits.shape[-1]
    grasped = states[np.arange(B), np.maximum(node, 0)]
    rows, cols = point_to_cell(grasped, R)
    individual = np.repeat(np.arange(kernels.shape[0]), B // kernels.shape[0])
    term = pick_term(np.asarray(kernels, np.float32)[individual], rows, cols, R)
    out = logits.copy()
    out[:, 1] += np.where((node >= 0)[:, None, None], term, 0.0)
    return out
