"""`ThreadEnv`: one thread task at a time as a `dm_env.Environment`, on any backend.

For users who bring their own agents (a shelf policy's is `evolve.Policy.agent()`). An episode
is one task: drawn by `make_tasks` (a random start and a goal `moves` random moves away, an
independent random thread, or a named shape), or the next of a given `Tasks` batch, replayed in
order. Each step is one pick-and-place: the pick snaps to the node nearest the pick point if
one lies within `SNAP_RADIUS`, else nothing is picked up; the thread's point is put down at the
place point. The episode ends after `actions` steps or at a stop action, with reward minus the task
score (order-free for goals not made by moves: 0 is a solved task, -1 no progress); earlier
steps get reward 0.
"""

from __future__ import annotations

import dm_env
import numpy as np
from dm_env import specs

from mjthread import validate
from mjthread.backends import Backend, make_backend
from mjthread.geometry import FIELD_HALF, RESOLUTION, cell_to_point, snap_pick, task_score
from mjthread.tasks import GOALS, Tasks, make_tasks

ORDER_FREE_ACTIONS = 10
"""Actions per episode by default for goals not made by moves (random, shapes, a batch of them)."""


def decode_action(action, state: np.ndarray, resolution: int = RESOLUTION) -> tuple[int, np.ndarray, bool]:
    """The pick-and-place an action means for one state.

    action: float (5,) [pick_x, pick_y, place_x, place_y, stop] in table coordinates (stop >= 0.5
    ends the episode without moving), or integers (4,) [pick_row, pick_col, place_row, place_col],
    cells of the R x R grid (their centres). state (n, 2). Returns (node, target, stop): the node
    nearest the pick point, or -1 if none lies within SNAP_RADIUS (or the action stops); the place
    point, (2,); whether the action stops.
    """
    arr = np.asarray(action)
    if arr.shape == (4,) and np.issubdtype(arr.dtype, np.integer):
        if arr.min() < 0 or arr.max() >= resolution:
            raise ValueError(f"action cells must lie in 0..{resolution - 1}, got {arr.tolist()}")
        pick, place, stop = cell_to_point(arr[0], arr[1], resolution), cell_to_point(arr[2], arr[3], resolution), False
    elif arr.shape == (5,) and (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        arr = arr.astype(np.float64)
        if not np.isfinite(arr).all() or np.abs(arr[:4]).max() > FIELD_HALF + validate.FIELD_TOLERANCE:
            raise ValueError(f"action must hold points in the field [-1, 1]^2 and a stop flag, got {arr.tolist()}")
        pick, place, stop = arr[:2], np.clip(arr[2:4], -FIELD_HALF, FIELD_HALF), bool(arr[4] >= 0.5)  # clip: rounding
    else:
        raise ValueError(f"action must be 5 floats [pick_x, pick_y, place_x, place_y, stop] or 4 integers "
                         f"[pick_row, pick_col, place_row, place_col], got {arr.tolist()} ({arr.dtype})")
    return (-1 if stop else int(snap_pick(state, pick))), place, stop


class ThreadEnv(dm_env.Environment):
    """A dm_env environment over one task at a time.

    Observation: {"current": (R, R) uint8, "goal": (R, R) uint8}, the backend's `observe` of
    the thread now and of the goal (R = 48). Action: float64 (5,) [pick_x, pick_y, place_x,
    place_y, stop] (integer cells (4,) are also taken, see `decode_action`). Reward: 0 until the
    episode's last step, then minus the task score. Discount 1, and 0 at the end.

    moves: moves that make each goal (goals "moves"). actions: steps per episode (default: the
    moves for goals made by moves, else ORDER_FREE_ACTIONS). goals: "moves", "random" or
    "shapes". tasks: a `Tasks` batch played in order, again from its first after its last
    (then moves and goals come from it). seed: of the drawn tasks.
    """

    def __init__(self, backend: Backend | str, *, moves: int = 1, actions: int | None = None, goals: str = "moves",
                 tasks: Tasks | None = None, seed: int | None = None):
        self.backend = make_backend(backend) if isinstance(backend, str) else backend
        if not isinstance(self.backend, Backend):
            raise ValueError(f"backend must be a Backend or a backend name, got {backend!r}")
        self.moves = validate.integer(moves, "moves", 1, 100)
        self.goals = validate.choice(goals, "goals", GOALS)
        if tasks is not None:
            validate.instance(tasks, "tasks", Tasks)
            if tasks.start.shape[1] != self.backend.n_nodes:
                raise ValueError(f"tasks have {tasks.start.shape[1]} nodes per thread, the backend {self.backend.n_nodes}")
        self.tasks = tasks
        """The given task batch (None: tasks are drawn)."""
        made = tasks.moves if tasks is not None else (self.moves if self.goals == "moves" else 0)
        self.actions = validate.integer(actions, "actions", 1, 1000) if actions is not None else (made or ORDER_FREE_ACTIONS)
        """Steps per episode."""
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}")
        self._rng = np.random.default_rng(seed)
        self.task: Tasks | None = None
        """The current episode's task (one task)."""
        self.state: np.ndarray | None = None
        """The thread now, (n, 2)."""
        self._goal_image: np.ndarray | None = None
        self._steps = self._played = 0
        self._needs_reset = True

    def reset(self) -> dm_env.TimeStep:
        if self.tasks is not None:
            self.task = self.tasks.subset(np.array([self._played % len(self.tasks)]))
        else:
            self.task = make_tasks(self.backend, 1, moves=self.moves, rng=self._rng, goals=self.goals)
        self._played += 1
        self.state = self.task.start[0]
        current, goal = self.backend.observe(np.stack([self.state, self.task.goal[0]]))
        self._goal_image = goal
        self._steps = 0
        self._needs_reset = False
        return dm_env.restart(self._observation(current))

    def step(self, action) -> dm_env.TimeStep:
        if self._needs_reset:
            return self.reset()
        node, target, stop = decode_action(action, self.state)
        if not stop:
            self.state = self.backend.apply(self.state[None], np.array([node]), target[None])[0]
        self._steps += 1
        observation = self._observation(self.backend.observe(self.state[None])[0])
        if self._steps < self.actions and not stop:
            return dm_env.transition(reward=0.0, observation=observation)
        self._needs_reset = True
        score = task_score(self.state, self.task.start[0], self.task.goal[0], order_free=self.task.order_free)
        return dm_env.termination(reward=-float(score), observation=observation)

    def observation_spec(self):
        image = dict(shape=(RESOLUTION, RESOLUTION), dtype=np.uint8, minimum=0, maximum=1)
        return {"current": specs.BoundedArray(name="current", **image), "goal": specs.BoundedArray(name="goal", **image)}

    def action_spec(self):
        """[pick_x, pick_y, place_x, place_y, stop]: points in the field, stop >= 0.5 ends the episode."""
        return specs.BoundedArray(shape=(5,), dtype=np.float64, minimum=[-FIELD_HALF] * 4 + [0.0],
                                  maximum=[FIELD_HALF] * 4 + [1.0], name="action")

    def reward_spec(self):
        return specs.Array(shape=(), dtype=np.float64, name="reward")

    def discount_spec(self):
        return specs.BoundedArray(shape=(), dtype=np.float64, minimum=0.0, maximum=1.0, name="discount")

    def _observation(self, current: np.ndarray) -> dict[str, np.ndarray]:
        return {"current": current, "goal": self._goal_image.copy()}
