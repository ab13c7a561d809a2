"""Fault injection for the executor tests: an evaluator spec whose worker dies once, or fails every time.

Workers build their evaluator from the spec they are sent, so a spec subclass carries the fault
into them; the library itself has no hook for it.
"""

import dataclasses
import os

from evolve.executors import EvaluatorSpec


class DyingOnce:
    """An evaluator's stand-in whose process exits after a rollout unless `marker` exists (then creates it)."""

    def __init__(self, evaluator, marker: str):
        self.evaluator, self.marker = evaluator, marker
        self.backend = evaluator.backend

    def rollout(self, *args, **kwargs):
        result = self.evaluator.rollout(*args, **kwargs)
        if not os.path.exists(self.marker):
            open(self.marker, "w").close()
            os._exit(70)
        return result


@dataclasses.dataclass(frozen=True)
class CrashOnceSpec(EvaluatorSpec):
    """The spec of `base`, whose worker dies once: when the file `marker` is missing."""

    marker: str = ""

    @classmethod
    def of(cls, base: EvaluatorSpec, marker) -> "CrashOnceSpec":
        return cls(**{f.name: getattr(base, f.name) for f in dataclasses.fields(base)}, marker=str(marker))

    def build(self):
        return DyingOnce(super().build(), self.marker)


class Failing:
    """An evaluator's stand-in whose every rollout raises."""

    def __init__(self, evaluator):
        self.backend = evaluator.backend

    def rollout(self, *args, **kwargs):
        raise RuntimeError("this worker always fails")


@dataclasses.dataclass(frozen=True)
class FailingSpec(EvaluatorSpec):
    """The spec of `base`, whose workers fail every chunk."""

    @classmethod
    def of(cls, base: EvaluatorSpec) -> "FailingSpec":
        return cls(**{f.name: getattr(base, f.name) for f in dataclasses.fields(base)})

    def build(self):
        return Failing(super().build())
