"""A thread from a spec: the starts and goals a user hands the project (`thread_from`).

Specs, the same in Python and on the command line (`evolve solve --start SPEC --goal SPEC`):
- `random`: a random thread of the backend, drawn by `rng`;
- `shape:NAME` (`mjthread.shapes.SHAPES`) at a random pose, or `shape:NAME@x,y,degrees`: its nodes'
  centroid at (x, y), its first segment heading `degrees` anticlockwise from +x;
- `FILE.json` (a list of n [x, y] pairs, or an object with such a list under "state") or `FILE.npy`
  (an (n, 2) array): a state of the backend's n nodes, in the field, neighbours one spacing apart
  within EDGE_TOLERANCE;
- `FILE.png`, `.jpg` or `.jpeg`: a one-stroke line drawn on a picture of the table
  (`mjthread.images.image_line`), laid along by the thread.
The thread is returned as the backend holds it at rest (on the cable: settled on the table).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from mjthread import validate
from mjthread.backends.base import Backend
from mjthread.files import regular_file
from mjthread.geometry import segment_lengths
from mjthread.images import ImageLine, image_line
from mjthread.shapes import SHAPES, named_shape

EDGE_TOLERANCE = 0.05
"""A state file's neighbour distances may differ from the spacing by this fraction (the cable stretches 0.4-4%)."""
IMAGES = (".png", ".jpg", ".jpeg")
"""Picture files a spec may name."""
STATES = (".json", ".npy")
"""State files a spec may name."""
MAX_STATE_BYTES = 2**20
"""The largest state file read."""


class SpecError(ValueError):
    """A spec cannot be made into a thread; the message names it."""


@dataclasses.dataclass(frozen=True)
class Thread:
    """A thread made from a spec, with what its making measured."""

    state: np.ndarray
    """The thread, (n, 2), as the backend holds it at rest."""
    kind: str
    """"random", "shape", "state" or "image"."""
    line: ImageLine | None = None
    """For an image: the drawn line's fit (error, length ratio)."""


def thread_from(spec: str, backend: Backend, *, rng: np.random.Generator | None = None) -> np.ndarray:
    """The thread a spec names, (n, 2), as `backend` holds it at rest; SpecError naming the spec otherwise."""
    return make_thread(spec, backend, rng=rng).state


def make_thread(spec: str, backend: Backend, *, rng: np.random.Generator | None = None, name: str = "spec") -> Thread:
    """`thread_from` with what the making measured; `name` (e.g. "--goal") leads every error."""
    if not isinstance(backend, Backend):
        raise ValueError(f"backend must be a Backend (see mjthread.make_backend), got {backend!r}")
    if not isinstance(spec, str) or not spec:
        raise SpecError(f"{name} must be a spec: random, shape:NAME[@x,y,degrees], or a .json, .npy, .png or .jpg file; got {spec!r}")
    if rng is not None and not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy Generator such as np.random.default_rng(seed), got {rng!r}")
    rng = np.random.default_rng() if rng is None else rng
    if spec == "random":
        return Thread(backend.random_states(1, rng)[0], "random")
    if spec.startswith("shape:"):
        return Thread(_settle(backend, _shape(spec, backend, rng, name), name), "shape")
    suffix = Path(spec).suffix.lower()
    if suffix not in IMAGES + STATES:
        raise SpecError(f"{name} {spec!r}: not a spec (random, shape:NAME[@x,y,degrees], or a file ending in "
                        f"{', '.join(STATES + IMAGES)})")
    regular_file(spec, f"{name} ", SpecError)
    if suffix in IMAGES:
        try:
            line = image_line(spec, backend.n_nodes, backend.spacing)
        except ValueError as exc:
            raise SpecError(f"{name} {exc}") from None
        return Thread(_settle(backend, line.state, name), "image", line)
    return Thread(_settle(backend, _checked(_state_file(spec, name), backend, f"{name} {spec}"), name), "state")


def _shape(spec: str, backend: Backend, rng, name: str) -> np.ndarray:
    shape, _, pose = spec.removeprefix("shape:").partition("@")
    if shape not in SHAPES:
        raise SpecError(f"{name} {spec!r}: unknown shape {shape!r}; the shapes are {', '.join(SHAPES)}")
    values = None
    if pose:
        try:
            values = [float(v) for v in pose.split(",")]
        except ValueError:
            values = []
        if len(values) != 3 or not np.isfinite(values).all():
            raise SpecError(f"{name} {spec!r}: the pose must be x,y,degrees (three numbers), got {pose!r}")
    try:
        return named_shape(shape, backend.n_nodes, backend.spacing, backend.angle_limit, pose=values, rng=rng)
    except ValueError as exc:
        raise SpecError(f"{name} {spec!r}: {exc}") from None


def _state_file(path: str, name: str) -> np.ndarray:
    """The (n, 2) array a .json or .npy file holds."""
    where = f"{name} {path}"
    if Path(path).stat().st_size > MAX_STATE_BYTES:
        raise SpecError(f"{where}: larger than {MAX_STATE_BYTES // 2**10} KiB, too large for a thread state")
    try:
        if path.lower().endswith(".npy"):
            value = np.load(path, allow_pickle=False)
        else:
            value = json.loads(Path(path).read_text())
            if isinstance(value, dict) and "state" not in value:
                raise SpecError(f"{where}: the state must be a list of [x, y] pairs, or an object holding one under \"state\"")
            value = value["state"] if isinstance(value, dict) else value
    except SpecError:
        raise
    except (OSError, ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise SpecError(f"{where}: not a state file ({type(exc).__name__}: {str(exc).splitlines()[0][:80] if str(exc) else ''})") from None
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise SpecError(f"{where}: the state must be a list of [x, y] pairs") from None


def _checked(state: np.ndarray, backend: Backend, where: str) -> np.ndarray:
    """A user's state as a thread of `backend`, or SpecError saying what is wrong."""
    n = backend.n_nodes
    if state.shape != (n, 2):
        raise SpecError(f"{where}: the state must be ({n}, 2), {n} nodes of this backend, got shape {state.shape}")
    if not np.isfinite(state).all():
        raise SpecError(f"{where}: the state holds NaN or infinite values")
    if np.abs(state).max() > 1.0 + validate.FIELD_TOLERANCE:
        raise SpecError(f"{where}: the state has nodes outside the field [-1, 1]^2")
    edges = segment_lengths(state) / backend.spacing
    low = 0.0 if getattr(getattr(backend, "config", None), "extensible", False) else 1 - EDGE_TOLERANCE
    bad = np.flatnonzero((edges < low) | (edges > 1 + EDGE_TOLERANCE))
    if bad.size:
        raise SpecError(f"{where}: neighbours must lie one spacing ({backend.spacing:.4f}) apart within "
                        f"{EDGE_TOLERANCE:.0%}; nodes {bad[0]} and {bad[0] + 1} lie {edges[bad[0]] * backend.spacing:.4f} apart")
    return state


def _settle(backend: Backend, state: np.ndarray, name: str) -> np.ndarray:
    failures = backend.failures
    settled = backend.settle(state[None])[0]
    if backend.failures > failures:
        raise SpecError(f"{name}: the thread could not be laid on the table (its simulation diverged)")
    return settled
