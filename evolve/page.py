"""The page's handlers (`evolve app`), as plain functions: which policies to offer, the start and the goal from
what the page hands over (a seed, a shape, a drawing, an uploaded file), and one solved episode with the
pictures the page shows. Gradio is imported only by `evolve.app`, which lays these out on a page.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from pathlib import Path

import numpy as np

from evolve import shelf
from evolve.solve import Solution, solve
from mjthread import BACKENDS
from mjthread.files import write_bytes, write_image
from mjthread.geometry import order_free_distance
from mjthread.models import PREDICTORS
from mjthread.shapes import SHAPES
from mjthread.specs import make_thread

MAX_UPLOAD_BYTES = 5 * 2**20
"""The largest file the page takes (images are also held to MAX_SIDE pixels a side by `read_image`)."""
MAX_ACTIONS = 30
"""The most actions one episode on the page may take."""
DEFAULT_POLICY = "closed-loop-traced-shift-k16-s0"
"""The policy the page offers first."""
STARTS = ("random", "shape", "file")
"""Where a start comes from."""
GOALS = ("drawing", "shape", "file")
"""Where a goal comes from."""


class PageError(ValueError):
    """What the page tells its user instead of a result: one line naming the input."""


@dataclasses.dataclass(frozen=True)
class Played:
    """What the page shows of one episode."""

    solution: Solution
    """The episode (`evolve.solve.Solution`)."""
    video: Path
    """Its video (the MuJoCo render on the cable), .mp4."""
    panels: list[np.ndarray]
    """Each action's pick and place on the thread beside the CNN's two maps, (H, W, 3) uint8 each."""
    plot: Path
    """The score after each action, the iterated heuristic's beside it, .png."""
    summary: str
    """The final score beside the heuristic's, in Markdown."""


def policy_choices() -> list[tuple[str, str]]:
    """(label, name) of every shelf policy: its name, kind, training backend and recorded score."""
    choices = []
    for policy in shelf.policies():
        e, kind = policy.summary(), _kind(policy)
        choices.append((f"{e['name']}: {kind}, trained on {e['trained_on']}, "
                        f"{e['mean']:.3f} on {e['goals']} goals ({e['backend']})", e["name"]))
    return choices


def _kind(policy) -> str:
    """A policy's kind in words."""
    config = policy.config
    if config.policy_config.checks:
        return f"traced, {config.policy_config.checks} checks"
    return "closed loop" if config.actions else f"{config.moves}-move"


def thread(source: str, backend, *, seed: int = 0, shape: str | None = None, file=None, drawing=None,
           which: str = "start", folder: Path | None = None) -> np.ndarray:
    """The (n, 2) thread a page input names on `backend`: `source` "random" (from `seed`), "shape" (`shape`, a name
    of SHAPES, posed at random from `seed`), "file" (`file`, an uploaded .png/.jpg/.json/.npy path) or "drawing"
    (`drawing`, the canvas: an RGBA or grey array, or the editor's dict holding one under "composite", written
    into `folder` as a PNG and traced). PageError naming `which` when it cannot be a thread."""
    rng = np.random.default_rng(_seed(seed, which))
    if source == "random":
        spec = "random"
    elif source == "shape":
        if shape not in SHAPES:
            raise PageError(f"{which}: choose a shape ({', '.join(SHAPES)})")
        spec = f"shape:{shape}"
    elif source == "file":
        spec = _upload(file, which)
    elif source == "drawing":
        spec = str(_drawing(drawing, which, folder))
    else:
        raise PageError(f"{which}: unknown source {source!r}")
    try:
        return make_thread(spec, backend, rng=rng, name=which).state
    except ValueError as exc:
        raise PageError(str(exc).replace(spec, Path(spec).name) if source in ("file", "drawing") else str(exc)) from None


def _seed(seed, which: str) -> int:
    """A seed from the page (a number box gives a float)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, float)) or not np.isfinite(seed) or seed != int(seed) \
            or not 0 <= seed < 2**63:
        raise PageError(f"{which}: the seed must be a whole number in 0..2^63-1, got {seed!r}")
    return int(seed)


def _upload(file, which: str) -> str:
    """The path of an uploaded file, checked for size before anything reads it."""
    if file is None:
        raise PageError(f"{which}: upload a picture (.png, .jpg) or a state (.json, .npy)")
    path = Path(getattr(file, "name", file))
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise PageError(f"{which}: the upload cannot be read ({exc.strerror or exc})") from None
    if size > MAX_UPLOAD_BYTES:
        raise PageError(f"{which}: {path.name} is {size / 2**20:.1f} MB, over the page's limit of {MAX_UPLOAD_BYTES // 2**20} MB")
    return str(path)


def _drawing(drawing, which: str, folder: Path | None) -> Path:
    """The canvas as a grey PNG (strokes dark on white) in `folder`."""
    image = drawing.get("composite") if isinstance(drawing, dict) else drawing
    if image is None:
        raise PageError(f"{which}: draw the thread on the canvas first")
    pixels = np.asarray(image, dtype=np.float64)
    if pixels.ndim == 2:
        pixels = pixels[..., None]
    if pixels.ndim != 3 or pixels.shape[-1] not in (1, 3, 4) or min(pixels.shape[:2]) < 8:
        raise PageError(f"{which}: the canvas is not a picture (shape {pixels.shape})")
    grey = pixels[..., :3].mean(axis=-1) if pixels.shape[-1] >= 3 else pixels[..., 0]
    if pixels.shape[-1] == 4:  # a transparent canvas: strokes are the opaque pixels, over white
        alpha = pixels[..., 3] / 255.0
        grey = grey * alpha + 255.0 * (1.0 - alpha)
    if grey.min() > 127:
        raise PageError(f"{which}: the canvas is empty: draw the thread as one stroke")
    path = Path(folder or tempfile.mkdtemp(prefix="evolve-page-")) / f"{which}-drawing.png"
    write_image(path, np.repeat(np.clip(grey, 0, 255).astype(np.uint8)[..., None], 3, axis=2))
    return path


def play(policy_name: str, backend_name: str, start: dict, goal: dict, actions: int, *, model: str | None = None,
         progress=None, folder: str | os.PathLike | None = None) -> Played:
    """One episode of the shelf policy `policy_name` on `backend_name` from `start` to `goal` (each the keywords
    of `thread` but `which`), at most `actions` actions, a traced policy's checks predicting with `model` (one of
    PREDICTORS; None: its own), with its video, panels, plot and summary written into `folder` (default: a new
    temporary folder). `progress(fraction, text)`, if given, hears of each action."""
    shelved = shelf.files()
    if policy_name not in shelved:
        raise PageError(f"policy: choose one of the shelf's {len(shelved)} policies")
    if backend_name not in BACKENDS:
        raise PageError(f"backend: choose {' or '.join(sorted(BACKENDS))}")
    if isinstance(actions, bool) or not isinstance(actions, (int, float)) or not np.isfinite(actions) or actions != int(actions) \
            or not 1 <= actions <= MAX_ACTIONS:
        raise PageError(f"actions: a whole number in 1..{MAX_ACTIONS}, got {actions!r}")
    if model is not None and model not in PREDICTORS:
        raise PageError(f"checks: choose one of {', '.join(PREDICTORS)}")
    folder = Path(folder or tempfile.mkdtemp(prefix="evolve-page-"))
    policy = shelf.read(shelved[policy_name], shelf=True)
    if model is not None and policy.config.policy_config.checks:
        policy = policy.checked_on(model=model)
    backend = policy.backend(backend_name)
    try:
        if progress is not None:
            progress(0.0, "making the start and the goal")
        states = {which: thread(backend=backend, which=which, folder=folder, **spec) for which, spec in (("start", start), ("goal", goal))}
        if order_free_distance(states["start"], states["goal"]) == 0:  # as `evolve solve` refuses it
            raise PageError("goal: the goal is the start: there is nothing to solve")
        report = None if progress is None else lambda done, total: progress(done / (total + 1), f"action {done} of {total}")
        solution = solve(policy, backend, states["start"], states["goal"], actions=int(actions), maps=True, name=policy_name,
                         progress=report)
        if progress is not None:
            progress(int(actions) / (int(actions) + 1), "filming the episode")
        return _show(solution, backend, folder)
    finally:
        backend.close()


def _show(solution: Solution, backend, folder: Path) -> Played:
    from evolve.figures import episode_curve
    from evolve.video import action_panels, solution_video

    video = folder / "episode.mp4"
    solution_video(video, backend, solution, title=solution.policy)
    plot = folder / "scores.png"
    write_bytes(plot, episode_curve(solution.scores, solution.heuristic))
    heuristic = "" if solution.heuristic is None else f" (the iterated heuristic on the same start and goal: {solution.heuristic:.3f})"
    ending = f"stopped after {len(solution.actions)} actions" if solution.stopped else f"took all {len(solution.actions)} actions"
    summary = (f"**Final score {solution.final:.3f}**{heuristic}; 0 is the goal reached, 1 unchanged (order-free). "
               f"{solution.policy} on the {backend.name} thread {ending}.")
    return Played(solution, video, action_panels(backend, solution), plot, summary)
