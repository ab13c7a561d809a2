"""Learning from labelled moves: the samples and the loss both the supervised ceiling
(`lab.supervised`) and Lamarckian tuning (`evolve.lamarck`) train on.

Each sample is one generating move of a task: the CNN sees (state before the move, goal),
and the cross-entropy of its pick map (logits over the R x R cells) is taken against the
cell of the moved node, that of its place map against the cell of the move's target (for a
one-step task, the moved node's goal position).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from evolve.policy import PolicyConfig, fft_product, fft_size, input_maps
from mjthread import Backend, Tasks
from mjthread.geometry import point_to_cell


def samples(backend: Backend, tasks: Tasks, resolution: int) -> tuple[np.ndarray, np.ndarray]:
    """One sample per generating move: inputs (S, 2, R, R) uint8 and labels (S, 2) flat cells (pick, place)."""
    goal = backend.observe(tasks.goal, resolution)
    rows = np.arange(len(tasks))
    state, inputs, labels = tasks.start, [], []
    for k in range(tasks.moves):
        node = tasks.nodes[:, k]
        target = tasks.goal[rows, node] if tasks.moves == 1 else tasks.targets[:, k]
        pick_r, pick_c = point_to_cell(state[rows, node], resolution)
        place_r, place_c = point_to_cell(np.clip(target, -1, 1), resolution)
        inputs.append(np.stack([backend.observe(state, resolution), goal], axis=1))
        labels.append(np.stack([pick_r * resolution + pick_c, place_r * resolution + place_c], axis=1))
        state = backend.apply(state, node, target)
    return np.concatenate(inputs), np.concatenate(labels)


def forward(weights: list[torch.Tensor], x: torch.Tensor, activation: str) -> torch.Tensor:
    """Logits (B, 2, R, R) of the CNN: x (B, 2, R, R); no normalisation after the last layer.

    The same 'same' cross-correlations as `evolve.cnn_forward`, as differentiable FFT
    products (several times faster than conv2d's backward for 17 x 17 kernels on a CPU).
    """
    R = x.shape[-1]
    for layer, w in enumerate(weights):
        k = w.shape[-1]
        n = fft_size(R, k)
        wf = torch.fft.rfft2(torch.flip(w, dims=(-2, -1)), s=(n, n))
        x = fft_product(torch.fft.rfft2(x, s=(n, n)), wf[None], R, k)[0]
        if layer < len(weights) - 1:
            x = torch.relu(x) if activation == "relu" else torch.softmax(x.flatten(-2), dim=-1).view_as(x)
    return x


def loss(weights: list[torch.Tensor], x: torch.Tensor, labels: torch.Tensor, activation: str,
         mask: torch.Tensor | None = None) -> torch.Tensor:
    """Mean cross-entropy of the pick and place maps against their labelled cells.

    x: (B, C, R, R) input maps; labels: (B, 2) flat cells; mask: (B, 2, R * R) bool, the
    cells each map may choose (the labelled cell always among them), or None for all.
    """
    logits = forward(weights, x, activation).flatten(-2)  # (B, 2, R * R)
    if mask is not None:
        mask = mask.scatter(-1, labels[..., None], True)
        logits = logits.masked_fill(~mask, -1e9)
    return F.cross_entropy(logits.reshape(-1, logits.shape[-1]), labels.reshape(-1))


def batch_maps(policy: PolicyConfig, rasters: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
    """The policy's input maps (B, C, R, R) float32 and the choice mask of `loss` from rasters (B, 2, R, R) uint8."""
    current, goal = rasters[:, 0].numpy(), rasters[:, 1].numpy()
    x = torch.as_tensor(input_maps(current, goal, policy.inputs))
    if not (policy.pick_on_thread or policy.place_on_goal):
        return x, None
    free = torch.ones(rasters.shape[0], rasters.shape[-1] ** 2, dtype=torch.bool)
    pick = rasters[:, 0].flatten(1) > 0 if policy.pick_on_thread else free
    place = rasters[:, 1].flatten(1) > 0 if policy.place_on_goal else free
    return x, torch.stack([pick, place], dim=1)
