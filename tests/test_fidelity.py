"""brdffit.fidelity and delta_e00 against independent values.

The known answer is Sharma, Wu & Dalal (2005); the rendered cases are checked against
the orthographic sphere computed in numpy (the default scene's documented geometry),
with the exposure, the lit mask and the colour conversion applied by hand.
"""

from __future__ import annotations

import math
import types

import colour
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_allclose, assert_finite

import brdffit as bf

D65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
SIZE = 64
KEY = np.array([1.0, 1.0, 2.0]) / math.sqrt(6.0)
# the grazing light as fidelity_scene's docstring states it: 80 degrees from +z, azimuth 225
_T, _P = math.radians(80.0), math.radians(225.0)
GRAZING = np.array([math.sin(_T) * math.cos(_P), math.sin(_T) * math.sin(_P), math.cos(_T)])
# Rec. 709 / sRGB luminance weights (IEC 61966-2-1), independent of colour-science
Y_WEIGHTS = np.array([0.2126, 0.7152, 0.0722])
KD_A, KD_B = (0.8, 0.4, 0.2), (0.6, 0.45, 0.25)


def _lab_to_linear_srgb(lab):
    """Linear sRGB of a Lab colour: colour-science's Lab_to_XYZ, then the exact inverse of
    its sRGB matrix (its XYZ_to_RGB uses the standard's rounded inverse matrix, which
    moves the round trip by about 1e-4 in ΔE00)."""
    xyz = colour.Lab_to_XYZ(np.asarray(lab, np.float64), D65)
    return np.linalg.solve(colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ, xyz)


def _lab_delta_e(rgb_a, rgb_b):
    """colour-science called directly, as REFERENCE §10 gives the recipe."""
    lab_a = colour.XYZ_to_Lab(colour.RGB_to_XYZ(rgb_a, "sRGB"), D65)
    lab_b = colour.XYZ_to_Lab(colour.RGB_to_XYZ(rgb_b, "sRGB"), D65)
    return colour.delta_E(lab_a, lab_b, method="CIE 2000")


def _sphere(size):
    """Pixel-centre normals of the default scene's unit sphere and ``x^2 + y^2``."""
    k = np.arange(size) + 0.5
    x = np.broadcast_to(-1.1 + k[None, :] * 2.2 / size, (size, size))
    y = np.broadcast_to(1.1 - k[:, None] * 2.2 / size, (size, size))
    r2 = x * x + y * y
    n = np.stack([x, y, np.sqrt(np.maximum(1.0 - r2, 0.0))], axis=-1)
    return n, r2


def _lambert_by_hand(kd_a, kd_b, lights, size, clip=False):
    """Lit mask, exposure and ΔE00 map of two Lambert spheres: the protocol by hand.

    Also the number of pixels a float32 ray caster may classify either way: a cosine
    within 1e-5 of the threshold, or a silhouette pixel within 1e-5 of the rim.
    """
    n, r2 = _sphere(size)
    on = r2 < 1.0
    cosines = [n @ light for light in lights]
    lit = on & (n[..., 2] > 0.02) & np.any([c > 0.02 for c in cosines], axis=0)
    irradiance = sum(np.pi * np.maximum(c, 0.0) for c in cosines) * on  # E = pi per light
    img_a = np.asarray(kd_a) / np.pi * irradiance[..., None]  # radiance kd/pi E max(0, n.l)
    img_b = np.asarray(kd_b) / np.pi * irradiance[..., None]
    k = 0.8 / np.percentile(img_a[lit] @ Y_WEIGHTS, 99)
    a, b = img_a * k, img_b * k
    if clip:
        a, b = np.clip(a, 0, 1), np.clip(b, 0, 1)
    de = np.full((size, size), np.nan)
    de[lit] = _lab_delta_e(a[lit], b[lit])
    edge = on & (
        (np.abs(n[..., 2] - 0.02) < 1e-5)
        | np.any([np.abs(c - 0.02) < 1e-5 for c in cosines], axis=0)
        | (np.abs(1.0 - r2) < 1e-5)
    )
    return lit, k, de, int(edge.sum())


def test_delta_e00_sharma_known_answer():
    # Sharma, Wu & Dalal (2005) pair 1, fed as the linear sRGB that maps to those Lab values
    rgb_a = _lab_to_linear_srgb([50.0, 2.6772, -79.7751])
    rgb_b = _lab_to_linear_srgb([50.0, 0.0, -82.7485])
    de = bf.delta_e00(rgb_a, rgb_b)
    assert np.shape(de) == ()
    assert_allclose(de, 2.0425, atol=5e-5)  # the published value has four decimals


def test_delta_e00_agrees_with_colour_science_on_small_images():
    rng = np.random.default_rng(7)
    a = rng.uniform(0.0, 1.2, (3, 4, 3))  # some values above white, as unclipped renders have
    b = a * rng.uniform(0.7, 1.3, (3, 4, 3))
    de = bf.delta_e00(a, b)
    assert de.shape == (3, 4)
    assert np.all(de > 0)
    assert_allclose(de, _lab_delta_e(a, b), rtol=1e-12)


def test_delta_e00_bad_shapes():
    with pytest.raises(ValueError, match="rgb_a"):
        bf.delta_e00(np.zeros((4, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="differ in shape"):
        bf.delta_e00(np.zeros((4, 3)), np.zeros((5, 3)))


def test_fidelity_of_a_model_against_itself_is_zero():
    ct = bf.CookTorrance(kd=(0.3, 0.2, 0.1), ks=0.5, m=0.2, eta=1.5)
    fit_result = types.SimpleNamespace(model=ct)  # duck-typed FitResult: not callable, .model
    fid = bf.fidelity(ct, fit_result, size=SIZE)
    assert (fid.delta_e_mean, fid.delta_e_p95, fid.delta_e_max) == (0.0, 0.0, 0.0)
    lit = np.isfinite(fid.delta_e)
    assert fid.n_lit == lit.sum() > 0
    assert np.all(fid.delta_e[lit] == 0.0)
    assert_finite(fid.measured_image, fid.fit_image, fid.exposure)
    assert "mean 0" in fid.summary() and "no clipping" in fid.summary()


@pytest.mark.parametrize(
    "scene, lights, clip",
    [
        (bf.default_scene(), [KEY], False),
        (bf.default_scene(), [KEY], True),
        (None, [KEY, GRAZING], False),  # the default: the key light plus the grazing one
    ],
    ids=["key-light", "key-light-clipped", "default-two-lights"],
)
def test_lambert_pair_against_numpy(scene, lights, clip):
    fid = bf.fidelity(bf.Lambert(KD_A), bf.Lambert(KD_B), scene, size=SIZE, clip=clip)
    lit, k, de, n_edge = _lambert_by_hand(KD_A, KD_B, lights, SIZE, clip)

    # the lit-pixel count; only pixels at a float32 rounding from a threshold may differ
    assert abs(fid.n_lit - lit.sum()) <= n_edge
    assert_allclose(fid.exposure, k, rtol=1e-5)  # float32 renders: ~1e-7 rounding per pixel
    # Float32 ray casting from the eye at z = 10 cancels |oc|^2 ~ 100 in the ray-sphere
    # discriminant, so dark pixels near the rim carry relative radiance errors up to ~1e-3
    # and single-pixel ΔE00 errors up to ~2e-3; averaged, the mean and p95 move < 1e-4.
    # Each pixel the masks may disagree on (n_edge) moves them by at most max ΔE / n_lit.
    tol = 1e-4 + n_edge * np.nanmax(de) / lit.sum()
    assert_allclose(fid.delta_e_mean, np.nanmean(de), rtol=0, atol=tol)
    assert_allclose(fid.delta_e_p95, np.nanpercentile(de, 95), rtol=0, atol=tol)
    assert_allclose(fid.delta_e_max, np.nanmax(de), rtol=0, atol=2e-3 + tol)
    assert fid.delta_e_mean > 1.0  # a visible difference, so the comparison means something
    if clip:
        assert fid.clipped and "clipped" in fid.summary()
        assert fid.measured_image.max() == 1.0  # the red channel was above white
        assert fid.measured_image.min() >= 0.0 and fid.fit_image.max() <= 1.0


def test_delta_e_map_against_numpy_in_float64():
    # float64 renders: the ray caster's geometry equals numpy's to round-off, so the masks
    # agree exactly and the per-pixel map to round-off (in the default two-light scene)
    fid = bf.fidelity(bf.Lambert(KD_A), bf.Lambert(KD_B), size=SIZE, dtype=np.float64)
    lit, k, de, _ = _lambert_by_hand(KD_A, KD_B, [KEY, GRAZING], SIZE)
    assert fid.n_lit == lit.sum()
    assert np.array_equal(np.isfinite(fid.delta_e), lit)
    assert_allclose(fid.exposure, k, rtol=1e-12)
    assert_allclose(fid.delta_e[lit], de[lit], rtol=1e-9)
    assert fid.measured_image.shape == fid.fit_image.shape == (SIZE, SIZE, 3)


def test_callable_grey_source_against_a_lambert_model():
    # a plain callable f(wi, wo) with one channel (broadcast to grey) against the model
    def grey_lambert(wi, wo):
        return jnp.full(jnp.shape(wi)[:-1] + (1,), 0.5 / np.pi, jnp.result_type(wi))

    fid = bf.fidelity(grey_lambert, bf.Lambert(0.5), size=SIZE)
    assert_finite(fid.delta_e_mean, fid.delta_e_max)
    assert fid.delta_e_max < 1e-3  # float32 rounding only
    assert fid.measured_image.shape == (SIZE, SIZE, 3)
    img = fid.measured_image[np.isfinite(fid.delta_e)]
    assert_allclose(img[:, 0], img[:, 2], rtol=0, atol=0)  # grey: the channel repeated


def test_merl_table_source_is_close_but_not_equal():
    # the table is piecewise constant on the MERL grid, so it differs a little from the
    # smooth model it tabulates, most at the highlight
    ct = bf.CookTorrance(kd=(0.3, 0.2, 0.1), ks=0.4, m=0.3, eta=1.5)
    table = bf.MerlTable.from_model(ct)
    fid = bf.fidelity(table, ct, size=SIZE)
    assert_finite(fid.delta_e_mean, fid.delta_e_p95, fid.delta_e_max)
    assert 0.0 < fid.delta_e_mean < 0.1  # far below the just-noticeable difference (1)...
    assert fid.delta_e_p95 < 1.0  # ...in 95 % of the pixels
    assert fid.delta_e_max > 0.1  # but not 0: some highlight pixels fall between cells


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"measured": 3.0}, r"fidelity\(measured\)"),
        ({"fit": "a model"}, r"fidelity\(fit\)"),
        ({"size": 0}, r"fidelity\(size\)"),
        ({"size": -4}, r"fidelity\(size\)"),
        ({"size": 2.5}, r"fidelity\(size\)"),
        ({"scene": "default"}, r"fidelity\(scene\)"),
        ({"measured": bf.Lambert(0.0)}, r"fidelity\(measured\).*black"),
    ],
    ids=["measured", "fit", "size-0", "size-negative", "size-float", "scene", "black"],
)
def test_bad_input_names_the_argument(kwargs, words):
    args = {"measured": bf.Lambert(0.5), "fit": bf.Lambert(0.4), "size": 8} | kwargs
    with pytest.raises(ValueError, match=words):
        bf.fidelity(**args)
