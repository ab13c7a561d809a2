"""A model of the MuJoCo cable fitted to its manipulations (lab.cable_data): the kinematic thread's options.

    python -m lab.cable_model [--data runs/cable-data.npz] [--model mjthread/models/cable.json] [--out results/cable-model.json]

A grid of the kinematic thread's two free options, the angle limit (a limp cable has none) and the
sub-step of the drag (the cable is lifted, carried and laid down, not dragged over the table), is
scored on the training manipulations (mean D between predicted and simulated ends); the best is
checked on the held-out fifth, overall and per kind of move, beside the default kinematic thread,
and timed against the cable's own simulation of the same manipulations. The chosen options go to
the model file (package data, with the commands, commit and errors), every row to the results file.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from lab.cable_data import KINDS
from lab.cli import parser, run, writable
from mjthread import make_backend
from mjthread.files import read_json, regular_file, write_json
from mjthread.geometry import distance
from mjthread.models import FORMAT
from mjthread.provenance import commit

ANGLES = (30.0, 60.0, 90.0, 120.0, 150.0, 179.0)
"""Angle limits tried, degrees."""
SUBSTEPS = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)
"""Sub-steps tried, spacings (0.5 is the kinematic thread's default; 100: every move in one step)."""
ROOT = Path(__file__).resolve().parent.parent


def errors(options: dict, data, rows: np.ndarray) -> np.ndarray:
    """D between the kinematic thread's predicted ends (with `options`) and the cable's, (rows,)."""
    model = make_backend("kinematic", n_nodes=data["starts"].shape[1], **options)
    return distance(model.apply(data["starts"][rows], data["nodes"][rows], data["targets"][rows]), data["ends"][rows])


def per_kind(d: np.ndarray, kinds: np.ndarray) -> dict:
    """Mean D per kind of move (None: no move of that kind)."""
    return {name: float(d[kinds == k].mean()) if (kinds == k).any() else None for k, name in enumerate(KINDS)}


FIELDS = ("starts", "nodes", "targets", "ends", "kinds", "split", "failed")
"""The arrays of lab.cable_data's .npz."""


def read_data(path: Path) -> tuple[dict, dict]:
    """lab.cable_data's record (the .json beside the data) and arrays; ValueError naming the file when either is
    not what lab.cable_data writes."""
    if path.suffix != ".npz":
        raise ValueError(f"--data {path}: expected lab.cable_data's .npz")
    made = read_json(path.with_suffix(".json"), "--data's record ")
    try:
        with np.load(regular_file(path, "--data "), allow_pickle=False) as npz:
            data = {name: npz[name] for name in npz.files}
    except (OSError, EOFError, ValueError) as exc:
        raise ValueError(f"--data {path}: not an .npz of arrays ({exc})") from None
    if not isinstance(made, dict) or set(data) != set(FIELDS):
        raise ValueError(f"--data {path}: not lab.cable_data's output (arrays {', '.join(FIELDS)} and a record beside them)")
    return made, data


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m lab.cable_model", __doc__.splitlines()[0])
    p.add_argument("--data", type=Path, default=Path("runs/cable-data.npz"), help="lab.cable_data's .npz (default runs/cable-data.npz)")
    p.add_argument("--model", type=Path, default=ROOT / "mjthread" / "models" / "cable.json", help="the model file to write")
    p.add_argument("--out", type=Path, default=ROOT / "results" / "cable-model.json", help="the results file to write")
    args = p.parse_args(argv)
    for path in (args.model, args.out):
        writable(path)
    made, data = read_data(args.data)
    train, held = np.flatnonzero(data["split"] == 0), np.flatnonzero(data["split"] == 1)
    grid = [{"max_angle": a, "substep": s, "train": float(errors({"max_angle": a, "substep": s}, data, train).mean())}
            for a in ANGLES for s in SUBSTEPS]
    best = min(grid, key=lambda row: row["train"])
    options = {"max_angle": best["max_angle"], "substep": best["substep"]}
    kinds = data["kinds"][held]
    fitted, default = errors(options, data, held), errors({}, data, held)
    only = {name: errors(o, data, held) for name, o in (("angle alone", {"max_angle": best["max_angle"]}),
                                                         ("sub-step alone", {"substep": best["substep"]}))}
    cable = make_backend("mujoco", observation="raster")
    rows = held[:256]
    began = time.perf_counter()
    cable.apply(data["starts"][rows], data["nodes"][rows], data["targets"][rows])
    cable_seconds = time.perf_counter() - began
    model = make_backend("kinematic", **options)
    began = time.perf_counter()
    model.apply(data["starts"][rows], data["nodes"][rows], data["targets"][rows])
    model_seconds = time.perf_counter() - began
    command = "python -m lab.cable_model " + " ".join(argv if argv is not None else sys.argv[1:])
    error = {"held_out": float(fitted.mean()), "per_kind": per_kind(fitted, kinds), "held_out_manipulations": int(held.size),
             "default_kinematic": float(default.mean())}
    write_json(args.model, {"format": FORMAT, "name": args.model.stem, "kinematic": options,
                            "fitted_to": {"backend": "mujoco", "backend_options": made["backend_options"],
                                          "n_nodes": int(data["starts"].shape[1]), "manipulations": int(train.size)},
                            "error": error, "provenance": {"data": made["command"], "data_seed": made["seed"], "fit": command,
                                                           "commit": commit()}})
    write_json(args.out, {"command": command, "data": made, "held_out": int(held.size), "train": int(train.size),
                          "chosen": options, "fitted": error,
                          "default_kinematic": {"mean": float(default.mean()), "per_kind": per_kind(default, kinds)},
                          "alone": {name: {"mean": float(d.mean()), "per_kind": per_kind(d, kinds)} for name, d in only.items()},
                          "cost": {"manipulations": int(rows.size), "cable_seconds": round(cable_seconds, 3),
                                   "model_seconds": round(model_seconds, 4), "ratio": round(cable_seconds / model_seconds, 1)},
                          "grid": grid})
    print(f"chosen {options}: held-out D {fitted.mean():.4f} (default kinematic {default.mean():.4f}); "
          + ", ".join(f"{k} {v:.4f}" for k, v in per_kind(fitted, kinds).items() if v is not None)
          + f"; {rows.size} manipulations: cable {cable_seconds:.2f} s, model {model_seconds:.4f} s ({cable_seconds / model_seconds:.0f}x)")
    return 0


if __name__ == "__main__":
    run(main, "python -m lab.cable_model")
