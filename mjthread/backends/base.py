"""The Backend interface every thread simulator implements.

A state is the (n, 2) array of node positions; batches are (B, n, 2). A backend turns a
batch of states plus one pick-and-place per state into the resulting states. Whatever else
a simulator needs (velocities, contacts) stays inside it.
"""

from __future__ import annotations

import abc

import numpy as np

from mjthread import validate
from mjthread.geometry import FIELD_HALF, RESOLUTION
from mjthread.raster import rasterize
from mjthread.shapes import GOAL_SHAPES


class Backend(abc.ABC):
    """A batched thread simulator behind the project's one interface."""

    name: str
    """Registry name ("kinematic", "mujoco")."""
    n_nodes: int
    """Nodes per thread."""
    spacing: float
    """Maximum distance between neighbouring nodes (field units)."""
    failures: int = 0
    """Manipulations that failed (diverged and were left undone) since the backend was made."""
    angle_limit: float
    """The largest turning angle between adjacent segments of the states it draws, radians."""

    def random_states(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """`count` random initial states, (count, n, 2), reproducible from `rng`."""
        return self.settle(self.draw(count, rng))

    def shape_states(self, count: int, rng: np.random.Generator, shapes: tuple[str, ...] = GOAL_SHAPES) -> np.ndarray:
        """`count` named shapes of `shapes` (`mjthread.shapes`) at random poses, each a state this
        backend holds: (count, n, 2), reproducible from `rng`."""
        return self.settle(self.draw(count, rng, "shapes", shapes))

    @abc.abstractmethod
    def draw(self, count: int, rng: np.random.Generator, goals: str = "random", shapes: tuple[str, ...] = GOAL_SHAPES) -> np.ndarray:
        """The random part of `random_states` (goals "random") or `shape_states` ("shapes", drawn from `shapes`):
        `count` states as drawn, (count, n, 2), before `settle`. Only this draws random numbers."""

    def settle(self, states: np.ndarray) -> np.ndarray:
        """Drawn states (B, n, 2) as this backend holds them at rest (a kinematic thread: as drawn);
        each row depends on its own input only."""
        return validate.states(states, n_nodes=self.n_nodes)

    def apply(self, states: np.ndarray, node: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Pick up `node` of each state and put it down at `target`.

        states (B, n, 2); node (B,) int, -1 = no manipulation; target (B, 2), clipped to
        the field. Returns the new states (B, n, 2); the inputs are not modified.
        """
        states = validate.states(states, n_nodes=self.n_nodes)
        batch = states.shape[0]
        node = validate.nodes(node, batch=batch, n_nodes=self.n_nodes)
        target = np.clip(validate.targets(target, batch=batch), -FIELD_HALF, FIELD_HALF)
        result = states.copy()
        moving = np.flatnonzero(node >= 0)
        if moving.size:
            result[moving] = self._manipulate(states[moving], node[moving], target[moving])
        return result

    @abc.abstractmethod
    def _manipulate(self, states: np.ndarray, node: np.ndarray, target: np.ndarray) -> np.ndarray:
        """`apply` for validated input where every node >= 0: (M, n, 2), (M,), (M, 2) -> (M, n, 2)."""

    def observe(self, states: np.ndarray, resolution: int = RESOLUTION) -> np.ndarray:
        """The CNN's view of each state: (B, n, 2) -> (B, R, R) uint8 in {0, 1}."""
        return rasterize(validate.states(states, n_nodes=self.n_nodes), resolution)

    def render(self, states: np.ndarray, *, size: int = 256) -> np.ndarray:
        """Pictures of the table for people: (B, n, 2) -> (B, size, size, 3) uint8.

        The default draws each thread as white lines on a dark table with numpy (no OpenGL);
        a backend with a camera returns its frames.
        """
        from mjthread.render import START, blank, draw_thread

        states = validate.states(states, n_nodes=self.n_nodes)
        size = validate.integer(size, "size", 8, validate.MAX_PICTURE)
        images = np.stack([blank(size) for _ in states])
        for image, state in zip(images, states):
            draw_thread(image, state, START, max(1.5, size / 120))
        return images

    def manipulation_images(self, state: np.ndarray, node: int, target: np.ndarray, *, count: int,
                            size: int = 256) -> np.ndarray:
        """`count` pictures of one manipulation from pick to result: (count, size, size, 3) uint8.

        state (n, 2), node (-1: nothing moves), target (2,). The default shows the state,
        then the result; backends that can show the motion override it.
        """
        count, node = validate.integer(count, "count", 1, validate.MAX_FRAMES), validate.node(node, self.n_nodes)
        state = validate.states(np.asarray(state)[None], n_nodes=self.n_nodes)
        after = self.apply(state, np.array([node]), np.asarray(target, dtype=np.float64)[None])
        images = self.render(np.concatenate([state, after]), size=size)
        return images[(np.arange(count) >= count // 2).astype(int)]

    def close(self) -> None:
        """Free what the backend holds outside Python (rendering contexts); it stays usable."""


def apply_unique(backend: Backend, states: np.ndarray, node: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, int]:
    """`backend.apply`, simulating each distinct (state, node, target) once.

    states (B, n, 2), node (B,), target (B, 2). Returns the new states (B, n, 2) and the
    number of distinct manipulations simulated. No-ops (node -1) are not simulated.
    """
    result = np.array(states, dtype=np.float64, copy=True)
    moving = np.flatnonzero(node >= 0)
    if moving.size == 0:
        return result, 0
    keys = np.concatenate([states[moving].reshape(moving.size, -1), node[moving, None], target[moving]], axis=1)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    rows = moving[first]
    result[moving] = backend.apply(states[rows], node[rows], target[rows])[inverse.reshape(-1)]
    return result, rows.size


def observe_unique(backend: Backend, states: np.ndarray, resolution: int) -> np.ndarray:
    """`backend.observe`, looking at each distinct state once: (B, n, 2) -> (B, R, R)."""
    flat = states.reshape(states.shape[0], -1)
    _, first, inverse = np.unique(flat, axis=0, return_index=True, return_inverse=True)
    return backend.observe(states[first], resolution)[inverse.reshape(-1)]
