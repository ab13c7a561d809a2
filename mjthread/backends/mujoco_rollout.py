"""Batched stepping of many thread simulations, with the rest test and the divergence guard.

All simulations of a call live in one `mujoco.batch.Batch` and advance together in C
threads, `check_every` steps per `Batch.rollout` call. Between calls, numpy checks the
batch at once: a simulation that has released its thread and come to rest (or reached the
settle cap) stops; one that went wrong stops and is marked failed. The checks happen at
the same steps for every simulation (multiples of `check_every` from its start), so a
simulation's result depends only on its own input, never on the rest of the batch or on
the number of threads.
"""

from __future__ import annotations

import dataclasses

import mujoco
import mujoco.batch
import numpy as np

from mjthread.backends.mujoco_program import CONTROL_SPEC, Program
from mjthread.backends.mujoco_scene import Scene
from mjthread.geometry import FIELD_HALF

WARNINGS = [mujoco.mjtWarning(w).name for w in range(mujoco.mjtWarning.mjNWARNING)]
"""Names of MuJoCo's warnings, by index."""
ESCAPE_MARGIN = 0.05
"""A vertex this far beyond the field's edge or below the table's surface has gone through
the rim or the table: the simulation diverged. (A vertex pressed into the table while the
gripper lowers the thread dips below its radius for a few steps; that is not divergence.)"""
CEILING = 1.0
"""A vertex above this height was thrown off the table: the simulation diverged."""


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What a batched run produced, for M simulations of n vertices."""

    positions: np.ndarray
    """Final vertex positions, (M, n, 3); meaningless where `failed`."""
    steps: np.ndarray
    """Physics steps each simulation ran, (M,) int64."""
    at_rest: np.ndarray
    """Whether each came to rest before the settle cap, (M,) bool."""
    failed: np.ndarray
    """Whether each diverged (NaN, a MuJoCo warning or error, a torn or escaped thread), (M,) bool."""
    reasons: list[str]
    """Why each failed ('' where it did not)."""
    frames: np.ndarray | None = None
    """With a stride: vertex positions every `stride` steps from step 0, (F, M, n, 3); a finished simulation repeats its last."""
    gripper: np.ndarray | None = None
    """With a stride: the gripper's position at the same steps, (F, M, 3)."""


def run(scene: Scene, positions: np.ndarray, program: Program, *, threads: int = 0, stride: int | None = None) -> Outcome:
    """Simulate each thread from rest at `positions` (M, n, 3) under its `program`.

    Stops each simulation once its weld is released and no vertex moves faster than
    `config.rest_speed`, or `config.settle` seconds after release, or when it diverges.
    With `stride`, also returns the positions every `stride` steps (for videos).
    """
    config, model = scene.config, scene.model
    m = len(positions)
    batch, qpos, qvel = _at_rest(scene, positions, program, threads)
    chunk = config.check_every
    settle_cap = program.release + int(config.steps(config.settle))
    steps = np.zeros(m, dtype=np.int64)
    at_rest = np.zeros(m, dtype=bool)
    failed = np.zeros(m, dtype=bool)
    reasons = [""] * m
    final = np.zeros((m, scene.n_nodes, 3))
    recorder = _Recorder(scene, positions, program, stride) if stride else None

    active = np.arange(m)
    first = 0
    while active.size:
        records = {"qpos": np.empty((len(active), chunk, model.nq))} if recorder else {}
        try:
            batch.rollout(chunk, control=program.control(scene, active, first, chunk), control_spec=CONTROL_SPEC,
                          record=tuple(records), ids=active, out=records)
        except mujoco.batch.SimulationError as error:  # the other simulations of the call ran on
            errored = np.isin(active, error.ids)
            for sim in active[errored]:
                failed[sim], reasons[sim] = True, f"MuJoCo error: {batch.error(int(sim))}"
            steps[active[errored]] = first
            active, records = active[~errored], {k: r[~errored] for k, r in records.items()}
        first += chunk
        if recorder and active.size:
            recorder.add(active, first - chunk, records["qpos"])
        if not active.size:
            break
        q, v = qpos[active], qvel[active]
        pos = scene.positions(q)
        why = _diverged(scene, q, v, pos, batch.warning[active])
        speed = np.sqrt((v[:, scene.vertex_dof] ** 2).sum(axis=-1)).max(axis=-1)
        released = first >= program.release[active]
        resting = released & (speed < config.rest_speed)
        done = (why != "") | resting | (first >= settle_cap[active])
        finished = active[done]
        final[finished] = pos[done]
        steps[finished] = first
        at_rest[finished] = resting[done] & (why[done] == "")
        for sim, reason in zip(finished, why[done]):
            if reason:
                failed[sim], reasons[sim] = True, reason
        active = active[~done]
    frames, gripper = recorder.result(final) if recorder else (None, None)
    return Outcome(final, steps, at_rest, failed, reasons, frames, gripper)


def _at_rest(scene: Scene, positions: np.ndarray, program: Program, threads: int):
    """A batch of M simulations at rest at `positions` (M, n, 3), each welded to its grasped vertex: the batch
    and its bound qpos and qvel."""
    batch = mujoco.batch.Batch(scene.model, len(positions), threads)
    batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    qpos, qvel = batch.bind("qpos"), batch.bind("qvel")
    qpos[:, scene.vertex_qpos] = scene.qpos(positions)
    qvel[:] = 0.0
    batch.expand("eq_obj2id")[:, scene.weld] = scene.vertex_body[np.maximum(program.grasp, 0)]
    return batch, qpos, qvel


def _diverged(scene: Scene, q, v, pos, warning) -> np.ndarray:
    """Why each simulation counts as diverged, '' where it does not: (A, nq), (A, nv), (A, n, 3), (A, W, 2) -> (A,) object."""
    config = scene.config
    finite = np.isfinite(q).all(axis=1) & np.isfinite(v).all(axis=1)
    pos = np.where(finite[:, None, None], pos, 0.0)
    longest = np.sqrt((np.diff(pos, axis=1) ** 2).sum(axis=-1)).max(axis=1)
    escaped = (np.abs(pos[..., :2]) > FIELD_HALF + ESCAPE_MARGIN).any(axis=(1, 2))
    thrown = ((pos[..., 2] < -ESCAPE_MARGIN) | (pos[..., 2] > CEILING)).any(axis=1)
    warned = warning[..., 1] > 0  # (lastinfo, number) per warning
    why = np.full(len(q), "", dtype=object)
    why[escaped | thrown] = "thread left the table"  # later lines take precedence
    why[longest > config.stretch_limit * config.spacing] = f"an edge stretched beyond {config.stretch_limit:g} x spacing"
    for row in np.flatnonzero(warned.any(axis=1)):
        names = [WARNINGS[w] for w in np.flatnonzero(warned[row])]
        why[row] = f"MuJoCo warning ({', '.join(names)})"
    why[~finite] = "non-finite state"
    return why


class _Recorder:
    """Vertex and gripper positions every `stride` steps, gathered from the rollouts' qpos records."""

    def __init__(self, scene: Scene, positions: np.ndarray, program: Program, stride: int):
        self.scene, self.program, self.stride = scene, program, stride
        self.frames = [positions.copy()]
        self.gripper = [self._gripper_at(np.arange(len(positions)), 0)]

    def _gripper_at(self, ids, step):
        """The gripper's position after `step` steps (its waypoint path at that time)."""
        if step == 0:
            return self.program.waypoints[ids, 0].copy()
        return self.program.gripper(ids, step - 1, 1)[:, 0]

    def add(self, ids: np.ndarray, first: int, qpos: np.ndarray) -> None:
        """Take frames from qpos records (A, K, nq) of steps first+1 .. first+K of simulations ids."""
        for k in range(qpos.shape[1]):
            step = first + k + 1
            if step % self.stride:
                continue
            frame, grip = self.frames[-1].copy(), self.gripper[-1].copy()
            frame[ids] = self.scene.positions(qpos[:, k])
            grip[ids] = self._gripper_at(ids, step)
            self.frames.append(frame)
            self.gripper.append(grip)

    def result(self, final: np.ndarray):
        """(F, M, n, 3) frames ending with the final positions, and (F, M, 3) gripper positions."""
        return np.stack([*self.frames, final]), np.stack([*self.gripper, self.gripper[-1]])
