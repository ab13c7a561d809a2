"""Videos of a policy solving tasks: the thread moving, the CNN's pick and place maps, the score.

Each frame is three panels side by side above a caption: the field (goal green, start
echoed in red, the thread now in white, pick and place marked pink), the pick map and the
place map (lighter = higher, ring on the argmax). Per task: `hold` frames of the start,
`frames_per_move` frames of each manipulation (the kinematic drag's sub-steps, or the
physics backend's own camera frames, resampled to that count), `hold` frames of the end.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from evolve.ensemble import Ensemble
from evolve.evaluate import Evaluator
from mjthread import Backend, Tasks
from mjthread.render import ECHO, GOAL, MARK, caption, draw_marker, draw_thread, heatmap
from mjthread.video import write_video


@dataclasses.dataclass(frozen=True)
class VideoLayout:
    """Sizes and timing of a policy video."""

    panel: int = 240
    """Side of each of the three panels, pixels."""
    hold: int = 10
    """Frames showing the start and the end of each task."""
    frames_per_move: int = 30
    """Frames of each manipulation."""
    fps: float = 20.0
    """Frames per second."""

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of a frame."""
        return 3 * self.panel, self.panel + CAPTION


CAPTION = 24
"""Height of the caption bar, pixels."""


def policy_video(path, ensemble: Ensemble, evaluator: Evaluator | Backend, tasks: Tasks, layout: VideoLayout = VideoLayout()) -> int:
    """Write a video of `ensemble` playing `tasks` with `evaluator` (its backend, resolution,
    device and policy options; a bare backend means the paper's at 48). Returns the frame count."""
    evaluator = evaluator if isinstance(evaluator, Evaluator) else Evaluator(evaluator)
    backend = evaluator.backend
    rollout = evaluator.rollout([ensemble], tasks, keep_maps=True)
    frames: list[np.ndarray] = []
    K, size = len(tasks), layout.panel
    actions = rollout.nodes.shape[2]
    closed = actions != tasks.moves  # an episode: actions after it stopped are not shown
    for t in range(K):
        start, goal = tasks.start[t], tasks.goal[t]
        for move in range(actions):
            maps = rollout.maps[move][0, t]
            before = rollout.states[move][0, t]
            node, target = int(rollout.nodes[0, t, move]), rollout.targets[0, t, move]
            marks = (before[node] if node >= 0 else None, target)
            side = [heatmap(maps[0], size), heatmap(maps[1], size)]
            label = f"task {t + 1}/{K}  {'action' if closed else 'move'} {move + 1}/{actions}  " + (
                f"pick node {node}" if node >= 0 else "no node near the pick")
            if move == 0:
                still = _overlay(backend.render(start[None], size=size)[0], start, goal, *marks)
                frames += [_frame(still, side, f"task {t + 1}/{K}  start (white) and goal (green)")] * layout.hold
            if closed and node < 0:
                continue
            for image in backend.manipulation_images(before, node, target, count=layout.frames_per_move, size=size):
                frames.append(_frame(_overlay(image, start, goal, *marks), side, label))
        end = _overlay(backend.render(rollout.states[-1][0, t][None], size=size)[0], start, goal, None, None)
        used = f"after {int(rollout.taken[0, t])} actions  " if closed else ""
        score = f"task {t + 1}/{K}  {used}score {rollout.scores[0, t]:.3f}  (0 = solved, 1 = unchanged)"
        frames += [_frame(end, side, score)] * layout.hold
    return write_video(path, frames, fps=layout.fps)


def _overlay(image, start, goal, pick, place) -> np.ndarray:
    """Draw the start's echo (red), the goal (green) and the pick and place markers onto a field picture."""
    image = image.copy()
    size = image.shape[0]
    width = max(1.5, size / 120)
    draw_thread(image, start, ECHO, width * 0.6)
    draw_thread(image, goal, GOAL, width)
    if pick is not None:
        draw_marker(image, pick, MARK, radius=size / 40)
    if place is not None:
        draw_marker(image, place, MARK, radius=size / 30)
    return image


def _frame(field: np.ndarray, side: Sequence[np.ndarray], text: str) -> np.ndarray:
    return caption(np.concatenate([field, *side], axis=1), text, CAPTION)
