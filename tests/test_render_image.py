"""The sRGB encoding, the relative-error map and the comparison sheet."""

import numpy as np
import pytest

import brdffit as bf
from brdffit.render import comparison_figure, relative_error, to_srgb8


def test_srgb_encoding_and_exposure():
    # IEC 61966-2-1: 12.92 x below 0.0031308, else 1.055 x^(1/2.4) - 0.055.
    lin = np.array([[[0.0, 0.002, 0.18]], [[0.5, 1.0, 4.0]]])
    want = np.where(lin < 0.0031308, 12.92 * lin, 1.055 * np.clip(lin, 0, 1) ** (1 / 2.4) - 0.055)
    assert np.array_equal(to_srgb8(lin), np.round(np.clip(want, 0, 1) * 255).astype(np.uint8))
    # +1 EV doubles the linear value before encoding.
    assert np.array_equal(to_srgb8(lin, exposure=1.0), to_srgb8(2 * lin))


def test_relative_error_and_sheet(tmp_path):
    meas = np.zeros((8, 8, 3))
    meas[2:6, 2:6] = 0.5
    fit = meas * 1.1
    rel = relative_error(meas, fit)
    assert np.all(np.isnan(rel[0]))  # background of both images
    np.testing.assert_allclose(rel[2:6, 2:6], 0.1, rtol=1e-12)
    stats = bf.comparison_sheet(meas, fit, tmp_path / "sheet.png")
    assert stats["path"] == str(tmp_path / "sheet.png")
    assert stats["rel_rms"] == pytest.approx(0.1, rel=1e-12)
    with open(stats["path"], "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="shape"):
        relative_error(meas, fit[:4])


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


@pytest.mark.parametrize(
    "titles",
    [
        ("measured", "fitted"),
        # brdffit compare's titles for long file names; these overlapped before (issue 14)
        (
            "measured: gold-metallic-paint-measured-in-2003.binary",
            "fit: gold-metallic-paint-cook-torrance-beckmann-fit.json",
        ),
        ("measured:" + "x" * 120, "fit:" + "y" * 120),  # one long word each
    ],
)
def test_sheet_titles_do_not_overlap_regression(titles):
    img = np.full((32, 32, 3), 0.25)
    fig = comparison_figure(img, img * 1.2, titles=titles, suptitle="a suptitle")
    fig.canvas.draw()  # Agg
    renderer = fig.canvas.get_renderer()
    axes = [ax for ax in fig.axes if ax.get_title()]
    assert len(axes) == 3
    boxes = [ax.title.get_window_extent(renderer) for ax in axes]
    boxes.append(fig._suptitle.get_window_extent(renderer))
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not _overlap(boxes[i], boxes[j]), (i, j, boxes[i], boxes[j])
    for ax, box in zip(axes, boxes, strict=False):
        assert box.width <= ax.get_window_extent(renderer).width + 1e-9
    # every character of each title is still there, only split into lines
    for ax, want in zip(axes[:2], titles, strict=True):
        assert ax.get_title().replace("\n", "").replace(" ", "") == want.replace(" ", "")
