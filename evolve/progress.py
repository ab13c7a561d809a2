"""A run's progress: what `Run.train` reports as it goes, to a stream or to a reporter of the caller's."""

from __future__ import annotations

import sys

from evolve.scoring import format_evaluation


class Reporter:
    """Where a run's progress goes: a line at the start, one per generation, the champion chosen and the final
    evaluation, printed to `out` (None: nowhere). `Run.train` takes another with these four methods."""

    def __init__(self, out=sys.stderr):
        self.out = out

    def started(self, run, start: int) -> None:
        cfg = run.config
        self._print(f"run {run.folder}: {cfg.backend} backend, {cfg.moves}-move tasks, population {cfg.population}, "
                    f"{cfg.tasks_per_generation} tasks/generation, " + (f"{cfg.islands} islands, " if cfg.islands > 1 else "")
                    + f"seed {cfg.seed}" + (f", resuming at generation {start}" if start else "")
                    + (f", starting from the population of {cfg.init_from}" if cfg.init_from and not start else ""))

    def generation(self, entry: dict, total: int) -> None:
        done, timings = entry["generation"] + 1, entry["timings"]
        self._print(f"{bar(done, total)} gen {done:4d}/{total}  best {entry['best']:.3f}  median {entry['median']:.3f}  "
                    f"mean {entry['mean']:.3f}  worst {entry['worst']:.3f}  {entry['seconds']:5.1f} s "
                    f"(cnn {timings['cnn']:.1f}, sim {timings['simulate']:.1f})")

    def chose(self, selection: dict) -> None:
        self._print(f"chose the champion of generation {selection['chosen_generation']} of "
                    f"{len(selection['candidates'])} on {selection['tasks']} held-out tasks")

    def finished(self, final: dict) -> None:
        self._print(format_evaluation(final))

    def _print(self, text: str) -> None:
        if self.out is not None:
            print(text, file=self.out, flush=True)


def bar(done: int, total: int, width: int = 20) -> str:
    """A progress bar of `width` cells, `done` of `total` filled: "[###....]"."""
    filled = int(round(width * done / total))
    return "[" + "#" * filled + "." * (width - filled) + "]"

