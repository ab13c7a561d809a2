"""An individual of the GA: one CPPN per kernel of the fixed-architecture CNN."""

from __future__ import annotations

import dataclasses
import json
from typing import Sequence

import numpy as np
import torch

from evolve.cppn import CPPN, CPPNConfig, random_cppn
from evolve.paint import PaintCache, TorchPainter, paint
from mjthread import validate

FORMAT = "evolve.ensemble/1"
"""Tag of the ensemble JSON format."""


MAX_LAYERS, MAX_MAPS, MAX_KERNEL = 64, 1024, 255
"""Limits of an Architecture: layers, maps per layer, kernel side."""


@dataclasses.dataclass(frozen=True)
class Architecture:
    """The CNN's layers: (input maps, output maps) per convolution, and the kernel size."""

    layers: tuple[tuple[int, int], ...] = ((2, 8), (8, 8), (8, 8), (8, 2))
    """(in, out) maps of each convolution layer; Table I of the paper by default (the first
    layer takes the policy's input maps, the last gives the pick and place maps)."""
    kernel_size: int = 17
    """Kernel side at the 48x48 field resolution (odd)."""

    def __post_init__(self):
        if not isinstance(self.layers, (list, tuple)) or not self.layers or len(self.layers) > MAX_LAYERS or any(
                not isinstance(layer, (list, tuple)) or len(layer) != 2 for layer in self.layers):
            raise ValueError(f"layers must be 1..{MAX_LAYERS} (in, out) pairs, got {self.layers!r}")
        layers = tuple(tuple(validate.integer(v, "layers", 1, MAX_MAPS) for v in layer) for layer in self.layers)
        object.__setattr__(self, "layers", layers)
        if layers[-1][1] != 2:
            raise ValueError(f"layers: the last layer must give 2 maps (pick, place), got {layers[-1][1]}")
        for k, (a, b) in enumerate(zip(layers, layers[1:])):
            if a[1] != b[0]:
                raise ValueError(f"layers: layer {k} gives {a[1]} maps but layer {k + 1} takes {b[0]}")
        object.__setattr__(self, "kernel_size", validate.odd(self.kernel_size, "kernel_size", MAX_KERNEL))

    @property
    def slots(self) -> int:
        """Number of kernels (= CPPNs per ensemble): 160 for Table I."""
        return sum(i * o for i, o in self.layers)

    @property
    def layer_slots(self) -> list[slice]:
        """The slot range of each layer; within a layer slots run over (out, in) row-major."""
        out, start = [], 0
        for i, o in self.layers:
            out.append(slice(start, start + i * o))
            start += i * o
        return out

    def per_layer(self, flat):
        """Kernels (..., slots, k, k), numpy or torch, -> per layer, each (..., out, in, k, k)."""
        if getattr(flat, "ndim", 0) < 3 or flat.shape[-3] != self.slots:
            raise ValueError(f"per_layer: kernels must be (..., {self.slots}, k, k), got {getattr(flat, 'shape', type(flat).__name__)}")
        lead, k = flat.shape[:-3], flat.shape[-1]
        return [flat[..., s, :, :].reshape(*lead, o, i, k, k) for s, (i, o) in zip(self.layer_slots, self.layers)]

    def kernel_size_at(self, resolution: int, base_resolution: int = 48) -> int:
        """Kernel side for another field resolution, scaled with it and kept odd (96 -> 33)."""
        resolution, base_resolution = (validate.integer(v, n, 1, 10**4) for v, n in ((resolution, "resolution"), (base_resolution, "base_resolution")))
        return int(round((self.kernel_size - 1) * resolution / base_resolution)) // 2 * 2 + 1

    def to_dict(self) -> dict:
        return {"layers": [list(layer) for layer in self.layers], "kernel_size": self.kernel_size}


@dataclasses.dataclass(frozen=True)
class Ensemble:
    """One CPPN per kernel slot of `architecture`."""

    cppns: tuple[CPPN, ...]
    """The genomes, in slot order (see Architecture.layer_slots)."""
    architecture: Architecture = Architecture()
    """The CNN they paint."""

    def __post_init__(self):
        validate.instance(self.cppns, "cppns", tuple, CPPN), validate.instance(self.architecture, "architecture", Architecture)
        if len(self.cppns) != self.architecture.slots:
            raise ValueError(f"ensemble has {len(self.cppns)} CPPNs, its architecture needs {self.architecture.slots}")

    @classmethod
    def random(cls, rng: np.random.Generator, architecture: Architecture = Architecture(),
               config: CPPNConfig = CPPNConfig()) -> "Ensemble":
        """A random individual."""
        for value, name, kind in ((rng, "rng", np.random.Generator), (architecture, "architecture", Architecture), (config, "config", CPPNConfig)):
            if not isinstance(value, kind):
                raise ValueError(f"{name} must be of type {kind.__name__}, got {value!r}")
        return cls(tuple(random_cppn(rng, config) for _ in range(architecture.slots)), architecture)

    def kernels(self, size: int | None = None, cache: PaintCache | None = None) -> list[np.ndarray]:
        """The CNN's kernels per layer, each (out, in, size, size) float32 in [-1, 1].

        `size` defaults to the architecture's kernel size; any odd size works (resolution-free).
        """
        size = self.architecture.kernel_size if size is None else validate.odd(size, "size", MAX_KERNEL)
        if cache is not None and not isinstance(cache, PaintCache):
            raise ValueError(f"cache must be a PaintCache, got {cache!r}")
        flat = cache.kernels(self.cppns, size) if cache is not None else paint(self.cppns, size)
        return self.architecture.per_layer(flat)

    def to_json(self) -> str:
        """The portable, resolution-free artefact: architecture and genomes as JSON."""
        return json.dumps({"format": FORMAT, "architecture": self.architecture.to_dict(),
                           "cppns": [c.to_dict() for c in self.cppns]})

    @classmethod
    def from_json(cls, text: str) -> "Ensemble":
        """Inverse of `to_json`; malformed input raises one ValueError saying what is wrong."""
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, TypeError) as exc:
            raise ValueError(f"ensemble JSON does not parse: {exc}") from None
        return cls.from_dict(data)

    @classmethod
    def from_dict(cls, data) -> "Ensemble":
        """Inverse of json.loads(to_json())."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ValueError(f"not an ensemble: expected an object with format {FORMAT!r}")
        arch = validate.keys(data.get("architecture"), "ensemble JSON: architecture", ("layers", "kernel_size"))
        try:
            architecture = Architecture(arch["layers"], arch["kernel_size"])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"ensemble JSON: {exc}") from None
        cppns = data.get("cppns")
        if not isinstance(cppns, list):
            raise ValueError("ensemble JSON: cppns must be a list")
        return cls(tuple(CPPN.from_dict(c, f"cppns[{k}]") for k, c in enumerate(cppns)), architecture)


def population_kernels(ensembles: Sequence[Ensemble], size: int | None = None,
                       cache: PaintCache | None = None, device: str | None = None) -> list:
    """Kernels of a whole population, per layer (P, out, in, size, size) float32.

    All genomes are painted in one batched call (through `cache` when given). With a
    `device` other than the CPU, each distinct genome is painted there by the torch painter
    (float32) and the kernels are torch tensors on that device.
    """
    architecture = ensembles[0].architecture
    if any(e.architecture != architecture for e in ensembles):
        raise ValueError("population_kernels: all ensembles must share one architecture")
    size = architecture.kernel_size if size is None else size
    genomes = [c for e in ensembles for c in e.cppns]
    if device is not None and torch.device(device).type != "cpu":
        distinct = list(dict.fromkeys(genomes))
        where = {cppn: k for k, cppn in enumerate(distinct)}
        painted = TorchPainter(distinct, device=device, dtype=torch.float32).paint(size)
        flat = painted[torch.as_tensor([where[c] for c in genomes], device=painted.device)]
    else:
        flat = (cache.kernels(genomes, size) if cache is not None else paint(genomes, size))
    return architecture.per_layer(flat.reshape(len(ensembles), architecture.slots, size, size))
