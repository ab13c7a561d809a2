"""Thread simulators behind one interface, chosen by name."""

from __future__ import annotations

import dataclasses
import importlib

from mjthread.backends.base import Backend

BACKENDS = {
    "kinematic": "mjthread.backends.kinematic:KinematicBackend",
    "mujoco": "mjthread.backends.mujoco:MujocoBackend",
}
"""Registry: backend name -> "module:class". Modules are imported on first use."""


def make_backend(name: str, **options) -> Backend:
    """The backend registered under `name`, built with its keyword options."""
    return check_options(name, options)(**options)


def check_options(name: str, options) -> type:
    """The class of backend `name` if `options` are valid keyword options of it (its `Config`);
    else a ValueError naming the backend or the first bad option. Builds no simulator."""
    if not isinstance(name, str) or name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; valid backends: {', '.join(sorted(BACKENDS))}")
    module, cls = BACKENDS[name].split(":")
    cls = getattr(importlib.import_module(module), cls)
    if not isinstance(options, dict):
        raise ValueError(f"backend options must be a table of settings, got {type(options).__name__}")
    known = [f.name for f in dataclasses.fields(cls.Config)]
    unknown = sorted(set(options) - set(known), key=str)
    if unknown:
        raise ValueError(f"{unknown[0]} is not an option of backend {name!r}; its options: {', '.join(known)}")
    cls.Config(**options)
    return cls


__all__ = ["BACKENDS", "Backend", "check_options", "make_backend"]
