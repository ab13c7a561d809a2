"""The CNN the slow, obviously correct way: the reference `evolve.policy.cnn_forward` is tested against."""

import torch
import torch.nn.functional as F

from evolve.policy import _check_kernels, _check_observations, _softmax_maps


def reference_forward(kernels, observations, *, activation: str = "softmax") -> torch.Tensor:
    """`cnn_forward` computed one individual at a time with `torch.nn.functional.conv2d`."""
    weights = _check_kernels(kernels, torch.device("cpu"))
    x, shared = _check_observations(observations, weights[0].shape[0], weights[0].shape[2], torch.device("cpu"))
    maps = []
    with torch.no_grad():
        for p in range(weights[0].shape[0]):
            h = x if shared else x[p]
            for layer, w in enumerate(weights):
                h = F.conv2d(h, w[p], padding=w.shape[-1] // 2)
                h = _softmax_maps(h) if activation == "softmax" or layer == len(weights) - 1 else torch.relu(h)
            maps.append(h)
    return torch.stack(maps)
