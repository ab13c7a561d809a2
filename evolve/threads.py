"""Torch threads that follow the machine's load: every core on a quiet machine, only the cores
other processes leave free beside busy neighbours (oversubscribed threads are slower than one)."""

from __future__ import annotations

import os
import time
from typing import Callable


def machine_busy_seconds() -> float:
    """CPU seconds all processes have spent busy since boot (Linux /proc/stat; 0.0 elsewhere)."""
    try:
        with open("/proc/stat") as f:
            values = [int(v) for v in f.readline().split()[1:9]]
    except (OSError, ValueError):
        return 0.0
    idle = values[3] + values[4]  # idle and iowait
    return (sum(values) - idle) / os.sysconf("SC_CLK_TCK")


def own_busy_seconds() -> float:
    """CPU seconds this process (all its threads) has spent."""
    times = os.times()
    return times.user + times.system


class ThreadGovernor:
    """Chooses the threads for the next stretch of work from the last one: the cores minus
    those other processes kept busy meanwhile, at least 1."""

    def __init__(self, cores: int | None = None, *, clock: Callable[[], float] = time.monotonic,
                 machine: Callable[[], float] = machine_busy_seconds, own: Callable[[], float] = own_busy_seconds):
        self.cores = cores or os.cpu_count() or 1
        self.clock, self.machine, self.own = clock, machine, own
        self.last = None

    def threads(self) -> int:
        """Threads for what comes next (every core the first time)."""
        now = (self.clock(), self.machine(), self.own())
        last, self.last = self.last, now
        if last is None or now[0] <= last[0]:
            return self.cores
        others = max(0.0, (now[1] - last[1]) - (now[2] - last[2])) / (now[0] - last[0])
        return max(1, min(self.cores, round(self.cores - others)))
