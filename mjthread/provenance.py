"""What a result was made with: the machine, the versions and the command (for whoever has to trust it)."""

from __future__ import annotations

import math
import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name with its family, model and widest vector extension (Linux
    /proc/cpuinfo; a masked name such as "AMD EPYC" covers several generations), else the machine type."""
    cpuinfo = Path("/proc/cpuinfo")
    lines = cpuinfo.read_text().splitlines() if cpuinfo.is_file() else []
    field = lambda key: next((l.split(":", 1)[1].strip() for l in lines if l.split(":", 1)[0].strip() == key), None)
    name = field("model name")
    if not name:
        return platform.machine()
    flags = (field("flags") or "").split()
    vector = next((f for f in ("avx512f", "avx2", "avx", "neon", "asimd") if f in flags), None)
    detail = ", ".join(x for x in (field("cpu family") and f"family {field('cpu family')}",
                                   field("model") and f"model {field('model')}", vector) if x)
    return f"{name} ({detail})" if detail else name


def version(package: str) -> str | None:
    """The installed version of `package` (None: not installed)."""
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def record(**extra) -> dict:
    """Versions, machine, command and commit now, then `extra` (e.g. the torch version and threads)."""
    import mujoco
    import numpy as np

    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent, capture_output=True,
                                text=True, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    return {
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": sys.argv, "mjthread": version("mjthread"),
        "git_commit": commit, "python": platform.python_version(), "platform": platform.platform(),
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
                     "dm_control", "torch", "run", "results"), ("text or null", lambda v: v is None or isinstance(v, str))),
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
