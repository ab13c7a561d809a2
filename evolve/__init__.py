"""evolve: CPPN ensembles paint the kernels of a fully convolutional CNN; a GA evolves them.

The public API (README, docs/policy.md), stable across versions:

- training: `TrainConfig`, `preset`, `Run`;
- trained policies: `Policy`, `load_policy` (a shelf name or a file), `policies` (the shelf), and
  what they answer with: `Action` (`Policy.act`), `Episode` (`Policy.episode`);
- the pieces: `Ensemble`, `Architecture`, `CPPN`, `CPPNConfig`, `PolicyConfig`,
  `input_maps`, `cnn_forward`, `decode`.

Everything else lives in the submodules and may change. The names load on first use, so that
`import evolve` (and `evolve --help`) does not wait for torch.
"""

import importlib

PUBLIC = {
    "TrainConfig": "evolve.config", "preset": "evolve.presets", "Run": "evolve.run",
    "Policy": "evolve.shelf", "load_policy": ("evolve.shelf", "load"), "policies": "evolve.shelf",
    "Ensemble": "evolve.ensemble", "Architecture": "evolve.ensemble", "CPPN": "evolve.cppn",
    "CPPNConfig": "evolve.cppn", "PolicyConfig": "evolve.policy", "input_maps": "evolve.policy",
    "cnn_forward": "evolve.policy", "decode": "evolve.policy", "Action": "evolve.actors", "Episode": "evolve.actors",
}
"""Public name -> the module that defines it (or module and name there)."""

__all__ = sorted(PUBLIC)


def __getattr__(name: str):
    if name not in PUBLIC:
        raise AttributeError(f"module 'evolve' has no attribute {name!r}")
    module, attribute = PUBLIC[name] if isinstance(PUBLIC[name], tuple) else (PUBLIC[name], name)
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(PUBLIC))
