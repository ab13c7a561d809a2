"""Pictures as rasters and drawn lines as threads: mjthread.images."""

import os

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mjthread import make_backend, rasterize, read_image, write_image
from mjthread.files import write_image as write_rgb
from mjthread.geometry import order_free_distance, segment_lengths
from mjthread.images import MAX_SIDE, image_line
from mjthread.shapes import SHAPES, named_shape
from mjthread.render import line_drawing as drawing
from tests.test_specs import write_drawing

BACKEND = make_backend("kinematic")


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31), resolution=st.sampled_from([16, 48, 96]))
def test_a_written_raster_reads_back(tmp_path_factory, seed, resolution):
    raster = rasterize(BACKEND.random_states(1, np.random.default_rng(seed)), resolution)[0]
    path = tmp_path_factory.mktemp("r") / "r.png"
    write_image(path, raster)
    np.testing.assert_array_equal(read_image(path, resolution=resolution), raster)


@pytest.mark.parametrize("size", [30, 48, 333, 1000])
def test_a_picture_of_any_size_is_the_raster_of_its_thread(tmp_path, size):
    state = named_shape("s", 32, BACKEND.spacing, BACKEND.angle_limit, pose=(0.1, -0.2, 40.0))
    path = write_drawing(tmp_path / "s.png", state, size=size, width=max(1.0, size / 48))
    read = read_image(path)
    truth = rasterize(state[None], segments=True)[0]  # the cells the drawn line passes through
    if size < 48:  # a pixel spans more than a cell: the read line is wider, and holds the thread's cells
        assert (read & truth).sum() / truth.sum() > 0.8
    else:
        assert (read & truth).sum() / (read | truth).sum() > 0.7  # IoU


def test_dark_bright_and_auto_sides_and_transparency(tmp_path):
    state = named_shape("arc", 32, BACKEND.spacing, BACKEND.angle_limit, pose=(0.0, 0.0, 0.0))
    dark = read_image(write_drawing(tmp_path / "dark.png", state))
    bright = write_drawing(tmp_path / "bright.png", state, ink=(250, 250, 250), paper=(10, 10, 10))
    np.testing.assert_array_equal(read_image(bright), dark)
    np.testing.assert_array_equal(read_image(bright, thread="bright"), dark)
    with pytest.raises(ValueError, match="the whole image is thread"):  # the background taken for thread
        read_image(bright, thread="dark")
    rgba = np.zeros((480, 480, 4), np.uint8)
    rgba[..., 3] = 255 - drawing(state, 480, 6.0)[..., 0]  # a stroke on a transparent canvas, its colour black
    import mediapy
    mediapy.write_image(tmp_path / "rgba.png", rgba)
    np.testing.assert_array_equal(read_image(tmp_path / "rgba.png"), dark)
    jpeg = tmp_path / "s.jpg"
    write_rgb(jpeg, drawing(state, 480, 6.0))
    assert (read_image(jpeg) != dark).sum() <= 2


@pytest.mark.parametrize("name", SHAPES)
@pytest.mark.parametrize("size, width", [(120, 3.0), (900, 12.0)])
def test_a_drawn_shape_becomes_that_thread(tmp_path, name, size, width):
    state = named_shape(name, 32, BACKEND.spacing, BACKEND.angle_limit, pose=(0.05, 0.1, 20.0))
    line = image_line(write_drawing(tmp_path / "d.png", state, size=size, width=width), 32, BACKEND.spacing)
    np.testing.assert_allclose(segment_lengths(line.state), BACKEND.spacing, rtol=1e-9)
    assert abs(line.length_ratio - 1) < 0.08 and line.fit_error < 0.02
    if name != "loop" or size > 200:  # a small loop touches itself: its ends are a guess
        assert order_free_distance(line.state, state) < 0.06


def test_a_longer_or_shorter_line_is_centred_on_the_drawing(tmp_path):
    half = named_shape("line", 24, BACKEND.spacing, BACKEND.angle_limit, pose=(0.0, 0.0, 0.0))
    line = image_line(write_drawing(tmp_path / "l.png", half), 28, BACKEND.spacing)
    assert line.length_ratio == pytest.approx(23 / 27, abs=0.04)
    assert abs(line.state.mean(axis=0)).max() < 0.02 and np.ptp(line.state[:, 1]) < 0.02


def write_pixels(path, pixels):
    write_rgb(path, np.repeat(np.asarray(pixels, np.uint8)[..., None], 3, axis=2))
    return path


@pytest.mark.parametrize("make, match", [
    (lambda p: write_pixels(p / "e.png", np.full((64, 64), 255)), "no thread"),
    (lambda p: write_pixels(p / "b.png", np.zeros((64, 64))), "no thread"),
    (lambda p: (p / "t.png").write_text("not a picture") and p / "t.png", "not a PNG or JPEG"),
    (lambda p: p / "missing.png", "No such file"),
    (lambda p: (p / "dir.png").mkdir() or p / "dir.png", "not a regular file"),
    (lambda p: os.mkfifo(p / "fifo.png") or p / "fifo.png", "not a regular file"),
    (lambda p: write_pixels(p / "big.png", np.full((8, MAX_SIDE + 1), 255)), "at most 4096"),
])
def test_bad_pictures_name_the_file(tmp_path, make, match):
    path = make(tmp_path)
    with pytest.raises(ValueError, match=match) as info:
        read_image(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_drawing_in_pieces_or_of_the_wrong_length_is_refused(tmp_path):
    left = named_shape("line", 16, BACKEND.spacing, BACKEND.angle_limit, pose=(-0.5, 0.0, 90.0))
    right = named_shape("line", 16, BACKEND.spacing, BACKEND.angle_limit, pose=(0.5, 0.0, 90.0))
    two = drawing(left, 480, 6.0)
    two = np.minimum(two, drawing(right, 480, 6.0))
    write_rgb(tmp_path / "two.png", two)
    with pytest.raises(ValueError, match="2 separate pieces"):
        image_line(tmp_path / "two.png", 32, BACKEND.spacing)
    with pytest.raises(ValueError, match="shorter"):
        image_line(write_drawing(tmp_path / "short.png", left), 32, BACKEND.spacing)
    with pytest.raises(ValueError, match="longer"):
        image_line(write_drawing(tmp_path / "long.png", left), 10, BACKEND.spacing)
    edge = named_shape("line", 18, BACKEND.spacing, BACKEND.angle_limit, pose=(0.63, 0.0, 0.0))  # to x = 0.98
    with pytest.raises(ValueError, match="leaves the field"):
        image_line(write_drawing(tmp_path / "edge.png", edge), 20, BACKEND.spacing)


@pytest.mark.parametrize("raster, match", [(np.zeros((4, 5)), "square"), (np.full((4, 4), 2), "0 and 1")])
def test_write_image_refuses_what_is_not_a_raster(tmp_path, raster, match):
    with pytest.raises(ValueError, match=match):
        write_image(tmp_path / "x.png", raster)
    assert list(tmp_path.iterdir()) == []
