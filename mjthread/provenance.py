"""What a result was made with: the machine, the versions and the command (for whoever has to trust it)."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else the machine type."""
    cpuinfo = Path("/proc/cpuinfo")
    lines = cpuinfo.read_text().splitlines() if cpuinfo.is_file() else []
    return next((line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")), None) or platform.machine()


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
