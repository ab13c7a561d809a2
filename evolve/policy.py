"""The fixed-architecture, fully convolutional CNN policy, batched over individuals x tasks.

Every layer is a 'same' convolution (zero padding, no bias) followed by a softmax over each
map's R x R cells. Convolutions run as FFT products (float32): the maps and kernels are
zero-padded to an N x N grid with N >= R + k // 2 (enough for the central R x R outputs to
be free of wrap-around), multiplied per frequency and summed over input maps, and
transformed back. For small kernels a grouped direct convolution is faster and is used
instead. `reference_forward` is the slow, obviously correct per-individual `conv2d`
version the tests compare against.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from mjthread.geometry import SNAP_RADIUS, cell_to_point
DIRECT_BELOW = 7
"""Kernels smaller than this use direct convolution under method='auto'."""
CHUNK_BYTES = 28 * 2**20
"""Approximate size of the largest spectrum held at once; individuals are processed in chunks."""


def cnn_forward(kernels: Sequence, observations, *, device: str | torch.device = "cpu", method: str = "auto") -> torch.Tensor:
    """Run P CNNs on T tasks each.

    kernels: per layer (P, out, in, k, k), first in = 2, last out = 2, layers chained.
    observations: (T, 2, R, R) shared by all individuals, or (P, T, 2, R, R); binary or
    float. Returns float32 maps (P, T, 2, R, R) on `device`, each map softmaxed over its
    R * R cells (channel 0 = pick, 1 = place). method: "auto", "fft" or "direct".
    """
    device = torch.device(device)
    weights = _check_kernels(kernels, device)
    x, shared = _check_observations(observations, weights[0].shape[0], device)
    if method not in ("auto", "fft", "direct"):
        raise ValueError(f"method must be 'auto', 'fft' or 'direct', got {method!r}")
    P, T, R, k = weights[0].shape[0], x.shape[-4], x.shape[-1], weights[0].shape[-1]
    use_fft = method == "fft" or (method == "auto" and k >= DIRECT_BELOW)
    n = _fft_size(R, k)
    step = max(1, int(CHUNK_BYTES // (T * max(w.shape[1] for w in weights) * n * (n // 2 + 1) * 8)))
    out = torch.empty((P, T, 2, R, R), dtype=torch.float32, device=device)
    with torch.no_grad():
        shared_spectrum = torch.fft.rfft2(x, s=(n, n)) if use_fft and shared else None
        for start in range(0, P, step):
            stop = min(P, start + step)
            h = x if shared else x[start:stop]
            for layer, w in enumerate(weights):
                if use_fft:
                    hf = shared_spectrum if layer == 0 and shared else torch.fft.rfft2(h, s=(n, n))
                    wf = torch.fft.rfft2(torch.flip(w[start:stop], dims=(-2, -1)), s=(n, n))
                    h = _fft_product(hf, wf, R, k)
                else:
                    h = _direct_layer(h, w[start:stop])
                h = _softmax_maps(h)
            out[start:stop] = h
    return out


def decode(maps, states: np.ndarray, *, snap: float = SNAP_RADIUS) -> tuple[np.ndarray, np.ndarray]:
    """Actions from output maps: maps (B, 2, R, R), states (B, n, 2) -> node (B,), target (B, 2).

    The argmax cell of map 0 (first index on ties) is the pick: the node nearest its
    centre, or -1 (no manipulation) if that node is farther than `snap`. The centre of the
    argmax cell of map 1 is the place target.
    """
    maps = maps.detach().cpu().numpy() if isinstance(maps, torch.Tensor) else np.asarray(maps)
    states = np.asarray(states, dtype=np.float64)
    if maps.ndim != 4 or maps.shape[1] != 2 or maps.shape[2] != maps.shape[3]:
        raise ValueError(f"maps must have shape (B, 2, R, R), got {maps.shape}")
    if states.ndim != 3 or states.shape[0] != maps.shape[0] or states.shape[2] != 2:
        raise ValueError(f"states must have shape ({maps.shape[0]}, n, 2), got {states.shape}")
    B, R = maps.shape[0], maps.shape[-1]
    best = maps.reshape(B, 2, R * R).argmax(axis=-1)
    pick = cell_to_point(best[:, 0] // R, best[:, 0] % R, R)
    target = cell_to_point(best[:, 1] // R, best[:, 1] % R, R)
    gap = np.sqrt(((states - pick[:, None, :]) ** 2).sum(axis=-1))
    node = gap.argmin(axis=1)
    node = np.where(gap[np.arange(B), node] <= snap, node, -1)
    return node.astype(np.int64), target


def reference_forward(kernels: Sequence, observations) -> torch.Tensor:
    """`cnn_forward` computed one individual at a time with `torch.nn.functional.conv2d`."""
    weights = _check_kernels(kernels, torch.device("cpu"))
    x, shared = _check_observations(observations, weights[0].shape[0], torch.device("cpu"))
    maps = []
    with torch.no_grad():
        for p in range(weights[0].shape[0]):
            h = x if shared else x[p]
            for w in weights:
                h = _softmax_maps(F.conv2d(h, w[p], padding=w.shape[-1] // 2))
            maps.append(h)
    return torch.stack(maps)


def _softmax_maps(x: torch.Tensor) -> torch.Tensor:
    shape = x.shape
    return torch.softmax(x.reshape(*shape[:-2], -1), dim=-1).reshape(shape)


def _fft_size(resolution: int, k: int) -> int:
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


def _fft_product(xf: torch.Tensor, wf: torch.Tensor, R: int, k: int) -> torch.Tensor:
    """'Same' cross-correlation from spectra: xf (T, in, n, m) shared or (p, T, in, n, m), wf (p, out, in, n, m).

    Returns (p, T, out, R, R).
    """
    n, h = xf.shape[-2], k // 2
    equation = "poiab,tiab->ptoab" if xf.dim() == 4 else "poiab,ptiab->ptoab"
    y = torch.fft.irfft2(torch.einsum(equation, wf, xf), s=(n, n))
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
    if first.shape[2] != 2 or weights[-1].shape[1] != 2:
        raise ValueError("kernels: the first layer must take 2 maps and the last must give 2")
    return weights


def _check_observations(observations, individuals: int, device: torch.device) -> tuple[torch.Tensor, bool]:
    x = torch.as_tensor(observations)
    if x.dtype not in (torch.bool, torch.uint8, torch.float32, torch.float64):
        raise ValueError(f"observations must be bool, uint8 or float, got {x.dtype}")
    if x.dim() not in (4, 5) or x.shape[-3] != 2 or x.shape[-1] != x.shape[-2]:
        raise ValueError(f"observations must be (T, 2, R, R) or (P, T, 2, R, R), got {tuple(x.shape)}")
    if x.dim() == 5 and x.shape[0] != individuals:
        raise ValueError(f"observations hold {x.shape[0]} individuals, kernels {individuals}")
    x = x.to(device=device, dtype=torch.float32)
    if not torch.isfinite(x).all():
        raise ValueError("observations contain NaN or infinite values")
    return x, x.dim() == 4
