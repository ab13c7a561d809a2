import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjthread import make_backend, rasterize
from mjthread.geometry import point_to_cell


def connected_8(image):
    """True when the ones of a binary image form one 8-connected component."""
    ones = image.astype(bool)
    if not ones.any():
        return True
    reached = np.zeros_like(ones)
    reached[tuple(np.argwhere(ones)[0])] = True
    while True:
        padded = np.pad(reached, 1)
        grown = np.zeros_like(ones)
        for dr in (0, 1, 2):
            for dc in (0, 1, 2):
                grown |= padded[dr:dr + ones.shape[0], dc:dc + ones.shape[1]]
        grown &= ones
        if (grown == reached).all():
            return bool((reached == ones).all())
        reached = grown


def reference_raster(state, resolution):
    image = np.zeros((resolution, resolution), np.uint8)
    for point in state:
        image[point_to_cell(point, resolution)] = 1
    return image


@given(st.integers(0, 2**32 - 1), st.sampled_from([16, 48, 64]))
def test_raster_matches_per_node_reference(seed, resolution):
    states = make_backend("kinematic").random_states(6, np.random.default_rng(seed))
    images = rasterize(states, resolution)
    assert images.shape == (6, resolution, resolution) and images.dtype == np.uint8
    for state, image in zip(states, images):
        assert np.array_equal(image, reference_raster(state, resolution))


@settings(max_examples=15)
@given(st.integers(0, 2**32 - 1))
def test_thread_rasters_have_no_gaps(seed):
    backend = make_backend("kinematic")
    rng = np.random.default_rng(seed)
    states = backend.random_states(8, rng)
    moved = backend.apply(states, rng.integers(-1, backend.n_nodes, 8), rng.uniform(-1.1, 1.1, (8, 2)))
    for image in rasterize(np.concatenate([states, moved]), 48):
        assert connected_8(image)


def test_connected_8_detects_a_gap():
    image = np.zeros((6, 6), np.uint8)
    image[1, 1] = image[2, 2] = 1
    assert connected_8(image)
    image[4, 4] = 1
    assert not connected_8(image)


def test_raster_keeps_leading_dimensions():
    states = np.zeros((2, 3, 5, 2))
    assert rasterize(states, 10).shape == (2, 3, 10, 10)


@pytest.mark.parametrize("bad", [np.zeros((4, 3)), np.full((2, 4, 2), np.nan)])
def test_raster_rejects_bad_states(bad):
    with pytest.raises(ValueError, match="states"):
        rasterize(bad)


def test_raster_rejects_bad_resolution():
    with pytest.raises(ValueError, match="resolution"):
        rasterize(np.zeros((4, 2)), 0)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31), resolution=st.sampled_from([5, 12, 48]), density=st.floats(0.0, 0.3))
def test_distance_map_matches_brute_force(seed, resolution, density):
    from mjthread.raster import distance_map

    rasters = np.random.default_rng(seed).random((3, resolution, resolution)) < density
    got = distance_map(rasters, chunk=2)
    rows, cols = np.meshgrid(np.arange(resolution), np.arange(resolution), indexing="ij")
    for raster, distances in zip(rasters, got):
        occupied = np.argwhere(raster)
        if len(occupied) == 0:
            assert np.all(distances == np.float32(2 * np.sqrt(2)))
            continue
        d2 = (rows[..., None] - occupied[:, 0]) ** 2 + (cols[..., None] - occupied[:, 1]) ** 2
        np.testing.assert_allclose(distances, np.sqrt(d2.min(-1)) * 2 / resolution, rtol=1e-6, atol=1e-6)
        assert np.all(distances[raster] == 0)
