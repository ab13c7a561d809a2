"""The paper's figures for a run: example tasks (Fig. 1), outcomes with the CNN's maps (Fig. 4),
the best ensemble's kernels (Fig. 5), the learning curve and the final score distribution.

Panels are drawn with numpy (`mjthread.render`); the two plots with matplotlib (Agg).
"""

from __future__ import annotations

import io

import numpy as np

from evolve.ensemble import Ensemble
from evolve.evaluate import Evaluator
from mjthread import Backend, Tasks
from mjthread.render import ECHO, GOAL, START, blank, caption, draw_thread, grid, heatmap, kernel_image, task_panel

PANEL = 160
"""Side of one thread or map panel, pixels."""
GAP = 4
"""Gap between panels, pixels."""
CAPTION = 20
"""Height of a caption under a panel, pixels."""
PLOT_SIZE = (6.4, 4.0)
"""Size of the plots in inches at PLOT_DPI."""
PLOT_DPI = 100
"""Resolution of the plots."""
KERNEL_SCALE = 3
"""Pixels per kernel cell in the kernel figure."""


def tasks_figure(tasks: Tasks, columns: int = 4) -> np.ndarray:
    """Start (white) and goal (green) of each task, `columns` per row."""
    return grid([task_panel(s, g, PANEL) for s, g in zip(tasks.start, tasks.goal)], columns, GAP)


def outcomes_figure(ensemble: Ensemble, evaluator: Evaluator | Backend, tasks: Tasks) -> np.ndarray:
    """One column per task: start and goal, then per move the pick map, the place map and the
    state after it (start echoed in red); the score under each column. `evaluator` sets the
    resolution, device and policy options (a bare backend means the paper's at 48)."""
    evaluator = evaluator if isinstance(evaluator, Evaluator) else Evaluator(evaluator)
    rollout = evaluator.rollout([ensemble], tasks, keep_maps=True)
    columns = []
    for t in range(len(tasks)):
        cells = [task_panel(tasks.start[t], tasks.goal[t], PANEL)]
        for move in range(tasks.moves):
            maps = rollout.maps[move][0, t]
            cells += [heatmap(maps[0], PANEL), heatmap(maps[1], PANEL)]
            after = blank(PANEL)
            width = max(1.5, PANEL / 96)
            draw_thread(after, tasks.start[t], ECHO, width * 0.6)
            draw_thread(after, tasks.goal[t], GOAL, width)
            draw_thread(after, rollout.states[move + 1][0, t], START, width)
            cells.append(after)
        column = np.concatenate([np.pad(c, ((0, GAP), (0, 0), (0, 0))) for c in cells], axis=0)
        columns.append(caption(column, f"score {rollout.scores[0, t]:.3f}", CAPTION))
    return grid(columns, len(columns), GAP)


def kernels_figure(ensemble: Ensemble, size: int | None = None) -> np.ndarray:
    """Every kernel of the ensemble: one block per layer (rows = output maps, columns = input
    maps), red negative, green positive, layers side by side."""
    blocks = []
    for k, kernels in enumerate(ensemble.kernels(size)):
        out_maps, in_maps = kernels.shape[:2]
        tiles = [kernel_image(kernels[o, i], KERNEL_SCALE) for o in range(out_maps) for i in range(in_maps)]
        block = grid(tiles, in_maps, 2, color=(40, 40, 40))
        blocks.append(caption(block, f"layer {k + 1}: {in_maps}->{out_maps}", CAPTION))
    height = max(b.shape[0] for b in blocks)
    padded = [np.pad(b, ((0, height - b.shape[0]), (GAP, GAP), (0, 0))) for b in blocks]
    return np.concatenate(padded, axis=1)


def learning_curve(log: list[dict]) -> bytes:
    """Best and median fitness per generation (lower is better): the bytes of a PNG."""
    fig, ax = _figure()
    generations = [e["generation"] + 1 for e in log]
    ax.plot(generations, [e["best"] for e in log], label="best")
    ax.plot(generations, [e["median"] for e in log], label="median")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness (mean task score, lower is better)")
    ax.grid(alpha=0.3)
    ax.legend()
    return _png(fig)


def score_distribution(final: dict) -> bytes:
    """Histogram of the final per-task scores of the policy beside the baselines it was evaluated with (PNG bytes)."""
    fig, ax = _figure()
    scores = final["scores"]
    bins = np.linspace(0.0, 2.0, 41)
    if not isinstance(scores, dict) or not isinstance(scores.get("policy"), list):
        raise ValueError("final.json has no per-task scores of the policy")
    names = (("policy", "evolved policy"), ("heuristic", "heuristic"), ("random", "random policy"), ("oracle_cells", "oracle (cells)"))
    for name, label in ((n, text) for n, text in names if isinstance(scores.get(n), list)):
        values = np.clip(scores[name], 0.0, 2.0)
        ax.hist(values, bins=bins, alpha=0.5, label=f"{label}: mean {np.mean(scores[name]):.3f}")
    ax.axvline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel("task score (0 = solved, 1 = unchanged; clipped at 2)")
    ax.set_ylabel("tasks")
    ax.set_title(f"{final['tasks']} fresh {final['moves']}-move tasks, {final['backend']} backend")
    ax.legend()
    return _png(fig)


def actions_curve(evaluation: dict) -> bytes:
    """A closed-loop evaluation's mean score after each action, the policy beside the baselines (PNG bytes)."""
    fig, ax = _figure()
    for name in ("policy", "heuristic", "random", "greedy_oracle", "envelope"):
        if isinstance(evaluation.get(name), dict) and evaluation[name].get("per_action"):
            curve = evaluation[name]["per_action"]
            style = "--" if name in ("greedy_oracle", "envelope") else "-"
            ax.plot(range(1, len(curve) + 1), curve, style, marker="o", label=name + (" (privileged)" if style == "--" else ""))
    ax.set_xlabel("actions")
    ax.set_ylabel(f"mean {evaluation.get('score', 'paper')} score (0 = solved)")
    ax.set_title(f"{evaluation['tasks']} {evaluation.get('goals', 'moves')}-goal tasks, {evaluation['backend']} backend")
    ax.grid(alpha=0.3)
    ax.legend()
    return _png(fig)


def episode_curve(scores: np.ndarray, heuristic: float | None = None) -> bytes:
    """One episode's score after each action (scores (k,)), the iterated heuristic's final score beside it (PNG bytes)."""
    fig, ax = _figure()
    ax.plot(range(0, len(scores) + 1), [1.0, *scores], marker="o", label="policy")
    if heuristic is not None:
        ax.axhline(heuristic, color="k", lw=0.8, ls="--", label=f"iterated heuristic's final score ({heuristic:.3f})")
    ax.set_xlabel("actions")
    ax.set_ylabel("order-free score (0 = the goal, 1 = the start)")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend()
    return _png(fig)


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=PLOT_SIZE, dpi=PLOT_DPI)


def _png(fig) -> bytes:
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=PLOT_DPI)
    plt.close(fig)
    return buffer.getvalue()
