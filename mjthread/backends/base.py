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


class Backend(abc.ABC):
    """A batched thread simulator behind the project's one interface."""

    name: str
    """Registry name ("kinematic", "mujoco")."""
    n_nodes: int
    """Nodes per thread."""
    spacing: float
    """Maximum distance between neighbouring nodes (field units)."""

    @abc.abstractmethod
    def random_states(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """`count` random initial states, (count, n, 2), reproducible from `rng`."""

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
