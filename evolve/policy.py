"""The fixed-architecture, fully convolutional CNN policy, batched over individuals x tasks.

Every layer is a 'same' convolution (zero padding, no bias) followed by a softmax over each
map's R x R cells (the paper's; `activation="relu"` puts a ReLU after the hidden layers
instead, the last layer keeps its softmax). Convolutions run as FFT products (float32): the maps and kernels are
zero-padded to an N x N grid with N >= R + k // 2 (enough for the central R x R outputs to
be free of wrap-around), multiplied per frequency and summed over input maps, and
transformed back. For small kernels a grouped direct convolution is faster and is used
instead. The tests compare both with a slow, obviously correct per-individual `conv2d`
(tests/cnn_reference.py).
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from mjthread import validate
from mjthread.geometry import SNAP_RADIUS, cell_to_point, snap_pick
from mjthread.models import PREDICTORS
from mjthread.raster import distance_map

INPUT_MAPS = ("current", "goal", "current_only", "goal_only", "x", "y", "current_distance", "goal_distance",
              "current_from_goal", "goal_from_current", "pick", "shift")
"""Input maps a CNN can be given: the two rasters, each without the other (current and not
goal, goal and not current), the cell centres' x and y coordinates, each cell's distance
(field units) to the nearest thread cell and to the nearest goal cell (the features the
heuristic ranks by), the same distances on the other raster's cells only and scaled so that
the largest is 1 (`current_from_goal`: on each thread cell its distance to the goal, whose
argmax is the heuristic's pick; `goal_from_current`: on each goal cell its distance to the
thread, the heuristic's place; sparse like the rasters, so that a kernel's sum over them
does not swamp the other maps), and `pick`: the cell of the node the pick grasped, one-hot (zeros while
the pick map is computed; one-layer CNNs only, see `pick_term`), so that the place map can
depend on the pick; `shift`: on each thread cell its distance to its counterpart on the traced
goal line, over 2 (the traced policy's, `evolve.actors.checked_move`; `checks` > 0 only)."""
ACTIVATIONS = ("softmax", "relu")
"""What follows each hidden convolution layer."""
DIRECT_BELOW = 7
"""Kernels smaller than this use direct convolution under method='auto'."""
CHUNK_BYTES = 8 * 2**20
"""Approximate size of the largest spectrum held at once: the population is processed in chunks of
individuals, and tasks in blocks when one individual's spectra over all tasks would exceed it
(small enough to stay in cache: 28 MiB chunks were 1.3x-2x slower)."""
GPU_CHUNK_BYTES = 2**30
"""The same on a GPU, where fewer and larger kernel launches are what is fast."""


STOP_RULES = ("never", "observed")
"""`PolicyConfig.stop` values."""


@dataclasses.dataclass(frozen=True)
class PolicyConfig:
    """How the CNN sees a task and how its maps become an action; the defaults are the paper's."""

    inputs: tuple = ("current", "goal")
    """Input maps of the first layer, names from INPUT_MAPS (the first layer takes this many)."""
    activation: str = "softmax"
    """After each hidden layer: "softmax" over each map's cells (the paper's) or "relu"."""
    pick_on_thread: bool = False
    """Restrict the pick argmax to cells the thread occupies (the paper's argmax is free)."""
    place_on_goal: bool = False
    """Restrict the place argmax to cells the goal occupies."""
    stop: str = "never"
    """When an episode of several actions ends early (`TrainConfig.actions`): "never", or "observed":
    after an action that did not shrink the observed mismatch of the rasters, or once that is at
    most `stop_below`. It sees only the rasters, never the score."""
    stop_below: float = 0.0
    """With stop "observed": the mismatch (`raster_mismatch`) at or below which the policy stops."""
    checks: int = 0
    """0: the maps' argmaxes act. k > 0: the traced policy (`evolve.actors.TracedActor`): the pick map's k best
    thread cells each way round, placed on their counterparts and checked on a model of the thread."""
    model: str = "kinematic"
    """What the checks predict with (`evolve.actors.thread_model`): "kinematic" (the kinematic thread), "world" (the
    backend itself) or a fitted model's name (`mjthread.models.MODELS`: "cable", fitted to the MuJoCo cable)."""

    margin: float = 0.0
    """The traced policy acts only where a checked move is predicted to bring the thread nearer its goal by
    more than this (mean point distance, field units): a model's error makes smaller gains noise."""

    refine: int = 0
    """Rounds of a pattern search on the model that move the traced policy's chosen place target to a better
    neighbour, from half a spacing away, halving (0: the counterpart itself)."""
    verify: int = 0
    """The traced policy's `verify` candidates predicted nearest the goal by its model are checked again on the
    backend itself, and the nearest there is taken (a cheaper check on the world than `model` "world"; 0: none)."""

    smooth: int = 0
    """Passes of a (1, 2, 1) / 4 filter over the traced walk's cell centres before the traced policy's lines are
    resampled from it (`mjthread.trace.Trace.line`): the staircase of cells is longer than the thread."""
    track: bool = False
    """After an action the traced policy starts its next checks from where its check predicted the thread went,
    fitted to the raster seen then (`mjthread.trace.register`), instead of tracing that raster afresh (within an
    episode: `Policy.episode`, `evolve solve`, an evaluation; `Policy.act` alone has no memory)."""
    lookahead: int = 0
    """The traced policy's `lookahead` candidates predicted nearest are each valued by the best second move after
    them (every point onto its counterpart, on the model), so that a move that only pays with the next one is seen."""

    def __post_init__(self):
        inputs = tuple(self.inputs) if isinstance(self.inputs, (list, tuple)) else self.inputs
        object.__setattr__(self, "inputs", inputs)
        if not isinstance(inputs, tuple) or not inputs or any(name not in INPUT_MAPS for name in inputs):
            raise ValueError(f"inputs must be a non-empty list of names from {', '.join(INPUT_MAPS)}, got {self.inputs!r}")
        if len(set(inputs)) != len(inputs):
            raise ValueError(f"inputs must not repeat a map, got {self.inputs!r}")
        validate.choice(self.activation, "activation", ACTIVATIONS)
        validate.boolean(self.pick_on_thread, "pick_on_thread")
        validate.boolean(self.place_on_goal, "place_on_goal")
        validate.choice(self.stop, "stop", STOP_RULES)
        validate.number(self.stop_below, "stop_below", 0.0, 1.0)
        validate.integer(self.checks, "checks", 0, 64)
        validate.choice(self.model, "model", PREDICTORS)
        validate.number(self.margin, "margin", 0.0, 1.0)
        validate.integer(self.refine, "refine", 0, 16)
        validate.integer(self.verify, "verify", 0, 128)
        validate.integer(self.lookahead, "lookahead", 0, 128)
        validate.integer(self.smooth, "smooth", 0, 64)
        validate.boolean(self.track, "track")
        if self.lookahead and self.refine:
            raise ValueError(f"lookahead and refine do not go together (a refined target is valued one move ahead), "
                             f"got lookahead {self.lookahead} and refine {self.refine}")
        if ("shift" in inputs) != (self.checks > 0) or (self.checks and "pick" in inputs):
            raise ValueError(f"the shift input map and checks > 0 go together (and without the pick map), "
                             f"got inputs {list(inputs)} and checks {self.checks}")


def input_maps(current: np.ndarray, goal: np.ndarray, names: Sequence[str] = ("current", "goal"), *,
               shift: np.ndarray | None = None) -> np.ndarray:
    """The CNN's input maps: current, goal (..., R, R) {0, 1} -> (..., len(names), R, R) float32;
    `shift` (..., R, R) is the map of that name (`mjthread.trace.checked_move`), needed when it is named."""
    current, goal = (validate.real(x, f"input_maps: {name}", np.float32) for x, name in ((current, "current"), (goal, "goal")))
    R = current.shape[-1]
    unknown = [name for name in names if name not in INPUT_MAPS] if len(names) else ["(no names)"]
    if unknown or current.ndim < 2 or current.shape[-2] != R or goal.shape[-2:] != current.shape[-2:]:
        raise ValueError(f"input_maps: names must come from INPUT_MAPS (unknown: {unknown}) and current, goal be "
                         f"(..., R, R) rasters of one size, got {current.shape} and {goal.shape}")
    try:
        shape = np.broadcast_shapes(current.shape, goal.shape)
    except ValueError:
        raise ValueError(f"input_maps: current {current.shape} and goal {goal.shape} do not broadcast") from None
    centres = cell_to_point(*np.meshgrid(np.arange(R), np.arange(R), indexing="ij"), R).astype(np.float32)
    make = {
        "current": lambda: current, "goal": lambda: goal,
        "current_only": lambda: current * (1 - goal), "goal_only": lambda: goal * (1 - current),
        "x": lambda: centres[..., 0], "y": lambda: centres[..., 1],
        "current_distance": lambda: _distances(current), "goal_distance": lambda: _distances(goal),
        "current_from_goal": lambda: _scaled(_distances(goal) * current),
        "goal_from_current": lambda: _scaled(_distances(current) * goal),
        "pick": lambda: np.zeros(shape, np.float32),
        "shift": lambda: validate.real(shift, "input_maps: shift", np.float32),
    }
    if "shift" in names and shift is None:
        raise ValueError("input_maps: the shift map is named but not given (shift=...)")
    return np.stack([np.broadcast_to(make[name](), shape) for name in names], axis=-3)


def _scaled(maps: np.ndarray) -> np.ndarray:
    """(..., R, R) maps >= 0 divided by their largest value (a map of zeros stays zero)."""
    top = maps.max(axis=(-2, -1), keepdims=True)
    return np.divide(maps, top, out=np.zeros_like(maps), where=top > 0)


def _distances(rasters: np.ndarray) -> np.ndarray:
    """distance_map of (..., R, R) rasters, computed once per distinct raster."""
    R = rasters.shape[-1]
    flat = rasters.reshape(-1, R * R)
    distinct, index = np.unique(flat, axis=0, return_inverse=True)
    return distance_map(distinct.reshape(-1, R, R))[index.reshape(-1)].reshape(rasters.shape)


def cnn_forward(kernels: Sequence, observations, *, device: str | torch.device = "cpu", method: str = "auto",
                activation: str = "softmax", logits: bool = False) -> torch.Tensor:
    """Run P CNNs on T tasks each.

    kernels: per layer (P, out, in, k, k), last out = 2, layers chained. observations:
    (T, C, R, R) shared by all individuals, or (P, T, C, R, R), C = the first layer's in
    (2 for the paper: current, goal); binary or float. Returns float32 maps (P, T, 2, R, R)
    on `device`, each map softmaxed over its R * R cells (channel 0 = pick, 1 = place).
    method: "auto", "fft" or "direct". activation: after the hidden layers, "softmax"
    (per map) or "relu". logits: return the last layer's maps before their softmax.
    """
    device = torch_device(device)
    weights = _check_kernels(kernels, device)
    x, shared = _check_observations(observations, weights[0].shape[0], weights[0].shape[2], device)
    validate.choice(method, "method", ("auto", "fft", "direct"))
    validate.choice(activation, "activation", ACTIVATIONS)
    logits = validate.boolean(logits, "logits")
    P, T, R, k = weights[0].shape[0], x.shape[-4], x.shape[-1], weights[0].shape[-1]
    use_fft = method == "fft" or (method == "auto" and k >= DIRECT_BELOW)
    n = fft_size(R, k)
    budget = CHUNK_BYTES if device.type == "cpu" else GPU_CHUNK_BYTES
    pairs = max(1, budget // (max(w.shape[1] for w in weights) * n * (n // 2 + 1) * 8))
    if T > pairs:  # tasks in blocks, each computed alone (exactly the same numbers)
        return torch.cat([cnn_forward(weights, x[..., t:t + pairs, :, :, :], device=device, method=method,
                                      activation=activation, logits=logits) for t in range(0, T, pairs)], dim=1)
    step = pairs // T
    out = torch.empty((P, T, 2, R, R), dtype=torch.float32, device=device)
    activate = [_softmax_maps if activation == "softmax" or layer == len(weights) - 1 else torch.relu
                for layer in range(len(weights))]
    if logits:
        activate[-1] = _identity
    with torch.no_grad():
        shared_spectrum = torch.fft.rfft2(x, s=(n, n)) if use_fft and shared else None
        first = (_distinct_first_maps(weights[0], shared_spectrum, R, k, activate[0], chunk=budget)
                 if shared_spectrum is not None else None)
        for start in range(0, P, step):
            stop = min(P, start + step)
            h = x if shared else x[start:stop]
            for layer, w in enumerate(weights):
                if layer == 0 and first is not None:
                    maps, index = first
                    h = maps[index[start:stop]].transpose(1, 2).contiguous()  # (p, T, out, R, R)
                    continue
                if use_fft:
                    hf = shared_spectrum if layer == 0 and shared else torch.fft.rfft2(h, s=(n, n))
                    wf = torch.fft.rfft2(torch.flip(w[start:stop], dims=(-2, -1)), s=(n, n))
                    h = fft_product(hf, wf, R, k)
                else:
                    h = _direct_layer(h, w[start:stop])
                h = activate[layer](h)
            out[start:stop] = h
    if not torch.isfinite(out).all():  # finite input, but past float32's range on the way
        raise ValueError("cnn_forward: the maps overflowed float32 (NaN or infinite values): the kernels or "
                         "observations are too large in magnitude")
    return out


def decode(maps, states: np.ndarray, *, snap: float = SNAP_RADIUS, pick_mask=None,
           place_mask=None) -> tuple[np.ndarray, np.ndarray]:
    """Actions from output maps: maps (B, 2, R, R), states (B, n, 2) -> node (B,), target (B, 2).

    The argmax cell of map 0 (first index on ties) is the pick: the node nearest its
    centre, or -1 (no manipulation) if that node is farther than `snap`. The centre of the
    argmax cell of map 1 is the place target. `pick_mask` and `place_mask` (B, R, R), when
    given, restrict each argmax to their nonzero cells (a row with none is unrestricted).
    """
    maps = maps.detach().cpu().numpy() if isinstance(maps, torch.Tensor) else np.asarray(maps)
    states = validate.states(states)
    if maps.ndim != 4 or maps.shape[1] != 2 or maps.shape[2] != maps.shape[3] or maps.shape[2] == 0:
        raise ValueError(f"maps must have shape (B, 2, R, R), got {maps.shape}")
    if states.ndim != 3 or states.shape[0] != maps.shape[0] or states.shape[2] != 2:
        raise ValueError(f"states must have shape ({maps.shape[0]}, n, 2), got {states.shape}")
    B, R = maps.shape[0], maps.shape[-1]
    if np.iscomplexobj(maps) or not np.isfinite(maps).all():
        raise ValueError("maps must hold real, finite values (no complex, NaN or infinite ones)")
    for name, mask in (("pick_mask", pick_mask), ("place_mask", place_mask)):
        if mask is not None and validate.real(mask, name, None).shape != (B, R, R):
            raise ValueError(f"{name} must have shape ({B}, {R}, {R}), got {np.shape(mask)}")
    snap = validate.number(snap, "snap", 0.0)
    pick, place = argmax_cells(maps, pick_mask, place_mask)
    return snap_pick(states, cell_to_point(pick // R, pick % R, R), snap), cell_to_point(place // R, place % R, R)


def argmax_cells(maps, pick_mask=None, place_mask=None) -> tuple[np.ndarray, np.ndarray]:
    """The first argmax cell of each map: maps (B, 2, R, R) -> pick, place (B,) int64 (row * R + col),
    each restricted to the nonzero cells of its mask (B, R, R) when given (a row with none is unrestricted)."""
    maps = maps.detach().cpu().numpy() if isinstance(maps, torch.Tensor) else np.asarray(maps)
    B, R = maps.shape[0], maps.shape[-1]
    flat = maps.reshape(B, 2, R * R)
    return tuple(_masked_argmax(flat[:, k], mask, B, R) for k, mask in ((0, pick_mask), (1, place_mask)))


def _masked_argmax(values: np.ndarray, mask, B: int, R: int) -> np.ndarray:
    """First argmax of values (B, R*R) over the nonzero cells of mask (B, R, R), or over all."""
    if mask is None:
        return values.argmax(axis=-1)
    mask = np.asarray(mask).reshape(B, R * R) != 0
    mask |= ~mask.any(axis=-1, keepdims=True)
    return np.where(mask, values, -np.inf).argmax(axis=-1)


def pick_term(kernels: np.ndarray, rows: np.ndarray, cols: np.ndarray, resolution: int) -> np.ndarray:
    """What a one-hot input map at cell (rows, cols) adds to a 'same' cross-correlation: the
    kernel, flipped, centred on the cell. kernels (B, k, k), rows and cols (B,) -> (B, R, R)."""
    B, k, R = kernels.shape[0], kernels.shape[-1], resolution
    h = k // 2
    padded = np.zeros((B, k + 2 * R, k + 2 * R), np.float32)  # zeros where the kernel does not reach
    padded[:, R:R + k, R:R + k] = kernels[:, ::-1, ::-1]
    r = (R + h - rows)[:, None] + np.arange(R)
    c = (R + h - cols)[:, None] + np.arange(R)
    return padded[np.arange(B)[:, None, None], r[:, :, None], c[:, None, :]]


def _identity(x: torch.Tensor) -> torch.Tensor:
    return x


def _softmax_maps(x: torch.Tensor) -> torch.Tensor:
    shape = x.shape
    return torch.softmax(x.reshape(*shape[:-2], -1), dim=-1).reshape(shape)


def fft_size(resolution: int, k: int) -> int:
    """Smallest 7-smooth N >= resolution + k // 2."""
    n = resolution + k // 2
    while True:
        m = n
        for f in (2, 3, 5, 7):
            while m % f == 0:
                m //= f
        if m == 1:
            return n
        n += 1


def _distinct_first_maps(w: torch.Tensor, spectrum: torch.Tensor, R: int, k: int, activate, *,
                         chunk: int, budget: int = 2**28) -> tuple[torch.Tensor, torch.Tensor] | None:
    """The first layer on shared inputs, once per distinct kernel row: w (P, out, in, k, k),
    spectrum (T, in, n, m) -> maps (U, T, R, R) activated and index (P, out) into them.

    A bred population holds few distinct CPPNs, so many (individual, map) pairs share all
    their first-layer kernels and hence their maps. Each map is computed exactly as in the
    population (same elementwise products), so this changes no number. None when the rows
    are mostly distinct or their maps would not fit `budget` bytes.
    """
    P, out = w.shape[:2]
    rows, index = torch.unique(w.reshape(P * out, -1), dim=0, return_inverse=True)
    T, n = spectrum.shape[0], spectrum.shape[-2]
    if rows.shape[0] > 0.75 * P * out or rows.shape[0] * T * R * R * 4 > budget:
        return None
    wf = torch.fft.rfft2(torch.flip(rows.view(-1, 1, *w.shape[2:]), dims=(-2, -1)), s=(n, n))
    step = max(1, int(chunk // (T * n * (n // 2 + 1) * 8)))
    maps = torch.cat([activate(fft_product(spectrum, wf[u:u + step], R, k))[:, :, 0] for u in range(0, len(rows), step)])
    return maps, index.view(P, out)


def fft_product(xf: torch.Tensor, wf: torch.Tensor, R: int, k: int) -> torch.Tensor:
    """'Same' cross-correlation from spectra: xf (T, in, n, m) shared or (p, T, in, n, m), wf (p, out, in, n, m).

    Returns (p, T, out, R, R). The per-frequency sums over input maps run as elementwise
    multiply-adds, one input map at a time: every individual's numbers are then the same
    whatever else is in the batch (einsum's batched matrix products change their summation
    with the batch's shape), so a population split into chunks of any size, across
    workers too, gives bit-identical maps.
    """
    n, h = xf.shape[-2], k // 2
    x = xf if xf.dim() == 5 else xf[None]
    y = wf[:, None, :, 0] * x[:, :, None, 0]
    for i in range(1, wf.shape[2]):
        y.addcmul_(wf[:, None, :, i], x[:, :, None, i])
    y = torch.fft.irfft2(y, s=(n, n))
    return y[..., h:h + R, h:h + R].contiguous()


def _direct_layer(x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """'Same' cross-correlation as one grouped conv2d over the chunk's individuals."""
    p, out_maps, in_maps, k = w.shape[0], w.shape[1], w.shape[2], w.shape[-1]
    if x.dim() == 4:
        x = x.unsqueeze(0).expand(p, *x.shape)
    T, R = x.shape[1], x.shape[-1]
    grouped = x.transpose(0, 1).reshape(T, p * in_maps, R, R)
    y = F.conv2d(grouped, w.reshape(p * out_maps, in_maps, k, k), padding=k // 2, groups=p)
    return y.reshape(T, p, out_maps, R, R).transpose(0, 1)


def _check_kernels(kernels: Sequence, device: torch.device) -> list[torch.Tensor]:
    if isinstance(kernels, (np.ndarray, torch.Tensor)) or len(kernels) == 0:
        raise ValueError("kernels must be a non-empty list of per-layer arrays (P, out, in, k, k)")
    weights = []
    for n, w in enumerate(kernels):
        if not isinstance(w, torch.Tensor) and np.asarray(w).dtype.kind not in "biuf":
            raise ValueError(f"kernels[{n}] must be a numeric array, got dtype {np.asarray(w).dtype}")
        w = torch.as_tensor(w)
        if w.dim() != 5 or w.shape[-1] != w.shape[-2] or w.shape[-1] % 2 == 0:
            raise ValueError(f"kernels[{n}] must have shape (P, out, in, k, k) with odd k, got {tuple(w.shape)}")
        if not (w.is_floating_point() and torch.isfinite(w).all()):
            raise ValueError(f"kernels[{n}] must hold finite floating-point values")
        weights.append(w.to(device=device, dtype=torch.float32))
    first = weights[0]
    for n, (a, b) in enumerate(zip(weights, weights[1:])):
        if b.shape[0] != first.shape[0] or b.shape[-1] != first.shape[-1]:
            raise ValueError(f"kernels[{n + 1}] has {b.shape[0]} individuals of size {b.shape[-1]}, "
                             f"kernels[0] has {first.shape[0]} of size {first.shape[-1]}")
        if a.shape[1] != b.shape[2]:
            raise ValueError(f"kernels[{n}] gives {a.shape[1]} maps but kernels[{n + 1}] takes {b.shape[2]}")
    if weights[-1].shape[1] != 2:
        raise ValueError("kernels: the last layer must give 2 maps (pick, place)")
    return weights


def torch_device(device) -> torch.device:
    """The torch device named by `device` ("cpu", "cuda", "cuda:1", a torch.device); ValueError, in one
    line, for any other name or for CUDA on a machine without it."""
    try:
        device = torch.device(device)
    except (RuntimeError, TypeError):
        raise ValueError(f"device {device!r} is not a torch device such as 'cpu', 'cuda' or 'cuda:1'") from None
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device {str(device)!r}: CUDA is not available on this machine (use device='cpu')")
    if device.type not in ("cpu", "cuda"):
        raise ValueError(f"device must be 'cpu' or 'cuda', got {str(device)!r}")
    return device


def _check_observations(observations, individuals: int, channels: int, device: torch.device) -> tuple[torch.Tensor, bool]:
    try:
        x = torch.as_tensor(np.asarray(observations) if not isinstance(observations, torch.Tensor) else observations)
    except (TypeError, ValueError, RuntimeError) as exc:
        raise ValueError(f"observations must be a numeric array: {exc}") from None
    if x.dtype not in (torch.bool, torch.uint8, torch.float32, torch.float64):
        raise ValueError(f"observations must be bool, uint8 or float, got {x.dtype}")
    if x.dim() not in (4, 5) or x.shape[-3] != channels or x.shape[-1] != x.shape[-2]:
        raise ValueError(f"observations must be (T, {channels}, R, R) or (P, T, {channels}, R, R), got {tuple(x.shape)}")
    if x.shape[-4] == 0 or x.shape[-1] == 0:
        raise ValueError(f"observations hold no tasks or no cells: shape {tuple(x.shape)}")
    if x.dim() == 5 and x.shape[0] != individuals:
        raise ValueError(f"observations hold {x.shape[0]} individuals, kernels {individuals}")
    x = x.to(device=device, dtype=torch.float32)
    if not torch.isfinite(x).all():
        raise ValueError("observations contain NaN or infinite values")
    return x, x.dim() == 4
