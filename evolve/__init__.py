"""evolve: CPPN ensembles paint the kernels of a fully convolutional CNN; a GA evolves them.

The public API (README, docs/policy.md), stable across versions:

- training: `TrainConfig`, `preset`, `Run`;
- trained policies: `Policy`, `load_policy` (a shelf name or a file), `policies` (the shelf);
- the pieces: `Ensemble`, `Architecture`, `CPPN`, `CPPNConfig`, `PolicyConfig`,
  `input_maps`, `cnn_forward`, `decode`.

Everything else lives in the submodules and may change.
"""

from evolve.config import TrainConfig, preset
from evolve.cppn import CPPN, CPPNConfig
from evolve.ensemble import Architecture, Ensemble
from evolve.policy import PolicyConfig, cnn_forward, decode, input_maps
from evolve.run import Run
from evolve.shelf import Policy, policies
from evolve.shelf import load as load_policy

__all__ = [
    "Architecture",
    "CPPN",
    "CPPNConfig",
    "Ensemble",
    "Policy",
    "PolicyConfig",
    "Run",
    "TrainConfig",
    "cnn_forward",
    "decode",
    "input_maps",
    "load_policy",
    "policies",
    "preset",
]
