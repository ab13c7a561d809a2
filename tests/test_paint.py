import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from evolve.cppn import random_cppn
from evolve.paint import PaintCache, kernel_coordinates, paint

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
