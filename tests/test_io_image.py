"""Image files: EXR round trip, sRGB PNG, unreadable files as FormatError."""

import numpy as np
import pytest

import brdffit as bf


def test_exr_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(0)
    scale = 10.0 ** rng.integers(-30, 30, (17, 23, 3))
    img = (rng.normal(size=(17, 23, 3)) * scale).astype(np.float32)
    img[0, 0] = [0.0, -0.0, np.float32(1e-40)]  # zero, negative zero, a subnormal
    path = bf.write_exr(img, tmp_path / "x.exr")
    assert path == str(tmp_path / "x.exr")
    back = bf.read_exr(path)
    assert back.dtype == np.float32 and back.shape == img.shape
    assert np.array_equal(back.view(np.uint32), img.view(np.uint32))


def test_exr_grey_image_fills_rgb(tmp_path):
    img = np.linspace(0, 1, 12, dtype=np.float32).reshape(3, 4, 1)
    back = bf.read_exr(bf.write_exr(img, tmp_path / "g.exr"))
    assert np.array_equal(back, np.repeat(img, 3, axis=-1))


def test_png_is_written(tmp_path):
    from matplotlib.image import imread

    img = np.zeros((8, 8, 3))
    img[:, 4:] = 1.0
    path = bf.write_png(img, tmp_path / "x.png")
    back = imread(path)
    assert back.shape[:2] == (8, 8)
    assert np.all(back[:, :4, :3] == 0.0) and np.all(back[:, 4:, :3] == 1.0)
    # -1 EV halves the linear value: 0.5 encodes as sRGB 188/255
    bf.write_png(img, path, exposure=-1.0)
    assert np.all(np.round(imread(path)[:, 4:, :3] * 255) == 188)


def test_writers_take_the_image_first(tmp_path):
    # a path where the image belongs is refused by the shape check, naming the API
    with pytest.raises(ValueError, match=r"`write_exr\(image\)` must have shape"):
        bf.write_exr(str(tmp_path / "x.exr"), np.zeros((2, 2, 3)))


def test_read_exr_of_a_non_exr_file_is_a_format_error(tmp_path):
    p = tmp_path / "junk.exr"
    p.write_bytes(b"not an exr file at all")
    with pytest.raises(bf.FormatError, match=r"junk\.exr: not a readable EXR") as err:
        bf.read_exr(p)
    assert err.value.path == str(p)
    with pytest.raises(FileNotFoundError):
        bf.read_exr(tmp_path / "missing.exr")
