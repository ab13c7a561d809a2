"""Torch threads that follow the load: the arithmetic, and that they change no number."""

import itertools

import pytest

from evolve.run import Run
from evolve.threads import ThreadGovernor, machine_busy_seconds, own_busy_seconds
from conftest import assert_same_run, tiny


def governor(cores, readings):
    """A governor fed (wall, machine busy, own busy) readings in turn."""
    feed = iter(readings)
    values = {}

    def next_reading(k):
        if k == 0:
            values["now"] = next(feed)
        return values["now"][k]

    return ThreadGovernor(cores, clock=lambda: next_reading(0), machine=lambda: next_reading(1), own=lambda: next_reading(2))


@pytest.mark.parametrize("others, expected", [(0.0, 2), (0.4, 2), (1.0, 1), (1.8, 1), (5.0, 1)])
def test_threads_are_the_cores_other_processes_left(others, expected):
    # 10 s between readings; this process used 12 CPU seconds, the others `others` cores' worth
    g = governor(2, [(0.0, 0.0, 0.0), (10.0, 12.0 + 10 * others, 12.0)])
    assert g.threads() == 2  # the first stretch: every core
    assert g.threads() == expected


def test_a_quiet_many_core_machine_gets_every_core():
    g = governor(16, [(0.0, 0.0, 0.0), (1.0, 7.9, 7.5)])
    g.threads()
    assert g.threads() == 16


def test_the_readings_are_cpu_seconds():
    assert machine_busy_seconds() >= own_busy_seconds() > 0


def test_runs_are_the_same_whatever_the_threads(tmp_path, monkeypatch):
    governed = Run.create(tmp_path / "governed", tiny(generations=3))
    governed.train(out=None)
    counts = itertools.cycle([1, 2])
    monkeypatch.setattr(ThreadGovernor, "threads", lambda self: next(counts))
    switching = Run.create(tmp_path / "switching", tiny(generations=3))
    switching.train(out=None)
    assert_same_run(governed, switching)
