"""Image files: EXR round trip, sRGB PNG encoding, the comparison sheet."""

import numpy as np
import pytest

import brdffit as bf
from brdffit.render._image import relative_error, to_srgb8


def test_exr_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(0)
    scale = 10.0 ** rng.integers(-30, 30, (17, 23, 3))
    img = (rng.normal(size=(17, 23, 3)) * scale).astype(np.float32)
    img[0, 0] = [0.0, -0.0, np.float32(1e-40)]  # zero, negative zero, a subnormal
    path = bf.write_exr(tmp_path / "x.exr", img)
    back = bf.read_exr(path)
    assert back.dtype == np.float32 and back.shape == img.shape
    assert np.array_equal(back.view(np.uint32), img.view(np.uint32))


def test_exr_grey_image_fills_rgb(tmp_path):
    img = np.linspace(0, 1, 12, dtype=np.float32).reshape(3, 4, 1)
    back = bf.read_exr(bf.write_exr(tmp_path / "g.exr", img))
    assert np.array_equal(back, np.repeat(img, 3, axis=-1))


def test_srgb_encoding_and_exposure():
    # IEC 61966-2-1: 12.92 x below 0.0031308, else 1.055 x^(1/2.4) - 0.055.
    lin = np.array([[[0.0, 0.002, 0.18]], [[0.5, 1.0, 4.0]]])
    want = np.where(lin < 0.0031308, 12.92 * lin, 1.055 * np.clip(lin, 0, 1) ** (1 / 2.4) - 0.055)
    assert np.array_equal(to_srgb8(lin), np.round(np.clip(want, 0, 1) * 255).astype(np.uint8))
    # +1 EV doubles the linear value before encoding.
    assert np.array_equal(to_srgb8(lin, exposure=1.0), to_srgb8(2 * lin))


def test_png_is_written(tmp_path):
    from matplotlib.image import imread

    img = np.zeros((8, 8, 3))
    img[:, 4:] = 1.0
    path = bf.write_png(tmp_path / "x.png", img)
    back = imread(path)
    assert back.shape[:2] == (8, 8)
    assert np.all(back[:, :4, :3] == 0.0) and np.all(back[:, 4:, :3] == 1.0)


def test_relative_error_and_sheet(tmp_path):
    meas = np.zeros((8, 8, 3))
    meas[2:6, 2:6] = 0.5
    fit = meas * 1.1
    rel = relative_error(meas, fit)
    assert np.all(np.isnan(rel[0]))  # background of both images
    np.testing.assert_allclose(rel[2:6, 2:6], 0.1, rtol=1e-12)
    stats = bf.comparison_sheet(tmp_path / "sheet.png", meas, fit)
    assert stats["rel_rms"] == pytest.approx(0.1, rel=1e-12)
    with open(stats["path"], "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="shape"):
        relative_error(meas, fit[:4])
