"""The MuJoCo physics backend: a cable on a table, grasped by a mocap gripper, seen by a camera.

`make_backend("mujoco", **options)` builds a `MujocoBackend`; the options are the fields of
`MujocoConfig` (physics, gripper program, guard, camera). The public state is the same
(n, 2) array of node (vertex) positions as the kinematic backend's, so tasks, the metric,
rasterisation and evaluation are shared; velocities, twist and contacts live only inside
one `apply` call, which starts every thread at rest on the table.

A manipulation welds the gripper to the node's vertex where it lies (identity relpose, no
jump), lifts it, carries it towards the target and glides it down onto it, holds, lets go,
and lets the thread settle until it is at rest (or the settle cap). All manipulations of a
call are stepped together in C threads (`mujoco_rollout`). One that diverges (NaN, a MuJoCo
warning or error, a torn thread, a vertex through the rim or the table) is not raised: it
is logged and counted in `failures`, flagged in `last_failed`, and its state is returned
unchanged, so it scores as no manipulation.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import math

import numpy as np

from mjthread import validate
from mjthread.backends import mujoco_rollout
from mjthread.backends.base import Backend
from mjthread.backends.mujoco_camera import Camera
from mjthread.backends.mujoco_program import PARKED, pick_and_place, settle_program
from mjthread.backends.mujoco_scene import MujocoConfig, Scene
from mjthread.geometry import FIELD_HALF, RESOLUTION
from mjthread.shapes import GOAL_SHAPES, draw_threads

log = logging.getLogger(__name__)

OFF_TABLE = 0.2
"""A settled vertex higher than this many cable radii above its rest height is off the table."""


@dataclasses.dataclass(frozen=True)
class ManipulationFrames:
    """A batch of manipulations sampled every `stride` physics steps (F frames, B states, n nodes)."""

    vertices: np.ndarray
    """Vertex positions, (F, B, n, 3); frame 0 is the start, the last frame the settled end."""
    gripper: np.ndarray
    """Gripper position, (F, B, 3)."""
    holding: np.ndarray
    """Whether the gripper holds its vertex, (F, B) bool."""
    result: np.ndarray
    """What `apply` returns for the same input, (B, n, 2)."""
    failed: np.ndarray
    """Which manipulations diverged (their frames are then not meaningful), (B,) bool."""
    seconds_per_frame: float
    """Simulated time between frames."""


PHYSICS_STRIDE = 5
"""Physics steps between the frames taken of a manipulation for pictures (resampled afterwards)."""


class MujocoBackend(Backend):
    """The MuJoCo cable, stepped in batches, observed through the top camera."""

    name = "mujoco"
    Config = MujocoConfig

    def __init__(self, **options):
        self.config = MujocoConfig(**options)
        self.scene = Scene(self.config)
        self.n_nodes = self.config.n_nodes
        self.spacing = self.config.spacing
        self.angle_limit = math.radians(self.config.shape_angle)
        self.failures = 0
        """Simulations that diverged since this backend was made (manipulations and settles)."""
        self.last_failed = np.zeros(0, dtype=bool)
        """Which rows of the last `apply` diverged, (B,) bool."""
        self.last_steps = np.zeros(0, dtype=np.int64)
        """Physics steps each row of the last `apply` took, (B,) (0 for node = -1)."""
        self.last_at_rest = np.zeros(0, dtype=bool)
        """Which rows of the last `apply` came to rest before the settle cap, (B,) bool (True for node = -1)."""
        self.last_off_table = np.zeros(0, dtype=bool)
        """Which rows of the last `apply` ended with a vertex more than `OFF_TABLE` radii above its
        rest height (propped up by its rigid edges, or against the rim), (B,) bool."""
        self._camera: Camera | None = None
        self._last: mujoco_rollout.Outcome | None = None
        self.scene.rest_height = self._rest_height()

    def draw(self, count: int, rng: np.random.Generator, goals: str = "random", shapes: tuple[str, ...] = GOAL_SHAPES) -> np.ndarray:
        """Kinematic random walks or named shapes (`mjthread.shapes`) within `shape_angle`, before
        they are laid on the table: (count, n, 2)."""
        cfg = self.config
        return draw_threads(goals, validate.integer(count, "count", 1, validate.MAX_BATCH), cfg.n_nodes, cfg.spacing, self.angle_limit, rng, shapes)

    def settle(self, states: np.ndarray) -> np.ndarray:
        """Drawn states (B, n, 2) laid on the table and simulated until they rest: (B, n, 2)."""
        states = validate.states(states, n_nodes=self.n_nodes)
        return self._result(states, self._run(states, settle_program(len(states)), "settle"))

    def apply(self, states: np.ndarray, node: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Pick up `node` of each state and put it down at `target` (see `Backend.apply`).

        Also sets `last_failed`, `last_steps`, `last_at_rest` and `last_off_table` for the rows
        of this call.
        """
        self._last = None
        result = super().apply(states, node, target)
        moving = np.flatnonzero(np.asarray(node) >= 0)
        self.last_failed = np.zeros(len(result), dtype=bool)
        self.last_steps = np.zeros(len(result), dtype=np.int64)
        self.last_at_rest = np.ones(len(result), dtype=bool)
        self.last_off_table = np.zeros(len(result), dtype=bool)
        if self._last is not None:
            self.last_failed[moving] = self._last.failed
            self.last_steps[moving] = self._last.steps
            self.last_at_rest[moving] = self._last.at_rest
            lifted = self._last.positions[..., 2].max(axis=1) - self.scene.rest_height
            self.last_off_table[moving] = ~self._last.failed & (lifted > OFF_TABLE * self.config.radius)
        return result

    def _manipulate(self, states, node, target):
        outcome = self._run(states, self._program(states, node, target), "manipulation")
        self._last = outcome
        return self._result(states, outcome)

    def manipulation_frames(self, states: np.ndarray, node: np.ndarray, target: np.ndarray, *, stride: int = 5) -> ManipulationFrames:
        """The manipulations of `apply(states, node, target)`, every `stride` physics steps, for videos.

        Arguments as in `apply`; rows with node = -1 stay still. The physics is the same as
        `apply`'s, so `result` equals what `apply` returns.
        """
        stride = validate.positive_int(stride, "stride")
        states = validate.states(states, n_nodes=self.n_nodes)
        batch = len(states)
        node = validate.nodes(node, batch=batch, n_nodes=self.n_nodes)
        target = np.clip(validate.targets(target, batch=batch), -FIELD_HALF, FIELD_HALF)
        moving = np.flatnonzero(node >= 0)
        still = self._lift(states)
        result, failed = states.copy(), np.zeros(batch, dtype=bool)
        if not moving.size:
            return ManipulationFrames(still[None], np.broadcast_to(PARKED, (1, batch, 3)).copy(),
                                      np.zeros((1, batch), bool), result, failed, self.config.timestep * stride)
        program = self._program(states[moving], node[moving], target[moving])
        outcome = self._run(states[moving], program, "manipulation", stride=stride)
        result[moving] = self._result(states[moving], outcome)
        failed[moving] = outcome.failed
        count = len(outcome.frames)
        vertices = np.broadcast_to(still, (count, *still.shape)).copy()
        vertices[:, moving] = outcome.frames
        gripper = np.broadcast_to(PARKED, (count, batch, 3)).copy()
        gripper[:, moving] = outcome.gripper
        holding = np.zeros((count, batch), dtype=bool)
        holding[:, moving] = (np.arange(count) * stride)[:, None] < program.release[None, :]
        holding[-1] = False
        return ManipulationFrames(vertices, gripper, holding, result, failed, self.config.timestep * stride)

    def observe(self, states: np.ndarray, resolution: int = RESOLUTION) -> np.ndarray:
        """The CNN's view, (B, n, 2) -> (B, R, R) uint8: the top camera's mask, or the direct raster.

        With `observation="render"` (the default) each state is rendered offscreen (EGL) by
        the top camera as a segmentation mask at `render_scale` pixels per cell and
        any-pooled to R x R; with `observation="raster"` it is `mjthread.rasterize`.
        """
        if self.config.observation == "raster":
            return super().observe(states, resolution)
        states = validate.states(states, n_nodes=self.n_nodes)
        resolution = validate.integer(resolution, "resolution", 1, validate.MAX_RESOLUTION)
        return self.camera.masks(self._lift(states), resolution)

    def manipulation_images(self, state, node, target, *, count, size=256):
        """The top camera's frames of the manipulation, gripper included, resampled to `count`."""
        count, node = validate.integer(count, "count", 1, validate.MAX_FRAMES), validate.node(node, self.n_nodes)
        if node < 0:
            return self.render(np.asarray(state)[None], size=size)[np.zeros(count, int)]
        frames = self.manipulation_frames(np.asarray(state)[None], np.array([node]), np.asarray(target, dtype=np.float64)[None],
                                          stride=PHYSICS_STRIDE)
        picks = np.round(np.linspace(0, len(frames.vertices) - 1, count)).astype(int)
        return self.render(frames.vertices[picks, 0], size=size, gripper=frames.gripper[picks, 0])

    def render(self, states: np.ndarray, *, size: int = 256, gripper: np.ndarray | None = None) -> np.ndarray:
        """RGB pictures of the table from the top camera, for people: (B, n, 2) or (B, n, 3) -> (B, size, size, 3) uint8.

        2D states lie on the table; 3D ones (e.g. `ManipulationFrames.vertices[f]`) are drawn
        where they are. `gripper` (B, 3) also draws the gripper.
        """
        arr = np.asarray(states, dtype=np.float64)
        if arr.ndim == 3 and arr.shape[-1] == 3:
            if arr.shape[1] != self.n_nodes or not np.isfinite(arr).all():
                raise ValueError(f"states must be finite, shape (B, {self.n_nodes}, 2 or 3), got {arr.shape}")
            positions = arr
        else:
            positions = self._lift(validate.states(arr, n_nodes=self.n_nodes))
        if gripper is not None:
            gripper = np.asarray(gripper, dtype=np.float64)
            if gripper.shape != (len(positions), 3) or not np.isfinite(gripper).all():
                raise ValueError(f"gripper must be finite, shape ({len(positions)}, 3), got {gripper.shape}")
        return self.camera.frames(positions, size=validate.integer(size, "size", 8, validate.MAX_PICTURE), gripper=gripper)

    @property
    def camera(self) -> Camera:
        """The top camera (its EGL contexts are made on first use)."""
        if self._camera is None:
            self._camera = Camera(self.scene, view=self.config.camera, scale=self.config.render_scale)
        return self._camera

    def close(self) -> None:
        """Free the camera's EGL contexts (the backend stays usable)."""
        if self._camera is not None:
            self._camera.close()
            self._camera = None

    def _lift(self, states: np.ndarray) -> np.ndarray:
        """2D states (B, n, 2) -> vertex positions resting on the table (B, n, 3)."""
        return np.concatenate([states, np.full((*states.shape[:2], 1), self.scene.rest_height)], axis=-1)

    def _program(self, states, node, target):
        return pick_and_place(self.config, self._lift(states), node, target, self.scene.rest_height)

    def _run(self, states, program, what: str, stride: int | None = None) -> mujoco_rollout.Outcome:
        outcome = mujoco_rollout.run(self.scene, self._lift(states), program, threads=self.config.threads, stride=stride)
        failed = int(outcome.failed.sum())
        if failed:
            self.failures += failed
            reasons = collections.Counter(r for r in outcome.reasons if r)
            log.warning("%d of %d %ss diverged and were left undone (%s)", failed, len(states), what,
                        "; ".join(f"{n}x {r}" for r, n in reasons.most_common()))
        return outcome

    def _result(self, states: np.ndarray, outcome: mujoco_rollout.Outcome) -> np.ndarray:
        """Settled xy clipped into the field, or the input where the simulation diverged: (M, n, 2)."""
        settled = np.clip(outcome.positions[..., :2], -FIELD_HALF, FIELD_HALF)
        return np.where(outcome.failed[:, None, None], states, settled)

    def _rest_height(self) -> float:
        """Height of a vertex resting on the table: settle a straight thread and measure it."""
        length = (self.n_nodes - 1) * self.spacing
        straight = np.stack([np.linspace(-length / 2, length / 2, self.n_nodes), np.zeros(self.n_nodes)], axis=1)
        positions = np.concatenate([straight, np.full((self.n_nodes, 1), self.config.radius)], axis=1)[None]
        outcome = mujoco_rollout.run(self.scene, positions, settle_program(1), threads=1)
        if outcome.failed[0]:
            log.warning("a straight thread diverged on the table (%s): these options will not simulate", outcome.reasons[0])
            return self.config.radius
        return float(outcome.positions[0, :, 2].mean())
