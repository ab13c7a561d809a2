"""Models of the thread fitted to a simulator's manipulations, shipped as package data (one JSON file each).

A model file (format `mjthread.model/1`) names the kinematic thread's options that predict the
simulator best (`KinematicConfig`: the angle limit, the sub-step of the drag), what it was fitted
to, its error on held-out manipulations and its provenance (the data and fit commands, the commit).
`fitted_model(name, n_nodes, spacing)` is that kinematic thread for a backend of those nodes; the
traced policy checks its moves on it (`PolicyConfig.model = name`), with no simulator in the loop.
"""

from __future__ import annotations

import json
from pathlib import Path

from mjthread.backends.kinematic import KinematicBackend

FORMAT = "mjthread.model/1"
"""Tag of a model file."""
HERE = Path(__file__).resolve().parent
"""The shipped models."""
MODELS = tuple(sorted(p.stem for p in HERE.glob("*.json")))
"""Names of the shipped fitted models."""
PREDICTORS = ("kinematic", "world", *MODELS)
"""What a move can be predicted with: the kinematic thread of the backend's nodes, the backend itself, a fitted model."""


def model_record(name: str) -> dict:
    """The model file of `name` (ValueError naming the valid ones otherwise)."""
    if name not in MODELS:
        raise ValueError(f"model must be one of {', '.join(MODELS) or '(none shipped)'}, got {name!r}")
    record = json.loads((HERE / f"{name}.json").read_text())
    if record.get("format") != FORMAT:
        raise ValueError(f"model file {name}.json is not a {FORMAT} file")
    return record


def fitted_model(name: str, n_nodes: int, spacing: float) -> KinematicBackend:
    """The kinematic thread of `n_nodes` at `spacing` with the fitted options of model `name`."""
    return KinematicBackend(n_nodes=n_nodes, spacing=spacing, **model_record(name)["kinematic"])
