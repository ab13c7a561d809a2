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

    def frames(self, tasks: int, steps: int) -> int:
        """The most frames a video of `tasks` episodes of `steps` moves or actions each holds."""
        return tasks * (2 * self.hold + steps * self.frames_per_move)

    def check(self, tasks: int, steps: int, options: str) -> None:
        """ValueError naming `options` (the flags that set its size) when such a video would pass MAX_VIDEO_BYTES
        (its frames are held in memory while it is encoded): checked before anything is simulated."""
        width, height = self.size
        frames = self.frames(tasks, steps)
        if frames * width * height * 3 > MAX_VIDEO_BYTES:
            raise ValueError(f"{options}: a video of up to {frames:,} frames of {width}x{height} would hold "
                             f"{frames * width * height * 3 / 2**30:.1f} GiB of frames, past the limit of "
                             f"{MAX_VIDEO_BYTES // 2**30} GiB; show fewer tasks or actions, or smaller or fewer frames")


CAPTION = 24
"""Height of the caption bar, pixels."""
SOLVE_VIDEO = VideoLayout(frames_per_move=20, hold=10)
"""The layout of `evolve solve --out`'s video."""
MAX_VIDEO_BYTES = 2 * 2**30
"""The most RGB frame bytes one video may hold (about 5,600 frames of the default 720x264)."""


def policy_video(path, ensemble: Ensemble, evaluator: Evaluator | Backend, tasks: Tasks, layout: VideoLayout = VideoLayout()) -> int:
    """Write a video of `ensemble` playing `tasks` with `evaluator` (its backend, resolution,
    device and policy options; a bare backend means the paper's at 48). Returns the frame count."""
    evaluator = evaluator if isinstance(evaluator, Evaluator) else Evaluator(evaluator)
    rollout = evaluator.rollout([ensemble], tasks, keep_maps=True)
    actions = rollout.nodes.shape[2]
    closed = actions != tasks.moves  # an episode: actions after it stopped are not shown
    frames: list[np.ndarray] = []
    for t in range(len(tasks)):
        frames += episode_frames(evaluator.backend, tasks.goal[t], [s[0, t] for s in rollout.states], rollout.nodes[0, t],
                                 rollout.targets[0, t], [m[0, t] for m in rollout.maps], layout,
                                 title=f"task {t + 1}/{len(tasks)}", closed=closed, score=float(rollout.scores[0, t]),
                                 taken=int(rollout.taken[0, t]))
    return write_video(path, frames, fps=layout.fps)


def solution_video(path, backend: Backend, solution, *, title: str, layout: VideoLayout = SOLVE_VIDEO) -> int:
    """Write a video of one `evolve.solve.Solution` (its actions' maps kept) to `path`; returns the frame count."""
    targets = np.array([a.place for a in solution.actions]).reshape(-1, 2)
    frames = episode_frames(backend, solution.goal, solution.states, solution.nodes, targets, [a.maps for a in solution.actions],
                            layout, title=title, closed=True, score=solution.final, taken=len(solution.actions))
    return write_video(path, frames, fps=layout.fps)


def action_panels(backend: Backend, solution, size: int = 240) -> list[np.ndarray]:
    """One picture per action of a `Solution` (its maps kept): the thread before it with the start's echo (red),
    the goal (green), the pick and the place, beside the CNN's pick and place maps; each (size + CAPTION, 3 size, 3)."""
    panels = []
    for k, (action, node) in enumerate(zip(solution.actions, solution.nodes)):
        before = solution.states[k]
        field = _overlay(backend.render(before[None], size=size)[0], solution.start, solution.goal, action.pick, action.place)
        side = [heatmap(action.maps[0], size), heatmap(action.maps[1], size)]
        panels.append(_frame(field, side, f"action {k + 1}: pick node {int(node)}, score after {solution.scores[k]:.3f}"))
    return panels


def episode_frames(backend: Backend, goal: np.ndarray, states: Sequence[np.ndarray], nodes: np.ndarray, targets: np.ndarray,
                   maps: Sequence[np.ndarray], layout: VideoLayout, *, title: str, closed: bool, score: float,
                   taken: int) -> list[np.ndarray]:
    """The frames of one episode: goal (n, 2), the states before each action and after the last (K + 1, each
    (n, 2)), its nodes (K,) (-1: none), targets (K, 2) and maps (K, each (2, R, R)); `closed`: an episode
    of several actions (one that picked nothing is not shown)."""
    size, actions, start = layout.panel, len(nodes), states[0]
    frames: list[np.ndarray] = []
    side = [np.zeros((size, size, 3), np.uint8)] * 2
    for move in range(actions):
        before, node, target = states[move], int(nodes[move]), targets[move]
        marks = (before[node] if node >= 0 else None, target)
        side = [heatmap(maps[move][0], size), heatmap(maps[move][1], size)]
        label = f"{title}  {'action' if closed else 'move'} {move + 1}/{actions}  " + (
            f"pick node {node}" if node >= 0 else "no node near the pick")
        if move == 0:
            still = _overlay(backend.render(start[None], size=size)[0], start, goal, *marks)
            frames += [_frame(still, side, f"{title}  start (white) and goal (green)")] * layout.hold
        if closed and node < 0:
            continue
        for image in backend.manipulation_images(before, node, target, count=layout.frames_per_move, size=size):
            frames.append(_frame(_overlay(image, start, goal, *marks), side, label))
    end = _overlay(backend.render(states[-1][None], size=size)[0], start, goal, None, None)
    used = f"after {taken} actions  " if closed else ""
    return frames + [_frame(end, side, f"{title}  {used}score {score:.3f}  (0 = solved, 1 = unchanged)")] * layout.hold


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
