import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import torch

from evolve.cppn import CPPNConfig, random_cppn
from evolve.paint import PaintCache, TorchPainter, kernel_coordinates, paint

FUNCTIONS = [math.sin, math.cos, lambda z: math.exp(-z * z), math.tanh]


def evaluate(tree, inputs):
    if isinstance(tree, int):
        return inputs[tree]
    op, w1, w2, left, right = tree
    return FUNCTIONS[op](w1 * evaluate(left, inputs) + w2 * evaluate(right, inputs))


def slow_paint(cppn, size):
    out = np.empty((size, size))
    for i in range(size):
        for j in range(size):
            x, y = -1 + (2 * j + 1) / size, 1 - (2 * i + 1) / size
            raw = (x, y, math.hypot(x, y), math.atan2(y, x))
            inputs = [s * v + b for s, v, b in zip(cppn.scale, raw, cppn.shift)]
            out[i, j] = evaluate(cppn.tree, inputs)
    return out


@given(st.integers(0, 2**32 - 1), st.sampled_from([1, 3, 8, 17]))
def test_batched_painting_matches_a_pixel_by_pixel_evaluator(seed, size):
    rng = np.random.default_rng(seed)
    cppns = [random_cppn(rng) for _ in range(6)]
    kernels = paint(cppns, size)
    assert kernels.shape == (6, size, size) and kernels.dtype == np.float32
    for cppn, kernel in zip(cppns, kernels):
        assert np.allclose(kernel, slow_paint(cppn, size), atol=1e-6)
    assert (np.abs(kernels) <= 1).all()
    assert np.array_equal(kernels, paint(cppns, size))


def test_kernel_coordinates_put_the_centre_at_the_origin_and_row0_on_top():
    coords = kernel_coordinates(5).reshape(4, 5, 5)
    assert coords[0, 2, 2] == 0 and coords[1, 2, 2] == 0
    assert coords[1, 0, 0] > 0 and coords[0, 0, 0] < 0  # top-left pixel: x < 0, y > 0
    assert np.allclose(coords[2], np.hypot(coords[0], coords[1]))


def test_cache_paints_each_genome_once_per_size():
    rng = np.random.default_rng(0)
    cppns = [random_cppn(rng) for _ in range(10)]
    cache = PaintCache()
    first = cache.kernels(cppns + cppns[:3], 9)
    assert cache.painted == 10 and cache.reused == 3
    again = cache.kernels(cppns[::-1], 9)
    assert cache.painted == 10 and np.array_equal(again, first[:10][::-1])
    cache.kernels(cppns[:2], 5)
    assert cache.painted == 12
    assert np.array_equal(first[:10], paint(cppns, 9))


def test_cache_capacity_is_bounded():
    rng = np.random.default_rng(0)
    cache = PaintCache(capacity=4)
    cache.kernels([random_cppn(rng) for _ in range(10)], 3)
    assert len(cache) == 4


@given(st.integers(0, 2**32 - 1), st.sampled_from([1, 5, 17]))
def test_torch_painter_paints_the_same_kernels_and_rebuilds_the_same_genomes(seed, size):
    rng = np.random.default_rng(seed)
    cppns = [random_cppn(rng, CPPNConfig(max_depth=4, grow=0.7)) for _ in range(5)]
    painter = TorchPainter(cppns)
    assert np.array_equal(painter.paint(size).float().numpy(), paint(cppns, size))
    assert painter.cppns() == cppns


def test_torch_painter_gradients_agree_with_finite_differences():
    rng = np.random.default_rng(3)
    cppns = [random_cppn(rng, CPPNConfig(max_depth=3, grow=0.9)) for _ in range(3)]
    painter = TorchPainter(cppns, requires_grad=True)
    probe = torch.as_tensor(rng.normal(size=(3, 7, 7)))
    objective = lambda: (painter.paint(7) * probe).sum()
    objective().backward()
    for tensor in painter.parameters:
        flat, grad = tensor.data.view(-1), tensor.grad.view(-1)
        for k in rng.choice(flat.numel(), size=min(6, flat.numel()), replace=False):
            old = flat[k].item()
            flat[k] = old + 1e-6
            up = objective().item()
            flat[k] = old - 1e-6
            down = objective().item()
            flat[k] = old
            assert abs((up - down) / 2e-6 - grad[k].item()) < 1e-4 * (1 + abs(grad[k].item()))
    painter.scale.data += 0.5
    changed = painter.cppns()
    assert [c.tree for c in changed] == [c.tree for c in cppns]
    assert np.array_equal(paint(changed, 7), painter.paint(7).detach().float().numpy())
