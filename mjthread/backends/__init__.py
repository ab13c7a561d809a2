"""Thread simulators behind one interface, chosen by name."""

from __future__ import annotations

import importlib

from mjthread.backends.base import Backend

BACKENDS = {
    "kinematic": "mjthread.backends.kinematic:KinematicBackend",
    "mujoco": "mjthread.backends.mujoco:MujocoBackend",
}
"""Registry: backend name -> "module:class". Modules are imported on first use."""


def make_backend(name: str, **options) -> Backend:
    """The backend registered under `name`, built with its keyword options."""
    if not isinstance(name, str) or name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; valid backends: {', '.join(sorted(BACKENDS))}")
    module, cls = BACKENDS[name].split(":")
    try:
        return getattr(importlib.import_module(module), cls)(**options)
    except TypeError as exc:
        raise ValueError(f"backend {name!r}: {exc}") from None


__all__ = ["BACKENDS", "Backend", "make_backend"]
