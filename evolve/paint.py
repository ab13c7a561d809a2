"""Painting CPPNs into kernels: many genomes at once, each painted only once per size.

All nodes of all genomes to paint are laid out in one table and evaluated level by level
(leaves first, then hidden nodes by height), so the number of numpy calls depends on the
depth of the deepest tree, not on how many genomes there are.
"""

from __future__ import annotations

import collections
from typing import Sequence

import numpy as np
import torch

from evolve.cppn import CPPN


def kernel_coordinates(size: int) -> np.ndarray:
    """The four CPPN inputs at each kernel pixel centre: (4, size * size) float64.

    Pixel (i, j) of a size x size kernel has centre x = -1 + (2j + 1)/size and
    y = 1 - (2i + 1)/size (row 0 at the top, as in the images), so the kernel's centre
    pixel sits at (0, 0).
    """
    steps = (2.0 * np.arange(size) + 1.0) / size
    x = np.tile(steps - 1.0, size)
    y = np.repeat(1.0 - steps, size)  # not -(steps - 1): theta must see +0.0 on the x axis
    return np.stack([x, y, np.hypot(x, y), np.arctan2(y, x)])


def paint(cppns: Sequence[CPPN], size: int) -> np.ndarray:
    """Evaluate each CPPN on a size x size kernel: (len(cppns), size, size) float32 in [-1, 1]."""
    if size < 1:
        raise ValueError(f"kernel size must be >= 1, got {size}")
    count = len(cppns)
    if count == 0:
        return np.zeros((0, size, size), np.float32)
    table = _NodeTable(cppns)
    coords = kernel_coordinates(size)
    scale = np.array([c.scale for c in cppns])
    shift = np.array([c.shift for c in cppns])
    values = np.empty((table.size, size * size))
    leaves = np.flatnonzero(table.height == 0)
    owner, feature = table.owner[leaves], table.input[leaves]
    values[leaves] = scale[owner, feature][:, None] * coords[feature] + shift[owner, feature][:, None]
    for h in range(1, int(table.height.max()) + 1):
        nodes = np.flatnonzero(table.height == h)
        z = table.w1[nodes, None] * values[table.left[nodes]] + table.w2[nodes, None] * values[table.right[nodes]]
        ops = table.op[nodes]
        out = np.empty_like(z)
        for k, fn in enumerate(_FUNCTIONS):
            mask = ops == k
            if mask.any():
                out[mask] = fn(z[mask])
        values[nodes] = out
    kernels = np.clip(values[table.root], -1.0, 1.0)
    return kernels.reshape(count, size, size).astype(np.float32)


class PaintCache:
    """Kernels by (genome, size), least recently used dropped beyond `capacity`."""

    def __init__(self, capacity: int = 100_000):
        self.capacity = capacity
        self._store: collections.OrderedDict = collections.OrderedDict()
        self.painted = 0
        """Genomes painted so far (cache misses)."""
        self.reused = 0
        """Genome lookups served from the cache (hits)."""

    def __len__(self) -> int:
        return len(self._store)

    def kernels(self, cppns: Sequence[CPPN], size: int) -> np.ndarray:
        """Like `paint`, painting only genomes not seen before at this size."""
        missing = list(dict.fromkeys(c for c in cppns if (c, size) not in self._store))
        if missing:
            for cppn, kernel in zip(missing, paint(missing, size)):
                self._store[(cppn, size)] = kernel
        self.painted += len(missing)
        self.reused += len(cppns) - len(missing)
        out = np.empty((len(cppns), size, size), np.float32)
        for i, cppn in enumerate(cppns):
            key = (cppn, size)
            self._store.move_to_end(key)
            out[i] = self._store[key]
        while len(self._store) > self.capacity:
            self._store.popitem(last=False)
        return out


class TorchPainter:
    """Many CPPNs as one table of torch tensors: paint on any device, and differentiate the
    kernels with respect to every connection weight, input scale and input shift.

    `parameters` are w1, w2 (one per node, unused at leaves) and scale, shift (count, 4);
    `cppns()` rebuilds the genomes with the tensors' current values (same trees).
    """

    def __init__(self, cppns: Sequence[CPPN], *, device: str | torch.device = "cpu", dtype=torch.float64,
                 requires_grad: bool = False):
        self.table = table = _NodeTable(cppns)
        self.ops = [c.tree[0] for c in cppns]
        make = lambda values: torch.tensor(np.asarray(values), dtype=dtype, device=device).requires_grad_(requires_grad)
        self.w1, self.w2 = make(table.w1), make(table.w2)
        self.scale, self.shift = make([c.scale for c in cppns]), make([c.shift for c in cppns])
        index = lambda values: torch.as_tensor(values, device=device)
        self._levels = [(index(nodes), index(table.left[nodes]), index(table.right[nodes]), index(table.op[nodes]))
                        for h in range(1, int(table.height.max()) + 1) for nodes in [np.flatnonzero(table.height == h)]]
        leaves = np.flatnonzero(table.height == 0)
        self._leaves = index(leaves), index(table.owner[leaves]), index(table.input[leaves])
        self._root = index(table.root)

    @property
    def parameters(self) -> list[torch.Tensor]:
        return [self.w1, self.w2, self.scale, self.shift]

    def paint(self, size: int) -> torch.Tensor:
        """The kernels (count, size, size) in [-1, 1], in the tensors' dtype and device (as `paint`)."""
        coords = torch.as_tensor(kernel_coordinates(size), dtype=self.w1.dtype, device=self.w1.device)
        leaves, owner, feature = self._leaves
        values = torch.zeros((self.table.size, size * size), dtype=self.w1.dtype, device=self.w1.device)
        values = values.index_put((leaves,), self.scale[owner, feature, None] * coords[feature] + self.shift[owner, feature, None])
        for nodes, left, right, ops in self._levels:
            z = self.w1[nodes, None] * values[left] + self.w2[nodes, None] * values[right]
            out = torch.stack([torch.sin(z), torch.cos(z), torch.exp(-z * z), torch.tanh(z)])
            out = out.gather(0, ops[None, :, None].expand(1, *z.shape))[0]
            values = values.index_put((nodes,), out)
        return values[self._root].clamp(-1.0, 1.0).reshape(-1, size, size)

    def cppns(self) -> list[CPPN]:
        """The genomes with the current parameter values."""
        t = self.table
        w1, w2 = self.w1.detach().cpu().tolist(), self.w2.detach().cpu().tolist()
        left, right, op, height, inputs = t.left.tolist(), t.right.tolist(), t.op.tolist(), t.height.tolist(), t.input.tolist()

        def tree(i):
            return inputs[i] if height[i] == 0 else (op[i], w1[i], w2[i], tree(left[i]), tree(right[i]))

        scale, shift = self.scale.detach().cpu().tolist(), self.shift.detach().cpu().tolist()
        return [CPPN(tree(int(r)), tuple(a), tuple(b)) for r, a, b in zip(t.root, scale, shift)]


def _gauss(z):
    return np.exp(-z * z)


_FUNCTIONS = (np.sin, np.cos, _gauss, np.tanh)  # in the order of evolve.cppn.OPS


class _NodeTable:
    """All nodes of many trees as flat arrays, children before parents."""

    def __init__(self, cppns: Sequence[CPPN]):
        columns = collections.defaultdict(list)
        self.root = np.empty(len(cppns), np.int64)
        for owner, cppn in enumerate(cppns):
            self.root[owner] = self._add(cppn.tree, owner, columns)
        self.size = len(columns["height"])
        for name in ("height", "owner", "input", "op", "left", "right"):
            setattr(self, name, np.asarray(columns[name], dtype=np.int64))
        self.w1 = np.asarray(columns["w1"], dtype=np.float64)
        self.w2 = np.asarray(columns["w2"], dtype=np.float64)

    @staticmethod
    def _add(tree, owner, columns) -> int:
        if isinstance(tree, int):
            row = dict(height=0, owner=owner, input=tree, op=-1, left=-1, right=-1, w1=0.0, w2=0.0)
        else:
            op, w1, w2, left, right = tree
            li, ri = _NodeTable._add(left, owner, columns), _NodeTable._add(right, owner, columns)
            height = 1 + max(columns["height"][li], columns["height"][ri])
            row = dict(height=height, owner=owner, input=0, op=op, left=li, right=ri, w1=w1, w2=w2)
        for key, value in row.items():
            columns[key].append(value)
        return len(columns["height"]) - 1

