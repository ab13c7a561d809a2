"""Actors: one per policy kind, each turning a batch of observations into actions.

An actor sees only rasters: the thread now, (P, T, R, R) for P individuals on T tasks or
(T, R, R) shared by them, and the goal, (T, R, R). It answers with a pick cell and a place
point per (individual, task), and snaps the pick onto the thread's nodes only where it is given
them (the evaluator does; `Policy.act` does not). The evaluator's episode loop and
`Policy.act` / `episode` / `agent` all call the same actor, so they cannot drift apart.

- `CNNActor`: the CNN's maps, each argmax (optionally masked to the thread and the goal) is
  the pick cell and the place cell; with the `pick` input map, the place map is computed again
  seeing the grasped point.
- `TracedActor`: the traced policy (`PolicyConfig.checks` > 0). Both rasters are traced along
  the thread (`mjthread.trace`); the CNN's pick map over each thread cell's distance to its
  goal counterpart ranks the cells, the `checks` best each way round propose putting that
  cell's point onto its counterpart, a model of the thread predicts each from the traced line
  (`thread_model`), and the move predicted nearest the goal line is taken, none if no move
  beats staying (the actor then holds back).

`StopRule` is the memory a stop rule keeps between the actions of an episode.
"""

from __future__ import annotations

import abc
import dataclasses

import numpy as np
import torch

from evolve.policy import PolicyConfig, argmax_cells, cnn_forward, input_maps, pick_term
from mjthread import validate
from mjthread.backends import make_backend
from mjthread.backends.base import Backend, apply_unique
from mjthread.backends.kinematic import KinematicBackend
from mjthread.geometry import SNAP_RADIUS, cell_to_point, distance, point_to_cell, snap_pick
from mjthread.models import MODELS, fitted_model
from mjthread.raster import raster_mismatch
from mjthread.trace import fractions_along, register, trace


@dataclasses.dataclass(frozen=True)
class Decision:
    """What an actor decided for B = P x T observations."""

    pick: np.ndarray
    """Pick cell, (B,) int64 row * R + col."""
    place: np.ndarray
    """Place point in table coordinates, (B, 2) float64."""
    acts: np.ndarray
    """(B,) bool: False where the policy holds back (the traced policy found no move better than staying)."""
    node: np.ndarray | None = None
    """The node the pick grasps, (B,) int64 (-1: none or held back); only where the states were given."""
    maps: np.ndarray | None = None
    """The maps behind the decision, (B, 2, R, R) float32; only when asked for."""


@dataclasses.dataclass(frozen=True)
class Goal:
    """The goal as an actor keeps it for a batch of episodes."""

    view: np.ndarray
    """Goal rasters, (T, R, R)."""
    lines: np.ndarray | None = None
    """The traced policy's traced goal lines, (T, n, 2)."""
    memory: dict = dataclasses.field(default_factory=dict)
    """What the traced policy that tracks (`PolicyConfig.track`) carries to its next action: "lines", where its last
    moves were predicted to leave the threads, (P*T, n, 2) (NaN rows: no move)."""


class StopRule:
    """The stop rule's memory over B episodes (`PolicyConfig.stop`): which of them go on."""

    def __init__(self, policy: PolicyConfig, goal_view: np.ndarray, batch: int):
        self.policy, self.goal_view = policy, goal_view
        self.active = np.ones(batch, bool)
        """(B,) bool: the episodes that have not stopped."""
        self._mismatch = None

    def update(self, views: np.ndarray) -> np.ndarray:
        """Before an action, the rasters seen now (..., T, R, R) -> `active` (B,): with stop "observed",
        an episode goes on while its last action shrank the mismatch it sees and that is above stop_below."""
        if self.policy.stop == "observed":
            seen = raster_mismatch(views, self.goal_view).reshape(-1)
            self.active &= (seen > self.policy.stop_below) & (True if self._mismatch is None else seen < self._mismatch)
            self._mismatch = seen
        return self.active


class Actor(abc.ABC):
    """Base: kernels per layer (P, out, in, k, k), the policy's options, the backend it acts on."""

    def __init__(self, kernels: list, policy: PolicyConfig, backend, *, device: str = "cpu"):
        self.kernels, self.policy, self.backend, self.device = kernels, policy, backend, device
        self.players = int(kernels[0].shape[0])

    def goal(self, goal_view: np.ndarray) -> Goal:
        """What the actor keeps of the goal rasters (T, R, R) for an episode."""
        return Goal(goal_view)

    @abc.abstractmethod
    def act(self, views: np.ndarray, goal: Goal, *, states: np.ndarray | None = None, keep_maps: bool = False,
            acting: np.ndarray | None = None) -> Decision:
        """Actions for views (P, T, R, R) or (T, R, R) shared by the P players; states (P*T, n, 2) when known;
        acting (P*T,) bool: the episodes whose action is wanted (the others' may be skipped; default all)."""

    def _forward(self, maps: np.ndarray, logits: bool = False) -> torch.Tensor:
        return cnn_forward(self.kernels, maps, device=self.device, activation=self.policy.activation, logits=logits)


class CNNActor(Actor):
    """The maps' argmaxes act (the paper's decoding, with the policy's masks)."""

    def act(self, views, goal, *, states=None, keep_maps=False, acting=None):
        policy, P, R = self.policy, self.players, views.shape[-1]
        T = goal.view.shape[0]
        pick_input = policy.inputs.index("pick") if "pick" in policy.inputs else None
        maps = self._forward(input_maps(views, goal.view, policy.inputs), logits=pick_input is not None)
        flat = maps.reshape(P * T, 2, R, R)
        seen = np.broadcast_to(views, (P, T, R, R)).reshape(P * T, R, R)
        masks = (seen if policy.pick_on_thread else None,
                 np.broadcast_to(goal.view, (P, T, R, R)).reshape(P * T, R, R) if policy.place_on_goal else None)
        pick, place = argmax_cells(flat, *masks)
        node = None if states is None else snap_pick(states, centres(pick, R), SNAP_RADIUS)
        if pick_input is not None:  # the place map again, now seeing the grasped point's cell
            held = np.ones(P * T, bool) if node is None else node >= 0
            grasped = centres(pick, R) if node is None else states[np.arange(P * T), np.maximum(node, 0)]
            flat = _place_after_pick(flat.cpu().numpy(), self.kernels[0][:, 1, pick_input], grasped, held)
            pick, place = argmax_cells(flat, *masks)
            if keep_maps:  # maps as without the pick map: softmaxed
                flat = torch.softmax(torch.as_tensor(flat).reshape(P * T, 2, R * R), dim=-1).reshape(P * T, 2, R, R)
        kept = flat.cpu().numpy() if keep_maps else None  # softmaxed maps, (P*T, 2, R, R) float32
        return Decision(pick, centres(place, R), np.ones(P * T, bool), node, kept)


class TracedActor(Actor):
    """The traced policy: a pick map over the traced thread, each candidate checked on a model."""

    def __init__(self, kernels, policy, backend, *, device="cpu"):
        super().__init__(kernels, policy, backend, device=device)
        self.model = thread_model(backend, policy.model)
        self.world = backend if policy.verify else None

    def goal(self, goal_view):
        return Goal(goal_view, trace(goal_view, self.backend.n_nodes, self.policy.smooth)[0])

    def act(self, views, goal, *, states=None, keep_maps=False, acting=None):
        P, R, policy = self.players, views.shape[-1], self.policy
        estimate = None
        if policy.track and "lines" in goal.memory:
            views = np.broadcast_to(views, (P, *views.shape[-3:]))
            estimate = self._registered(views, goal.memory["lines"])
        pick_scores = lambda shift: self._forward(input_maps(views, goal.view, policy.inputs, shift=shift))[:, :, 0].cpu().numpy()
        pick, place, ends = checked_move(pick_scores, views, goal.lines, self.model, policy.checks, P, policy.margin, policy.refine,
                                         world=self.world, verify=policy.verify, acting=acting,
                                         lookahead=policy.lookahead, smooth=policy.smooth, estimate=estimate)
        if policy.track:
            goal.memory["lines"] = ends
        acts = pick >= 0
        node = None
        if states is not None:
            node = np.full(len(pick), -1)
            node[acts] = snap_pick(states[acts], centres(pick[acts], R), SNAP_RADIUS)
        maps = _action_maps(pick, place, acts if node is None else node >= 0, R) if keep_maps else None
        return Decision(np.maximum(pick, 0), place, acts, node, maps)

    def _registered(self, views: np.ndarray, lines: np.ndarray) -> np.ndarray:
        """The predicted lines (B, n, 2) (NaN rows: none) fitted to the views (P, T, R, R) seen now; NaN where the
        fit leaves more than MAX_UNCOVERED of the thread cells without a point (the thread is then traced afresh)."""
        known, R = np.flatnonzero(np.isfinite(lines[:, 0, 0])), views.shape[-1]
        estimate = np.full_like(lines, np.nan)
        fitted, uncovered = register(views.reshape(-1, R, R)[known], lines[known], self.backend.spacing, REGISTER_ROUNDS)
        good = uncovered <= MAX_UNCOVERED
        estimate[known[good]] = fitted[good]
        return estimate


REGISTER_ROUNDS = 5
"""Rounds of `mjthread.trace.register` fitting a tracking policy's predicted lines to the raster seen."""
MAX_UNCOVERED = 0.25
"""The share of thread cells a fitted prediction may leave without a point before the thread is traced afresh."""


def make_actor(kernels: list, policy: PolicyConfig, backend, *, device: str = "cpu") -> Actor:
    """The actor of `policy`'s kind over painted kernels, per layer (P, out, in, k, k)."""
    pick_input = "pick" in policy.inputs
    if pick_input and len(kernels) != 1:
        raise ValueError(f"the pick input map needs a one-layer CNN, got {len(kernels)} layers")
    return (TracedActor if policy.checks else CNNActor)(kernels, policy, backend, device=device)


def centres(cells: np.ndarray, R: int) -> np.ndarray:
    """The centres of flat cells (row * R + col): (B,) -> (B, 2)."""
    return cell_to_point(cells // R, cells % R, R)


def _place_after_pick(logits: np.ndarray, kernels: np.ndarray, grasped: np.ndarray, held: np.ndarray) -> np.ndarray:
    """logits (B, 2, R, R) with the grasped point's one-hot cell, grasped (B, 2), added to the place map's
    input through each individual's place kernel on the pick map, kernels (P, k, k), where held (B,); B = P x T."""
    B, R = logits.shape[0], logits.shape[-1]
    rows, cols = point_to_cell(grasped, R)
    individual = np.repeat(np.arange(kernels.shape[0]), B // kernels.shape[0])
    term = pick_term(np.asarray(kernels, np.float32)[individual], rows, cols, R)
    out = logits.copy()
    out[:, 1] += np.where(held[:, None, None], term, 0.0)
    return out


def _action_maps(cell: np.ndarray, target: np.ndarray, acted: np.ndarray, R: int) -> np.ndarray:
    """One-hot maps of the traced policy's pick cell (B,) and place target (B, 2) where it acted: (B, 2, R, R)."""
    maps, rows = np.zeros((len(cell), 2, R * R), np.float32), np.flatnonzero(acted)
    place = np.ravel_multi_index(point_to_cell(target[rows], R), (R, R))
    maps[rows, 0, cell[rows]], maps[rows, 1, place] = 1.0, 1.0
    return maps.reshape(-1, 2, R, R)


def counterparts(fractions: np.ndarray, goal_lines: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each thread cell's point on its traced line and its distance to that point's counterpart on
    the goal line, each way round: fractions (..., R, R) (-1 off the thread, as `trace` gives them),
    goal_lines (..., n, 2) -> point (..., R, R) int64 and shifts (2, ..., R, R), over 2 (0 off the thread)."""
    fractions, goal_lines = validate.real(fractions, "fractions"), validate.real(goal_lines, "goal_lines")
    if fractions.ndim < 2 or fractions.shape[-1] != fractions.shape[-2] or fractions.max(initial=0) > 1 \
            or goal_lines.ndim < 2 or goal_lines.shape[-1] != 2 or goal_lines.shape[-2] < 2:
        raise ValueError(f"counterparts: fractions must be (..., R, R) in [0, 1] (-1 off the thread) and goal_lines (..., n, 2), "
                         f"got {fractions.shape} and {goal_lines.shape}")
    R, n, on = fractions.shape[-1], goal_lines.shape[-2], fractions >= 0
    point = np.where(on, np.rint(fractions * (n - 1)), 0).astype(np.int64)
    cells, goal = np.nonzero(on), np.broadcast_to(goal_lines, (*point.shape[:-2], n, 2))
    at, shifts = cell_to_point(cells[-2], cells[-1], R), np.zeros((2, *point.shape))
    for way, index in enumerate((point[cells], n - 1 - point[cells])):
        shifts[way][cells] = np.linalg.norm(at - goal[(*cells[:-2], index)], axis=-1) / 2.0
    return point, shifts


def nearness(lines: np.ndarray, goal_lines: np.ndarray) -> np.ndarray:
    """Mean point distance to the goal line in the better of its two point orders: (..., n, 2) x2 -> (...,)."""
    return np.minimum(distance(lines, goal_lines), distance(lines, goal_lines[..., ::-1, :]))


def checked_move(pick_scores, views: np.ndarray, goal_lines: np.ndarray, model, checks: int, players: int,
                 margin: float = 0.0, refine: int = 0, *, world=None, verify: int = 0,
                 acting: np.ndarray | None = None, lookahead: int = 0, smooth: int = 0,
                 estimate: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A move chosen by a pick map over the traced thread and checked on a model (the traced policy's).

    views (P, T, R, R), or (T, R, R) shared by P = `players`; goal_lines (T, n, 2) traced;
    pick_scores(shift) maps one way round's shift maps (shaped like views, see `counterparts`)
    to pick scores (P, T, R, R). Each way round, the `checks` best thread cells each propose a
    move of that cell's point onto its counterpart; `model` predicts every one from the traced
    line, and the move predicted nearest the goal line is taken, none if no move beats staying by more
    than `margin` (field units of mean point distance). `refine` rounds of a pattern search then move the
    chosen place target to the best of its 8 neighbours on the model, half a spacing away and halving.
    With `verify`, the `verify` candidates (the refined one among them) predicted nearest are simulated
    again on `world` (the backend acted on), and the nearest there is taken if it beats staying by `margin`.
    With `lookahead`, that many candidates predicted nearest are each valued instead by the best second move
    after them (`_second_best`, on `model`), verified ones too. `smooth`: as in `mjthread.trace.trace`.
    `acting` (P*T,) bool: the rows to check (the others pick none and simulate nothing; default all).
    `estimate` (P*T, n, 2): where the threads are believed to be (NaN rows: not known, traced), views then (P, T, R, R).
    Returns the picked cell (P*T,) (row * R + col; -1: none), the place target (P*T, 2) and where the move is
    predicted to leave the thread (P*T, n, 2), on `world` where verified (NaN where none is taken).
    """
    checks, players = validate.integer(checks, "checks", 1, 4096), validate.integer(players, "players", 1, validate.MAX_BATCH)
    margin, refine = validate.number(margin, "margin", 0.0, 2.0), validate.integer(refine, "refine", 0, 64)
    verify, lookahead = validate.integer(verify, "verify", 0, 4096), validate.integer(lookahead, "lookahead", 0, 4096)
    validate.instance(model, "model", Backend)  # what `thread_model` gives
    if verify:
        validate.instance(world, "world", Backend)
    goal_lines = validate.real(goal_lines, "goal_lines")
    if goal_lines.ndim != 3 or goal_lines.shape[-1] != 2:
        raise ValueError(f"goal_lines must be (T, n, 2), got shape {goal_lines.shape}")
    P, T, n = players, goal_lines.shape[0], goal_lines.shape[1]
    B, rows = P * T, np.arange(P * T)
    if acting is not None and np.shape(acting) != (B,):
        raise ValueError(f"acting must be (P*T,) = ({B},) flags, got shape {np.shape(acting)}")
    lines, goal, mask, point, shifts = _seen(views, goal_lines, P, smooth, estimate)
    if acting is not None:
        mask = mask & np.asarray(acting, bool)[:, None]
    cells, places = _candidates(pick_scores, shifts, goal, mask, point, checks)
    C = len(cells)
    predicted = apply_unique(model, np.broadcast_to(lines, (C, B, n, 2)).reshape(C * B, n, 2),
                             np.where(mask[rows, cells], point[rows, cells], -1).reshape(-1), places.reshape(C * B, 2))[0]
    predicted = predicted.reshape(C, B, n, 2)
    costs = nearness(predicted, goal)
    if lookahead:
        costs = _lookahead(model, predicted, goal, np.where(mask[rows, cells], costs, np.inf), lookahead)
    best, target, picked, ends = nearness(lines, goal) - margin, np.zeros((B, 2)), np.full(B, -1), np.full((B, n, 2), np.nan)
    for cell, place, cost, end in zip(cells, places, costs, predicted):
        better = mask[rows, cell] & (cost < best)
        best[better], target[better], picked[better], ends[better] = cost[better], place[better], cell[better], end[better]
    if refine:
        chosen = np.flatnonzero(picked >= 0)
        _refine(model, lines[chosen], goal[chosen], point[chosen, picked[chosen]], target, best, chosen, refine)
        if not verify:  # the verified move's end comes from the world
            ends[chosen] = apply_unique(model, lines[chosen], point[chosen, picked[chosen]], target[chosen])[0]
    if verify:
        costs = np.vstack([np.where(mask[rows, cells], costs, np.inf), np.where(picked >= 0, best, np.inf)[None]])
        cells, places = np.vstack([cells, np.maximum(picked, 0)[None]]), np.concatenate([places, target[None]])
        return _verified(world, lines, goal, point, cells, places, costs, min(verify, C + 1), margin,
                         model if lookahead else None)
    return picked, target, ends


def _seen(views: np.ndarray, goal_lines: np.ndarray, players: int, smooth: int, estimate: np.ndarray | None) -> tuple:
    """What the checks start from, as `checked_move` takes its arguments: the lines (B, n, 2) (traced, or the
    estimate's where known), the goal lines (B, n, 2), the thread cells (B, R*R) bool, each cell's point (B, R*R)
    and the shift maps (2, ...) each way round (`counterparts`), B = P * T."""
    P, (T, n) = players, goal_lines.shape[:2]
    R, B = views.shape[-1], P * T
    per_task = lambda a: np.broadcast_to(a, (P, T, *a.shape[-2:])).reshape(B, *a.shape[-2:])  # (P, T) or (T) leading
    lines, fractions = trace(views.reshape(-1, R, R), n, smooth)
    lines, fractions = lines.reshape(*views.shape[:-2], n, 2), fractions.reshape(views.shape)
    if estimate is not None:
        lines, fractions = _estimated(lines, fractions, estimate, P)
    point, shifts = counterparts(fractions, goal_lines)
    return per_task(lines), per_task(goal_lines), per_task(fractions >= 0).reshape(B, -1), per_task(point).reshape(B, -1), shifts


def _estimated(lines: np.ndarray, fractions: np.ndarray, estimate: np.ndarray, players: int) -> tuple[np.ndarray, np.ndarray]:
    """Traced lines (P, T, n, 2) and fractions (P, T, R, R) with the rows of `estimate` (P*T, n, 2) that are known
    (NaN: not) put in their place, each thread cell's fraction then read off its nearest point of the estimate."""
    P, T = players, estimate.shape[0] // players
    if lines.shape[:2] != (P, T):
        raise ValueError(f"an estimate of the threads needs views (P, T, R, R) = ({P}, {T}, R, R), got {fractions.shape}")
    known = np.isfinite(estimate[:, 0, 0]).reshape(P, T)
    lines[known] = estimate.reshape(P, T, *estimate.shape[1:])[known]
    fractions[known] = fractions_along(lines[known], fractions[known] >= 0)
    return lines, fractions


def _candidates(pick_scores, shifts: np.ndarray, goal: np.ndarray, mask: np.ndarray, point: np.ndarray,
                checks: int) -> tuple[np.ndarray, np.ndarray]:
    """Each way round, the `checks` best thread cells by the pick map, each placed on its counterpart:
    shifts (2, ...) as `counterparts` gives them, goal (B, n, 2), mask and point (B, R*R) -> cells (C, B) and
    places (C, B, 2), C = 2 * checks."""
    B, rows, cells, places = len(goal), np.arange(len(goal)), [], []
    for shift, way in zip(shifts, (goal, goal[:, ::-1])):
        scores = np.where(mask, np.asarray(pick_scores(shift)).reshape(B, -1), -np.inf)
        for cell in np.argpartition(-scores, checks - 1, axis=1)[:, :checks].T:  # the k best, in no order
            cells.append(cell)
            places.append(way[rows, point[rows, cell]])
    return np.stack(cells), np.stack(places)


def _second_best(model, lines: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The cost after the best second move from lines (A, n, 2) towards goal (A, n, 2): each point onto its
    counterpart either way round, predicted on `model`; no move counts as one -> (A,)."""
    A, n = lines.shape[:2]
    index = np.arange(n)
    places = np.concatenate([goal[:, index], goal[:, n - 1 - index]], axis=1)  # (A, 2n, 2)
    nodes = np.tile(index, (A, 2))
    ends = apply_unique(model, np.repeat(lines, 2 * n, axis=0), nodes.reshape(-1), places.reshape(-1, 2))[0]
    cost = nearness(ends.reshape(A, 2 * n, n, 2), goal[:, None])
    return np.minimum(cost.min(axis=1), nearness(lines, goal))


def _lookahead(model, predicted: np.ndarray, goal: np.ndarray, costs: np.ndarray, width: int) -> np.ndarray:
    """The candidates' costs (C, B) (inf: none) with the `width` least of each row replaced by the cost after
    their best second move on `model`: predicted (C, B, n, 2) the first moves' ends, goal (B, n, 2)."""
    C, B = costs.shape
    width = min(width, C)
    top = np.argpartition(costs, width - 1, axis=0)[:width]  # (width, B)
    rows = np.broadcast_to(np.arange(B), top.shape)
    real = np.isfinite(costs[top, rows])
    out = costs.copy()
    out[top[real], rows[real]] = _second_best(model, predicted[top[real], rows[real]], goal[rows[real]])
    return out


def _verified(world, lines: np.ndarray, goal: np.ndarray, point: np.ndarray, cells: np.ndarray, places: np.ndarray,
              costs: np.ndarray, m: int, margin: float, ahead=None) -> tuple[np.ndarray, np.ndarray]:
    """The move among the `m` candidates of least predicted cost that `world` brings nearest the goal, none
    unless it beats staying by `margin`: lines, goal (B, n, 2); point (B, R*R) the cells' points; candidate
    cells (C, B), places (C, B, 2), costs (C, B) (inf: no candidate) -> picked (B,) (-1: none), target (B, 2) and
    the end on `world` (B, n, 2) (NaN: none). With `ahead` (a model), each end on `world` is valued by the best
    second move after it on `ahead`."""
    B, n, rows = lines.shape[0], lines.shape[1], np.arange(lines.shape[0])
    top = np.argpartition(costs, m - 1, axis=0)[:m]  # (m, B)
    cell, place, real = cells[top, rows], places[top, rows], np.isfinite(costs[top, rows])
    node = np.where(real, point[rows, cell], -1)
    ends = apply_unique(world, np.broadcast_to(lines, (m, B, n, 2)).reshape(m * B, n, 2), node.reshape(-1),
                        place.reshape(m * B, 2))[0]
    cost = np.where(real, nearness(ends.reshape(m, B, n, 2), goal), np.inf)
    if ahead is not None:
        at = np.nonzero(real)
        cost[at] = _second_best(ahead, ends.reshape(m, B, n, 2)[at], goal[at[1]])
    k = cost.argmin(axis=0)
    acts = cost[k, rows] < nearness(lines, goal) - margin
    end = np.where(acts[:, None, None], ends.reshape(m, B, n, 2)[k, rows], np.nan)
    return np.where(acts, cell[k, rows], -1), np.where(acts[:, None], place[k, rows], 0.0), end


COMPASS = np.array([[np.cos(a), np.sin(a)] for a in np.arange(8) * np.pi / 4])
"""The 8 directions of the place target's pattern search."""


def _refine(model, lines: np.ndarray, goal: np.ndarray, node: np.ndarray, target: np.ndarray, best: np.ndarray,
            rows: np.ndarray, rounds: int) -> None:
    """Move target[rows] (in place) to the best of its 8 neighbours predicted by `model`, `rounds` times with
    steps from half a spacing, halving; lines, goal (A, n, 2), node (A,) the grasped points; best[rows] the costs."""
    A, n = lines.shape[:2]
    if A == 0:
        return
    many = np.broadcast_to(lines, (8, A, n, 2)).reshape(8 * A, n, 2)
    for r in range(rounds):
        trial = np.clip(target[rows][None] + COMPASS[:, None] * (model.spacing * 0.5 ** (r + 1)), -1.0, 1.0)  # (8, A, 2)
        cost = nearness(apply_unique(model, many, np.tile(node, 8), trial.reshape(8 * A, 2))[0].reshape(8, A, n, 2), goal)
        k = cost.argmin(axis=0)
        better = cost[k, np.arange(A)] < best[rows]
        target[rows[better]] = trial[k[better], np.flatnonzero(better)]
        best[rows[better]] = cost[k[better], np.flatnonzero(better)]


def thread_model(backend, kind: str = "kinematic"):
    """What the checks predict `backend`'s moves with: a fitted model by name (`mjthread.models`) of as many
    nodes at the same spacing; the backend itself for `kind` "world" or when it is kinematic; else
    ("kinematic") the kinematic thread of as many nodes at the same spacing."""
    validate.instance(backend, "backend", Backend)
    validate.choice(kind, "model", ("kinematic", "world", *MODELS))
    if kind in MODELS:
        return fitted_model(kind, backend.n_nodes, backend.spacing)
    if kind == "world" or isinstance(backend, KinematicBackend):
        return backend
    return make_backend("kinematic", n_nodes=backend.n_nodes, spacing=backend.config.spacing)


@dataclasses.dataclass(frozen=True)
class Action:
    """A policy's action on one observation, or on a batch of B (a leading axis on every field)."""

    pick: np.ndarray
    """Where to pick the thread up, table coordinates: (2,) or (B, 2) float64 (the pick cell's centre)."""
    place: np.ndarray
    """Where to put that point down, table coordinates: (2,) or (B, 2) float64."""
    pick_cell: np.ndarray
    """The pick cell (row, col): (2,) or (B, 2) int64."""
    place_cell: np.ndarray
    """The cell holding `place` (row, col): (2,) or (B, 2) int64."""
    stop: bool | np.ndarray
    """The policy chooses not to act: bool or (B,) bool (False for a policy without a stop rule
    that acts; the traced policy stops where no move it checks beats staying)."""
    maps: np.ndarray | None = None
    """With maps=True: the CNN's maps, (2, R, R) or (B, 2, R, R) float32 (pick, place; the traced
    policy's: its chosen cells, one-hot)."""


class Episode:
    """A policy acting towards fixed goals, one action per `act`, keeping its stop rule's memory.

    view: the goal, binary rasters (R, R) for one episode or (B, R, R) for a batch as `rasters` gives them
    (`Policy.episode` makes one). Once an episode's `stop` is set it stays set."""

    def __init__(self, actor: Actor, view: np.ndarray):
        self.single = view.ndim == 2
        self.actor, self.view = actor, view.reshape(-1, *view.shape[-2:])
        self._goal = actor.goal(self.view)
        self._stop = StopRule(actor.policy, self.view, len(self.view))
        self.stopped = np.zeros(len(self.view), bool)
        """(B,) bool: the episodes that have stopped."""

    def act(self, current, *, maps: bool = False) -> Action:
        """The next action from the thread now: binary rasters shaped like the goal's."""
        view = rasters(current, "current")
        if view.shape[-2:] != self.view.shape[-2:] or (view.ndim == 2) != self.single or view.size != self.view.size:
            raise ValueError(f"current must be rasters shaped like the goal's {self.view.shape[-2:] if self.single else self.view.shape}, "
                             f"got {view.shape}")
        view = view.reshape(self.view.shape)
        active = self._stop.update(view)
        decision = self.actor.act(view, self._goal, keep_maps=maps)
        self.stopped |= ~active | ~decision.acts
        R = view.shape[-1]
        pick_cell, pick = np.stack([decision.pick // R, decision.pick % R], axis=-1), centres(decision.pick, R)
        place_cell = np.stack(point_to_cell(decision.place, R), axis=-1)
        one = (lambda a: a[0]) if self.single else (lambda a: a)
        return Action(one(pick), one(decision.place.copy()), one(pick_cell), one(place_cell),
                      bool(self.stopped[0]) if self.single else self.stopped.copy(),
                      None if decision.maps is None else one(decision.maps))


def rasters(value, name: str) -> np.ndarray:
    """Binary rasters (R, R) or (B, R, R) from uint8 or bool in {0, 1} or floats in [0, 1] (on at >= 0.5):
    uint8 of the same shape; one ValueError naming `name` otherwise (or for a raster with no thread cell)."""
    if isinstance(value, torch.Tensor):
        value = value.detach().cpu().numpy()
    arr = np.asarray(value)
    if arr.dtype == object or not (arr.dtype == bool or np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise ValueError(f"{name} must be a raster of uint8, bool or floats in [0, 1], got dtype {arr.dtype}")
    if arr.ndim not in (2, 3) or arr.shape[-1] != arr.shape[-2] or not 8 <= arr.shape[-1] <= 1024 or arr.size == 0:
        raise ValueError(f"{name} must be a square raster (R, R) or a batch (B, R, R) with 8 <= R <= 1024, got shape {arr.shape}")
    if np.issubdtype(arr.dtype, np.floating):
        if not np.isfinite(arr).all() or arr.min() < 0 or arr.max() > 1:
            raise ValueError(f"{name} must hold values in [0, 1] (no NaN or infinite ones)")
        arr = arr >= 0.5
    elif arr.dtype != bool and (arr.min() < 0 or arr.max() > 1):
        raise ValueError(f"{name} must hold 0 and 1 (a binary raster), got values {arr.min()}..{arr.max()}")
    arr = arr.astype(np.uint8)
    empty = ~arr.reshape(-1, arr.shape[-1] ** 2).any(axis=1)
    if empty.any():
        raise ValueError(f"{name} shows no thread (no cell on{f' in raster {int(np.argmax(empty))}' if arr.ndim == 3 else ''})")
    return arr
