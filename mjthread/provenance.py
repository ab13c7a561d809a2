"""What a result was made with: the machine, the versions and the command (for whoever has to trust it),
and the checks of what a record or a recorded evaluation holds."""

from __future__ import annotations

import math
import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np

from mjthread import validate
from mjthread.backends import BACKENDS
from mjthread.tasks import GOALS


def cpu_model() -> str:
    """The CPU's model name with its family, model and widest vector extension (Linux
    /proc/cpuinfo; a masked name such as "AMD EPYC" covers several generations), else the machine type."""
    cpuinfo = Path("/proc/cpuinfo")
    first = cpuinfo.read_text().split("\n\n")[0] if cpuinfo.is_file() else ""  # the first processor's block
    info = {k.strip(): v.strip() for k, _, v in (line.partition(":") for line in first.splitlines())}
    if not info.get("model name"):
        return platform.machine()
    flags = info.get("flags", "").split()
    vector = next((f for f in ("avx512f", "avx2", "avx", "neon", "asimd") if f in flags), None)
    detail = ", ".join(x for x in (info.get("cpu family") and f"family {info['cpu family']}",
                                   info.get("model") and f"model {info['model']}", vector) if x)
    return f"{info['model name']} ({detail})" if detail else info["model name"]


def version(package: str) -> str | None:
    """The installed version of `package` (None: not installed)."""
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def commit() -> str | None:
    """The git commit of the installed source (None: not in a git checkout)."""
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent, capture_output=True,
                              text=True, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def record(**extra) -> dict:
    """Versions, machine, command and commit now, then `extra` (e.g. the torch version and threads)."""
    import mujoco

    return {
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": sys.argv, "mjthread": version("mjthread"),
        "git_commit": commit(), "python": platform.python_version(), "platform": platform.platform(),
        "cpu": cpu_model(), "cpus": os.cpu_count(), "numpy": np.__version__, "mujoco": mujoco.__version__,
        "dm_control": version("dm_control") or version("dm-control"), **extra,
    }


def _texts(value) -> bool:
    return value is None or isinstance(value, list) and all(isinstance(v, str) for v in value)


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _count(value) -> bool:
    return value is None or isinstance(value, int) and not isinstance(value, bool) and value >= 0


FIELDS = {
    **dict.fromkeys(("started", "mjthread", "git_commit", "commit", "python", "platform", "cpu", "numpy", "mujoco",
                     "dm_control", "torch", "run", "run_id", "results"), ("text or null", lambda v: v is None or isinstance(v, str))),
    **dict.fromkeys(("command", "machines"), ("a list of text or null", _texts)),
    **dict.fromkeys(("cpus", "torch_threads", "generation"), ("an integer >= 0 or null", _count)),
    "threads_follow_load": ("true, false or null", lambda v: v is None or isinstance(v, bool)),
    "training_seconds": ("a finite number >= 0 or null", lambda v: v is None or _number(v) and v >= 0),
    "versions": ("a table of text or null", lambda v: isinstance(v, dict) and all(x is None or isinstance(x, str) for x in v.values())),
    "resumed": ("a list of records", lambda v: isinstance(v, list)),
    "curve": ("a table of lists of finite numbers", lambda v: isinstance(v, dict) and all(
        isinstance(c, list) and all(_number(x) for x in c) for c in v.values())),
}
"""The fields of a record (and of a policy's provenance) whose type is checked: field -> (what it holds, test)."""


def check(record, where: str = "record") -> dict:
    """`record` (of `record()`, with the records of its resumes, or a policy's provenance) if each
    field of FIELDS in it holds what it should; else one ValueError naming `where` and the field."""
    if not isinstance(record, dict):
        raise ValueError(f"{where} must be a JSON object, got {type(record).__name__}")
    for key, value in record.items():
        kind, fits = FIELDS.get(key, (None, lambda v: True))
        if not fits(value):
            raise ValueError(f"{where}: {key} must be {kind}, got {value!r:.80}")
    for n, entry in enumerate(record.get("resumed", [])):
        check(entry, f"{where}: resumed[{n}]")
    return record


def evaluation(record, scores, summaries, *, prefix: str = "", required=(), scored: bool = False) -> None:
    """ValueError naming the first unsound field of a recorded evaluation (final.json, a policy
    file's): the `required` fields are there; tasks, seed, moves and actions are integers in
    range, seconds >= 0, no_manipulation in [0, 1]; each summary named in `summaries` holds a
    finite mean, std >= 0 and median (and any per_action list, actions >= 0, solved in [0, 1]);
    backend, goals and score are known names; each list of `scores` (name -> per-task scores)
    holds `tasks` finite numbers >= 0 (`scored`: every summary has its list, as final.json records them);
    `prefix` goes before the record's field names (e.g. "evaluation.")."""
    if not isinstance(record, dict) or not isinstance(scores, dict):
        raise ValueError("an evaluation and its scores must be tables")
    missing = [name for name in required if name not in record]
    if missing:
        raise ValueError(f"{prefix}{missing[0]} is missing")
    for name, low, high in (("tasks", 1, validate.MAX_BATCH), ("seed", 0, validate.MAX_SEED), ("moves", 1, 100), ("actions", 0, 1000)):
        if name in record:
            validate.integer(record[name], f"{prefix}{name}", low, high)
    for name, high in (("seconds", np.inf), ("training_seconds", np.inf), ("no_manipulation", 1.0)):
        if name in record:
            validate.number(record[name], f"{prefix}{name}", 0.0, high)
    for name, options in (("backend", sorted(BACKENDS)), ("goals", GOALS), ("score", ("paper", "order-free"))):
        if name in record:
            validate.choice(record[name], f"{prefix}{name}", options)
    for name in summaries:
        if name in record:
            _summary(record[name], f"{prefix}{name}")
    unscored = [name for name in summaries if scored and name in record and name not in scores]
    if unscored:
        raise ValueError(f"scores.{unscored[0]} is missing: every summary comes with its per-task scores")
    count = record.get("tasks")
    for name, values in scores.items():
        arr = validate.real(values, f"scores.{name}")
        if arr.ndim != 1 or (count is not None and arr.size != count) or (arr < 0).any():
            raise ValueError(f"scores.{name} must be a list of {'' if count is None else f'{count} '}per-task scores >= 0, "
                             f"got {'negative ones' if arr.ndim == 1 and (arr < 0).any() else f'shape {arr.shape}'}")


def _summary(entry, name: str) -> None:
    """A summary of scores: finite mean, std >= 0 and median; per_action, actions and solved if there."""
    if not isinstance(entry, dict):
        raise ValueError(f"{name} must be a table of mean, std and median, got {entry!r}")
    for key in ("mean", "std", "median"):
        validate.number(entry.get(key), f"{name}.{key}", 0.0 if key == "std" else -np.inf)
    if "per_action" in entry and validate.real(entry["per_action"], f"{name}.per_action").ndim != 1:
        raise ValueError(f"{name}.per_action must be a list of numbers")
    if "actions" in entry:
        validate.number(entry["actions"], f"{name}.actions", 0.0)
    if "solved" in entry:
        validate.number(entry["solved"], f"{name}.solved", 0.0, 1.0)
