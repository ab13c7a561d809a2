"""What a user picks by name: the presets of `evolve train --preset` and the executors of
`--executor`. Plain data, quick to import (the command line's help needs nothing heavier)."""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration value or file is wrong; the message names it."""


CHECK_OPTIONS = ("model", "margin", "checks", "verify", "lookahead", "track", "smooth")
"""The traced policy's options (`PolicyConfig` fields) an evaluation or an episode may change (`Policy.checked_on`);
an evaluation records the first three always, the others where set."""

EXECUTORS = ("local", "processes", "ray")
"""Where generations are evaluated (`evolve.executors.make_executor`)."""
MIN_TIMEOUT = 10.0
"""The shortest chunk timeout of an executor, seconds: a worker's first chunk starts it (imports, the backend),
which no shorter wait would ever see through."""

IMPROVED = dict(layers=[[4, 2]],
                policy={"inputs": ["current", "goal", "current_only", "goal_only"], "pick_on_thread": True, "place_on_goal": True})
"""What the improved presets change (docs/results.md): one layer of CPPN-painted kernels over four
input maps, picks on the thread, places on the goal; 95 x 95 kernels (each reaches the whole
field) and a mutation rate of 0.1 for one-step tasks; 33 x 33 kernels for two-step ones (95 x 95
measured worse there) and 128 tasks per generation, 4x the paper's 32."""

HEURISTIC_RANKS = ["current_from_goal", "goal_from_current"]
"""The heuristic's ranks as input maps: on each thread cell its distance to the goal, on each
goal cell its distance to the thread, scaled to [0, 1] (what `improved-one-step-physics` adds)."""

IMPROVED_ONE_STEP = dict(backend="kinematic", moves=1, generations=200, population=64, tasks=64, kernel_size=95,
                         mutation_rate=0.1, **IMPROVED)

CLOSED_LOOP_SETTINGS = dict(fitness="per_action", policy={**IMPROVED["policy"], "stop": "observed"})
"""What the closed-loop presets add to improved-one-step: episodes of several actions (each
preset's `actions`), the observed stop rule, and selection on the mean score over the actions.
`closed-loop-traced` is the traced policy instead (`evolve.actors.checked_move`): its CNN picks on the traced
thread and a kinematic model checks each pick, which is also its stop."""

PRESETS = {
    "paper-one-step": dict(backend="kinematic", moves=1, generations=200, population=64, tasks=64),
    "paper-two-step": dict(backend="kinematic", moves=2, generations=200, population=64, tasks=32),
    "improved-one-step": IMPROVED_ONE_STEP,
    "improved-two-step": dict(backend="kinematic", moves=2, generations=200, population=64, tasks=128, kernel_size=33, **IMPROVED),
    "improved-one-step-physics": {**IMPROVED_ONE_STEP, "backend": "mujoco", "generations": 100, "layers": [[6, 2]],
                                  "policy": {**IMPROVED["policy"], "inputs": [*IMPROVED["policy"]["inputs"], *HEURISTIC_RANKS]}},
    "closed-loop-one-step": {**IMPROVED_ONE_STEP, **CLOSED_LOOP_SETTINGS, "actions": 4},
    "closed-loop-two-step": {**IMPROVED_ONE_STEP, **CLOSED_LOOP_SETTINGS, "moves": 2, "actions": 6},
    "closed-loop-random": {**IMPROVED_ONE_STEP, **CLOSED_LOOP_SETTINGS, "goals": "random", "actions": 10},
    "closed-loop-physics": {**IMPROVED_ONE_STEP, **CLOSED_LOOP_SETTINGS, "backend": "mujoco", "generations": 100, "actions": 4},
    "closed-loop-traced": {**IMPROVED_ONE_STEP, "fitness": "per_action", "actions": 4, "layers": [[3, 2]], "kernel_size": 5, "generations": 100,
                           "policy": {"inputs": ["current", "goal", "shift"], "checks": 4}},
    "quick": dict(backend="mujoco", moves=1, generations=12, population=16, tasks=16, eval_tasks=128, kernel_size=95, **IMPROVED),
}
"""Named starting points; command-line options and config files override them."""


def preset(name: str) -> dict:
    """The settings of a preset; unknown names raise ConfigError listing the valid ones."""
    if not isinstance(name, str) or name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; valid presets: {', '.join(PRESETS)}")
    return dict(PRESETS[name])


