"""`ThreadEnv`: one thread task at a time as a `dm_env.Environment`, on any backend.

For users who bring their own agents. An episode is one task from `make_tasks` (a random
start and the goal `moves` random moves away, both made by the backend). Each step is one
pick-and-place: the agent names a pick cell and a place cell of the R x R grid; the pick
snaps to the node nearest the pick cell's centre if one lies within `SNAP_RADIUS`, else
nothing is picked up; the place is the place cell's centre. After `moves` steps the episode
ends with reward minus the task score (0 is a solved task, -1 no progress); earlier steps
get reward 0.
"""

from __future__ import annotations

import dm_env
import numpy as np
from dm_env import specs

from mjthread import validate
from mjthread.backends import Backend, make_backend
from mjthread.geometry import RESOLUTION, cell_to_point, snap_pick, task_score
from mjthread.tasks import Tasks, make_tasks


def decode_action(action, state: np.ndarray, resolution: int = RESOLUTION) -> tuple[int, np.ndarray]:
    """The pick-and-place an action means for one state.

    action: [pick_row, pick_col, place_row, place_col], integers in [0, R); state (n, 2).
    Returns (node, target): the node nearest the pick cell's centre, or -1 if none lies
    within SNAP_RADIUS; the place cell's centre, (2,).
    """
    arr = np.asarray(action)
    if arr.shape != (4,) or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"action must be 4 integers [pick_row, pick_col, place_row, place_col], got {arr.tolist()} ({arr.dtype})")
    if arr.min() < 0 or arr.max() >= resolution:
        raise ValueError(f"action cells must lie in 0..{resolution - 1}, got {arr.tolist()}")
    pick = cell_to_point(arr[0], arr[1], resolution)
    place = cell_to_point(arr[2], arr[3], resolution)
    return int(snap_pick(state, pick)), place


class ThreadEnv(dm_env.Environment):
    """A dm_env environment over one task at a time.

    Observation: {"current": (R, R) uint8, "goal": (R, R) uint8}, the backend's `observe`
    of the thread now and of the goal (R = 48). Action: int64 (4,) [pick_row, pick_col,
    place_row, place_col]. Reward: 0 until the episode's last step, then minus the task
    score D(final, goal) / D(start, goal). Discount 1, and 0 at the end.
    """

    def __init__(self, backend: Backend | str, *, moves: int = 1, seed: int | None = None):
        self.backend = make_backend(backend) if isinstance(backend, str) else backend
        if not isinstance(self.backend, Backend):
            raise ValueError(f"backend must be a Backend or a backend name, got {backend!r}")
        self.moves = validate.integer(moves, "moves", 1, 100)
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}")
        self._rng = np.random.default_rng(seed)
        self.task: Tasks | None = None
        """The current episode's task (one task)."""
        self.state: np.ndarray | None = None
        """The thread now, (n, 2)."""
        self._goal_image: np.ndarray | None = None
        self._steps = 0
        self._needs_reset = True

    def reset(self) -> dm_env.TimeStep:
        self.task = make_tasks(self.backend, 1, moves=self.moves, rng=self._rng)
        self.state = self.task.start[0]
        current, goal = self.backend.observe(np.stack([self.state, self.task.goal[0]]))
        self._goal_image = goal
        self._steps = 0
        self._needs_reset = False
        return dm_env.restart(self._observation(current))

    def step(self, action) -> dm_env.TimeStep:
        if self._needs_reset:
            return self.reset()
        node, target = decode_action(action, self.state)
        self.state = self.backend.apply(self.state[None], np.array([node]), target[None])[0]
        self._steps += 1
        observation = self._observation(self.backend.observe(self.state[None])[0])
        if self._steps < self.moves:
            return dm_env.transition(reward=0.0, observation=observation)
        self._needs_reset = True
        score = task_score(self.state, self.task.start[0], self.task.goal[0])
        return dm_env.termination(reward=-float(score), observation=observation)

    def observation_spec(self):
        image = dict(shape=(RESOLUTION, RESOLUTION), dtype=np.uint8, minimum=0, maximum=1)
        return {"current": specs.BoundedArray(name="current", **image), "goal": specs.BoundedArray(name="goal", **image)}

    def action_spec(self):
        return specs.BoundedArray(shape=(4,), dtype=np.int64, minimum=0, maximum=RESOLUTION - 1, name="action")

    def reward_spec(self):
        return specs.Array(shape=(), dtype=np.float64, name="reward")

    def discount_spec(self):
        return specs.BoundedArray(shape=(), dtype=np.float64, minimum=0.0, maximum=1.0, name="discount")

    def _observation(self, current: np.ndarray) -> dict[str, np.ndarray]:
        return {"current": current, "goal": self._goal_image.copy()}
