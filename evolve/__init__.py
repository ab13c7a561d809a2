"""evolve: CPPN ensembles paint the kernels of a fully convolutional CNN; a GA evolves them.

Public API (stable names): `Ensemble`, `Architecture`, `CPPN`, `cnn_forward`, `decode`.
"""

from evolve.cppn import CPPN, CPPNConfig, modify, random_cppn
from evolve.ensemble import Architecture, Ensemble, population_kernels
from evolve.paint import PaintCache, paint
from evolve.policy import cnn_forward, decode, reference_forward

__all__ = [
    "Architecture",
    "CPPN",
    "CPPNConfig",
    "Ensemble",
    "PaintCache",
    "cnn_forward",
    "decode",
    "modify",
    "paint",
    "population_kernels",
    "random_cppn",
    "reference_forward",
]
