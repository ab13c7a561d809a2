"""The gripper's pick-and-place program, as a control sequence for batched rollouts.

A program drives the mocap gripper through piecewise-linear waypoints and holds the weld to
the grasped vertex active until its release step; after release the thread settles on its
own. The whole program is data (no callbacks), so `mujoco.batch.Batch.rollout` can step it
for every simulation of a call in C: before physics step k, each simulation's eq_active and
mocap_pos are set from `Program.control`.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from mjthread.backends.mujoco_scene import MujocoConfig, Scene

CONTROL_SPEC = int(mujoco.mjtState.mjSTATE_EQ_ACTIVE) | int(mujoco.mjtState.mjSTATE_MOCAP_POS)
"""State components a program sets before every step (columns in state-bit order)."""
PARKED = np.array([0.0, 0.0, -1.0])
"""Where the gripper waits when it holds nothing (under the table, out of the camera's view)."""


@dataclasses.dataclass(frozen=True)
class Program:
    """One gripper program per simulation (M simulations, W waypoints)."""

    grasp: np.ndarray
    """Vertex welded to the gripper, (M,) int64; -1: nothing is grasped (settle only)."""
    waypoints: np.ndarray
    """Gripper positions, (M, W, 3)."""
    times: np.ndarray
    """Step at which the gripper reaches each waypoint, (M, W) int64, non-decreasing from 0."""
    release: np.ndarray
    """First step with the weld inactive, (M,) int64 (0 when nothing is grasped)."""

    def __len__(self) -> int:
        return len(self.grasp)

    def gripper(self, ids: np.ndarray, first: int, count: int) -> np.ndarray:
        """Gripper positions during steps first .. first+count-1 of simulations ids: (A, count, 3).

        Before step k the gripper is where the piecewise-linear path is at time k + 1, so a
        phase of d steps ends exactly on its waypoint.
        """
        wp, times = self.waypoints[ids], self.times[ids]
        t = (first + 1 + np.arange(count))[None, :, None]  # (1, K, 1)
        start, length = times[:, None, :-1], np.maximum(np.diff(times, axis=1), 1)[:, None, :]
        fraction = np.clip((t - start) / length, 0.0, 1.0)  # (A, K, W-1)
        return wp[:, None, 0] + fraction @ np.diff(wp, axis=1)

    def control(self, scene: Scene, ids: np.ndarray, first: int, count: int) -> np.ndarray:
        """Rollout controls for steps first .. first+count-1 of simulations ids: (A, count, neq + 3)."""
        neq = scene.model.neq
        control = np.empty((len(ids), count, neq + 3))
        control[:, :, :neq] = scene.model.eq_active0
        steps = first + np.arange(count)
        grasped = self.grasp[ids] >= 0
        control[:, :, scene.weld] = grasped[:, None] & (steps[None, :] < self.release[ids][:, None])
        control[:, :, neq:] = self.gripper(ids, first, count)
        return control


def settle_program(count: int) -> Program:
    """Nothing grasped: the gripper stays parked and the thread settles."""
    return Program(
        grasp=np.full(count, -1, dtype=np.int64),
        waypoints=np.broadcast_to(PARKED, (count, 2, 3)).copy(),
        times=np.zeros((count, 2), dtype=np.int64),
        release=np.zeros(count, dtype=np.int64),
    )


def pick_and_place(config: MujocoConfig, positions: np.ndarray, node: np.ndarray, target: np.ndarray, rest_height: float) -> Program:
    """Grasp `node`, lift, move towards `target`, glide down onto it, hold, release.

    positions (M, n, 3) vertex positions at the start; node (M,) int >= 0; target (M, 2).
    The gripper starts on the grasped vertex (the weld's identity relpose then holds it where
    it is), rises by `config.lift`, travels towards the target and comes down onto it along
    the last `config.glide` of the way (so the thread hanging behind it is laid down on the
    table rather than pressed into it), all at `config.speed`, then holds for `config.hold`
    before it lets go. A move shorter than `config.glide` rises proportionally less.
    """
    m = len(node)
    start = positions[np.arange(m), node]
    down = np.concatenate([target, np.full((m, 1), rest_height)], axis=1)
    way = target - start[:, :2]
    length = np.sqrt((way ** 2).sum(axis=1, keepdims=True))
    run = np.minimum(length, config.glide) * np.divide(way, length, out=np.zeros_like(way), where=length > 0)
    # A move shorter than the glide lifts less, so that no descent is steeper than lift / glide.
    height = config.lift * (np.minimum(length / config.glide, 1.0) if config.glide > 0 else np.ones_like(length))
    up = np.concatenate([np.zeros((m, 2)), height], axis=1)
    approach = np.concatenate([target - run, start[:, 2:]], axis=1) + up
    waypoints = np.stack([start, start + up, approach, down, down], axis=1)
    moves = np.sqrt((np.diff(waypoints[:, :4], axis=1) ** 2).sum(axis=-1))  # (M, 3)
    durations = np.concatenate([config.steps(moves / config.speed), np.full((m, 1), int(round(config.hold / config.timestep)))], axis=1)
    times = np.concatenate([np.zeros((m, 1), dtype=np.int64), np.cumsum(durations, axis=1)], axis=1)
    return Program(grasp=node.astype(np.int64), waypoints=waypoints, times=times, release=times[:, -1].copy())
