import numpy as np
import pytest

from mjthread import make_backend, rasterize
from mjthread.backends.mujoco_camera import rendering_problem
from mjthread.geometry import point_to_cell
from mjthread.shapes import random_walks

PROBLEM = rendering_problem()
pytestmark = pytest.mark.skipif(
    PROBLEM is not None,
    reason=f"{PROBLEM}: install EGL (Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri) and set MUJOCO_GL=egl",
)


@pytest.fixture(scope="module")
def backend():
    backend = make_backend("mujoco")  # the default 32-node thread, camera observations
    yield backend
    backend.close()


def walks(count, n, seed):
    return random_walks(count, n, 2.0 / 48, np.radians(30), np.random.default_rng(seed))


def iou(a, b):
    a, b = a.astype(bool), b.astype(bool)
    return (a & b).sum(axis=(-2, -1)) / (a | b).sum(axis=(-2, -1))


def test_camera_mask_agrees_with_the_direct_raster(backend):
    states = walks(24, 32, 0)
    masks = backend.observe(states)
    raster = rasterize(states)
    assert masks.shape == raster.shape == (24, 48, 48) and masks.dtype == np.uint8
    assert iou(masks, raster).mean() >= 0.9
    assert (raster <= masks).all()  # no vertex ever vanishes


def test_small_threads_and_other_resolutions_agree_too():
    backend = make_backend("mujoco", n_nodes=10)
    states = walks(12, 10, 1)
    for resolution in (48, 24):
        assert iou(backend.observe(states, resolution), rasterize(states, resolution)).mean() >= 0.9
    backend.close()


def test_image_orientation_follows_the_grid_convention(backend):
    top_left = np.stack([-0.99 + np.arange(32) * backend.spacing, np.full(32, 0.99)], axis=1)
    rows, cols = np.nonzero(backend.observe(top_left[None])[0])
    assert rows.max() <= 1 and cols.min() == 0 and cols.max() <= 32  # row 0 is y = +1, column 0 is x = -1
    expected = set(zip(*(c.tolist() for c in point_to_cell(top_left))))
    assert expected <= set(zip(rows.tolist(), cols.tolist()))


def test_continuous_thread_view_covers_every_raster_cell():
    backend = make_backend("mujoco", camera="thread", render_scale=4)
    states = walks(8, 32, 2)
    masks, raster = backend.observe(states), rasterize(states)
    assert (raster <= masks).all()
    assert (masks.sum(axis=(1, 2)) >= raster.sum(axis=(1, 2))).all()
    backend.close()


def test_raster_observation_is_the_direct_raster():
    backend = make_backend("mujoco", n_nodes=10, observation="raster")
    states = walks(4, 10, 3)
    assert np.array_equal(backend.observe(states), rasterize(states))


def test_rgb_frames_show_the_thread_and_the_gripper(backend):
    states = walks(2, 32, 4)
    images = backend.render(states, size=96)
    assert images.shape == (2, 96, 96, 3) and images.dtype == np.uint8
    rows, cols = point_to_cell(states[0], 96)
    background = np.median(images[0].reshape(-1, 3), axis=0)
    assert (np.abs(images[0][rows, cols].astype(int) - background).sum(axis=-1) > 100).mean() > 0.8
    grip = np.array([[0.5, -0.5, 0.1], [0.5, -0.5, 0.1]])
    with_gripper = backend.render(states, size=96, gripper=grip)
    r, c = point_to_cell(grip[0, :2], 96)
    assert np.abs(with_gripper[0, r, c].astype(int) - images[0, r, c]).sum() > 60


def test_bad_render_arguments_are_rejected(backend):
    states = walks(1, 32, 5)
    with pytest.raises(ValueError, match="size"):
        backend.render(states, size=0)
    with pytest.raises(ValueError, match="gripper"):
        backend.render(states, gripper=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="resolution"):
        backend.observe(states, resolution=0)
