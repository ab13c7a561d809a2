"""The paper's kinematic thread: a chain of nodes with a maximum neighbour distance and a
maximum turning angle, manipulated by dragging one node. Vectorised over the batch.

A manipulation drags the grasped node g along the straight line to its target in K equal
sub-steps no longer than `substep * spacing`. After every sub-step the thread is updated
outward from g, one node at a time on both sides ("follow the leader"): node i moves to the
point nearest its current position that satisfies its constraints with respect to the
already updated node i-1 (the anchor) and segment (i-2, i-1) (the reference direction):

* distance to the anchor = spacing: the thread is inextensible, like a real thread and
  the MuJoCo cable, so the paper's maximum distance holds with equality (with
  `extensible=True`, the paper's literal model, the distance is at most the spacing: a
  node closer than that stays where it is, and a segment can shrink to nothing);
* angle between the reference direction and the new segment <= max_angle;
* inside the field: a segment that would cross the field's edge stops on it (it keeps its
  direction and gets shorter), so a thread pushed into the edge piles up there as slack.

The gripper does not rotate: the tangent t of the thread at g (the bisector of its two
segments) is frozen at pick-up, and the segments next to g stay within max_angle / 2 of
+t and -t, so the turning angle at g never exceeds max_angle. A node that sits on its
anchor continues straight ahead. Segments shorter than DEGENERATE (only possible at the
field's edge) are snapped to length 0 and pass the reference direction on.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from mjthread import validate
from mjthread.backends.base import Backend
from mjthread.geometry import FIELD_HALF, cell_size
from mjthread.shapes import GOAL_SHAPES, draw_threads

DEGENERATE = 1e-9
"""Segments shorter than this (field units) are snapped to zero length."""
MAX_SUBSTEP = 100.0
"""The longest sub-step, in spacings."""


@dataclasses.dataclass(frozen=True)
class KinematicConfig:
    """Parameters of the kinematic thread."""

    n_nodes: int = 32
    """Nodes per thread (length (n_nodes - 1) * spacing)."""
    spacing: float = cell_size(48)
    """Distance between neighbouring nodes, field units (one 48x48 grid cell): the paper's
    maximum, kept exactly by this inextensible thread except against the field's edge."""
    max_angle: float = 30.0
    """Maximum turning angle between adjacent segments, degrees."""
    substep: float = 0.5
    """Longest sub-step of the dragged node, in spacings (up to MAX_SUBSTEP: from 68, any move in the field is
    one step, the thread lifted and laid down rather than dragged)."""
    extensible: bool = False
    """The paper's literal model: neighbour distance at most `spacing` (False: exactly `spacing`)."""

    def __post_init__(self):
        object.__setattr__(self, "n_nodes", validate.integer(self.n_nodes, "n_nodes", 2, validate.MAX_BATCH))
        for name, high in (("spacing", 0.5), ("max_angle", 180.0), ("substep", MAX_SUBSTEP)):
            value = validate.number(getattr(self, name), name, 0.0, high)
            if value == 0.0 or (name == "max_angle" and value == high):
                raise ValueError(f"{name} must be in (0, {high:g}{')' if name == 'max_angle' else ']'}, got {value!r}")
        object.__setattr__(self, "extensible", validate.boolean(self.extensible, "extensible"))
        longest = self.substeps(np.float64(2 * math.sqrt(2) * FIELD_HALF))
        if longest > validate.MAX_STEPS:
            raise ValueError(f"substep {self.substep:g} at spacing {self.spacing:g}: a drag across the field would take "
                             f"{longest:,} sub-steps, more than {validate.MAX_STEPS:,}; use a larger substep or spacing")
        if (self.n_nodes - 1) * self.spacing >= 2.0 * FIELD_HALF:
            raise ValueError(f"n_nodes {self.n_nodes} at spacing {self.spacing:g} make a thread longer than the field is wide")

    def substeps(self, length: np.ndarray) -> np.ndarray:
        """Number of drag sub-steps for drags of the given lengths: (...,) -> (...,) int64 >= 1."""
        return np.maximum(1, np.ceil(length / (self.substep * self.spacing))).astype(np.int64)


class KinematicBackend(Backend):
    """The paper's constraint model, vectorised over the batch (numpy, float64)."""

    name = "kinematic"
    Config = KinematicConfig

    def __init__(self, **options):
        self.config = KinematicConfig(**options)
        self.n_nodes = self.config.n_nodes
        self.spacing = self.config.spacing
        self.angle_limit = math.radians(self.config.max_angle)

    def draw(self, count: int, rng: np.random.Generator, goals: str = "random", shapes: tuple[str, ...] = GOAL_SHAPES) -> np.ndarray:
        """Smooth random walks inside the field, or named shapes within the angle limit, steps of
        one spacing (`mjthread.shapes`): (count, n, 2)."""
        cfg = self.config
        return draw_threads(goals, validate.integer(count, "count", 1, validate.MAX_BATCH), cfg.n_nodes, cfg.spacing, self.angle_limit, rng, shapes)

    def drag_frames(self, states: np.ndarray, node: np.ndarray, target: np.ndarray) -> list[np.ndarray]:
        """The states after every drag sub-step, for pictures: list of (M, n, 2), one per sub-step.

        Arguments as in `_manipulate` (validated, node >= 0). Element b of frame s is its
        final state once s >= its own sub-step count.
        """
        frames: list[np.ndarray] = []
        self._drag(states, node, target, frames)
        return frames

    def manipulation_images(self, state, node, target, *, count, size=256):
        """The drag's sub-steps resampled to `count` pictures (see `Backend.manipulation_images`)."""
        count, node = validate.integer(count, "count", 1, validate.MAX_FRAMES), validate.node(node, self.n_nodes)
        if node < 0:
            return self.render(np.asarray(state)[None], size=size)[np.zeros(count, int)]
        state = validate.states(np.asarray(state)[None], n_nodes=self.n_nodes)
        target = np.clip(validate.targets(np.asarray(target)[None], batch=1), -FIELD_HALF, FIELD_HALF)
        path = [f[0] for f in self.drag_frames(state, np.array([node]), target)]
        picks = np.round(np.linspace(0, len(path) - 1, count)).astype(int)
        return self.render(np.stack([path[i] for i in picks]), size=size)

    def _manipulate(self, states, node, target):
        return self._drag(states, node, target, None)

    def _drag(self, states, node, target, frames):
        cfg = self.config
        m, n = states.shape[:2]
        rows = np.arange(m)
        start = states[rows, node]
        delta = target - start
        steps = cfg.substeps(np.sqrt((delta ** 2).sum(axis=1)))
        order = np.argsort(-steps, kind="stable")
        states, node, start, delta, target, steps = (a[order] for a in (states, node, start, delta, target, steps))

        sequence, X, Y, UX, UY, restart, (tx, ty), (cos_lim, sin_lim) = _chains(states, node, self.angle_limit)
        result_x, result_y = X.copy(), Y.copy()

        def grip(s, cols):
            """Gripper positions at sub-step s (cols,), exactly the target at the last one."""
            frac = s / steps[cols]
            last = frac == 1.0
            return (np.where(last, target[cols, 0], start[cols, 0] + delta[cols, 0] * frac),
                    np.where(last, target[cols, 1], start[cols, 1] + delta[cols, 1] * frac))

        # Sub-step s of entry k needs sub-step s of entry k - 1 and sub-step s - 1 of entry k,
        # so all (s, k) with s + k = j are independent: sweep these diagonals j.
        s_max = int(steps[0])
        snapshots = [] if frames is not None else None
        for j in range(1, s_max + n + 1):
            lo, hi = max(1, j - s_max), min(n, j - 1)
            if lo <= hi:
                cols = int(np.searchsorted(-steps, -(j - hi), side="right"))
                band = slice(lo, hi + 1)
                below = slice(lo - 1, hi)
                px, py, ux, uy = _follow(X[below, :cols], Y[below, :cols], X[band, :cols], Y[band, :cols],
                                         UX[below, :cols], UY[below, :cols], cos_lim[band, :cols], sin_lim[band, :cols],
                                         cfg.spacing, cfg.extensible)
                # Entries past their last sub-step are recomputed too (their values are never read
                # by an entry still moving); each entry's result is kept when it finishes.
                for array, fresh in ((X, px), (Y, py), (UX, ux), (UY, uy)):
                    array[band, :cols] = fresh
                # columns whose last sub-step is this diagonal's for some band row: S in [j - hi, j - lo]
                finishing = np.arange(np.searchsorted(-steps, -(j - lo), side="left"),
                                      np.searchsorted(-steps, -(j - hi), side="right"))
                rows_done = j - steps[finishing]
                result_x[rows_done, finishing] = X[rows_done, finishing]
                result_y[rows_done, finishing] = Y[rows_done, finishing]
                first = np.flatnonzero((restart[:cols] >= lo) & (restart[:cols] <= hi))
                first = first[restart[first] >= j - steps[first]]
                if first.size:
                    X[restart[first], first], Y[restart[first], first] = grip(j - restart[first], first)
                    result_x[restart[first], first] = X[restart[first], first]
                    result_y[restart[first], first] = Y[restart[first], first]
                    UX[restart[first], first], UY[restart[first], first] = -tx[first], -ty[first]
            if j <= s_max:
                cols = np.arange(int(np.searchsorted(-steps, -j, side="right")))
                X[0, cols], Y[0, cols] = grip(j, cols)
                result_x[0, cols], result_y[0, cols] = X[0, cols], Y[0, cols]
            if snapshots is not None:
                snapshots.append((X.copy(), Y.copy()))
        if snapshots is not None:
            frames += _frames(snapshots, steps, sequence, order)
        return _unwalk(result_x, result_y, sequence, order)


def _frames(snapshots: list, steps: np.ndarray, sequence: np.ndarray, order: np.ndarray) -> list[np.ndarray]:
    """The states after each sub-step from the sweep's snapshots (X, Y after each diagonal, (n + 1, m) each):
    a list of (m, n, 2), one per sub-step, in input order (see `_drag`)."""
    history_x, history_y = np.stack([x for x, _ in snapshots]), np.stack([y for _, y in snapshots])
    entry, rows, frames = np.arange(sequence.shape[1])[:, None], np.arange(sequence.shape[0]), []
    for s in range(1, int(steps[0]) + 1):
        # entry k finished sub-step min(s, S) at diagonal min(s, S) + k
        done = np.minimum(s, steps)[None, :] + entry  # (n + 1, m)
        fx, fy = history_x[done - 1, entry, rows[None, :]], history_y[done - 1, entry, rows[None, :]]
        frames.append(_unwalk(fx, fy, sequence, order))
    return frames


def _chains(states: np.ndarray, node: np.ndarray, limit: float):
    """The drag's two chains per thread, states (m, n, 2) in sub-step order grasped at node (m,).

    Column c of X, Y walks state c outward from its grasped node g: entries 0..n-g-1 are nodes g..n-1,
    entries n-g..n are nodes g, g-1, ..., 0. The two entries that hold g are the gripper; each starts a
    chain with its own direction. U holds the direction each entry passes on to the next one. Returns
    the node index of each entry (m, n + 1); X, Y, UX, UY (n + 1, m); the entry where the second chain
    (side g-1 .. 0) starts (m,); the gripper's tangent (x, y), (m,) each; the cosine and sine of each
    segment's largest turn (n + 1, m), half `limit` for the segments touching the gripper.
    """
    m, n = states.shape[:2]
    rows = np.arange(m)
    sequence = _walk_order(node, n)
    X = np.ascontiguousarray(states[rows[:, None], sequence, 0].T)
    Y = np.ascontiguousarray(states[rows[:, None], sequence, 1].T)
    tx, ty = _gripper_tangent(states, node)
    restart = n - node
    UX, UY = np.empty_like(X), np.empty_like(Y)
    UX[0], UY[0] = tx, ty
    UX[restart, rows], UY[restart, rows] = -tx, -ty
    entry = np.arange(n + 1)[:, None]
    near_grip = (entry == 1) | (entry == restart + 1)
    cos_lim = np.where(near_grip, math.cos(0.5 * limit), math.cos(limit))
    sin_lim = np.where(near_grip, math.sin(0.5 * limit), math.sin(limit))
    return sequence, X, Y, UX, UY, restart, (tx, ty), (cos_lim, sin_lim)


def _walk_order(node: np.ndarray, n: int) -> np.ndarray:
    """Node index at each entry of each column: (m,) -> (m, n + 1), see `_drag`."""
    entry = np.arange(n + 1)
    g = node[:, None]
    return np.where(entry < n - g, g + entry, g - (entry - (n - g)))


def _unwalk(X, Y, sequence, order):
    """Columns back to states in input order: X, Y (n + 1, m) -> (m, n, 2)."""
    m, n = sequence.shape[0], sequence.shape[1] - 1
    out = np.empty((m, n, 2))
    rows = order[:, None]
    out[rows, sequence, 0] = X.T  # both entries of the grasped node hold the gripper
    out[rows, sequence, 1] = Y.T
    return out


def _gripper_tangent(states: np.ndarray, node: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangent of each thread at its grasped node: (m, n, 2), (m,) -> x (m,), y (m,).

    The bisector of the two segments at the node (the one segment at an end); (1, 0) when
    the segments are degenerate.
    """
    m, n = states.shape[:2]
    rows = np.arange(m)
    here = states[rows, node]
    before = here - states[rows, np.maximum(node - 1, 0)]
    after = states[rows, np.minimum(node + 1, n - 1)] - here
    t = _unit(before) + _unit(after)
    t = _unit(np.where((np.abs(t).sum(axis=1) > DEGENERATE)[:, None], t, np.array([1.0, 0.0])))
    return t[:, 0], t[:, 1]


def _unit(v: np.ndarray) -> np.ndarray:
    """Unit vectors of v (..., 2); zero vectors stay zero."""
    norm = np.sqrt((v ** 2).sum(axis=-1, keepdims=True))
    return np.where(norm > DEGENERATE, v / np.maximum(norm, DEGENERATE), 0.0)


def _follow(ax, ay, qx, qy, ux, uy, cos_lim, sin_lim, spacing, extensible=False):
    """Move each node q to the nearest point allowed by anchor a and reference direction u.

    All arrays of one shape, the limits (cosine and sine of the largest turn) too. The
    allowed points lie at distance `spacing` from a (up to `spacing` if extensible) within
    the cone around u. Returns the new node (x, y) and the next reference direction (x, y).
    """
    vx = qx - ax
    vy = qy - ay
    norm = np.sqrt(vx * vx + vy * vy)
    inverse = 1.0 / np.maximum(norm, DEGENERATE)
    along = (vx * ux + vy * uy) * inverse  # cosine and sine of the turn from u to v
    across = (ux * vy - uy * vx) * inverse
    # clamp the turn to the cone: keep it if inside, else the cone's edge on v's side
    across = np.where(along >= cos_lim, across, np.copysign(sin_lim, across))
    along = np.maximum(along, cos_lim)
    dx = along * ux - across * uy
    dy = along * uy + across * ux
    if extensible:  # the nearest point of the cone's sector: v projected on d, at most spacing
        length = np.clip(vx * dx + vy * dy, 0.0, spacing)
        short = length <= DEGENERATE
        length[short] = 0.0
        dx, dy = np.where(short, ux, dx), np.where(short, uy, dy)
    else:
        length = np.full_like(vx, spacing)
        on_anchor = np.nonzero(norm <= DEGENERATE)
        if on_anchor[0].size:
            dx[on_anchor], dy[on_anchor] = ux[on_anchor], uy[on_anchor]
    px = ax + length * dx
    py = ay + length * dy
    out = np.nonzero((np.abs(px) > FIELD_HALF) | (np.abs(py) > FIELD_HALF))
    if out[0].size:
        px[out], py[out], dx[out], dy[out] = _stop_at_edge(ax[out], ay[out], dx[out], dy[out], ux[out], uy[out], length[out])
    return px, py, dx, dy


def _stop_at_edge(ax, ay, dx, dy, ux, uy, spacing):
    """Shorten segments that would leave the field so that they end on the field's edge.

    Anchors a (inside the field), unit segment directions d, reference directions u and
    the segments' lengths `spacing`: all (C,). Returns the new points and the next reference directions (d, or u where the
    segment shrank to nothing), each as (x, y).
    """
    room = np.ones_like(ax)
    for a, d in ((ax, dx), (ay, dy)):
        step = spacing * d
        beyond = np.abs(a + step) > FIELD_HALF
        room = np.where(beyond, np.minimum(room, (np.copysign(FIELD_HALF, d) - a) / np.where(beyond, step, 1.0)), room)
    length = spacing * room
    short = length <= DEGENERATE
    px = np.minimum(np.maximum(ax + length * dx, -FIELD_HALF), FIELD_HALF)
    py = np.minimum(np.maximum(ay + length * dy, -FIELD_HALF), FIELD_HALF)
    return np.where(short, ax, px), np.where(short, ay, py), np.where(short, ux, dx), np.where(short, uy, dy)
