"""The exact (ray-cast) mode against closed forms of the default scene, written here in numpy.

The reference never calls brdffit: the sphere normal is ``n = (x, y, sqrt(1 - x^2 - y^2))``
at the pixel centres of REFERENCE-style formulas, ``wo = (0, 0, 1)``,
``l = (1, 1, 2)/sqrt(6)``, ``L = f * pi * max(0, n.l)`` and the BRDFs of REFERENCE §2.
"""

import numpy as np
import pytest
from helpers import assert_allclose

import brdffit as bf

SIZE = 40
L = np.array([1.0, 1.0, 2.0]) / np.sqrt(6.0)
WO = np.array([0.0, 0.0, 1.0])


def _scene_geometry(size):
    """Pixel-centre normals of the default scene and the hit mask, in float64."""
    c = -1.1 + (np.arange(size) + 0.5) * 2.2 / size
    x, y = np.meshgrid(c, -c)  # row 0 at the top (y = +1.1)
    r2 = x * x + y * y
    hit = r2 <= 1.0
    z = np.sqrt(np.where(hit, 1.0 - r2, 0.0))
    return np.stack([x, y, z], -1), hit


def _cosines(n):
    h = (L + WO) / np.linalg.norm(L + WO)
    return n @ L, n @ WO, n @ h, float(WO @ h)


def _lambert(kd, n):
    ni, no, _, _ = _cosines(n)
    return np.where(((ni > 0) & (no > 0))[..., None], np.asarray(kd) / np.pi, 0.0)


def _phong(kd, ks, shin, n):
    ni, no, _, _ = _cosines(n)
    r = 2.0 * ni[..., None] * n - L  # mirror of the light about n
    rv = np.maximum(r @ WO, 0.0)
    f = np.asarray(kd) / np.pi + np.asarray(ks) * ((shin + 2) / (2 * np.pi) * rv**shin)[..., None]
    return np.where(((ni > 0) & (no > 0))[..., None], f, 0.0)


def _cook_torrance(kd, ks, m, eta, n):
    ni, no, nh, c = _cosines(n)
    ok = (ni > 0) & (no > 0)
    nh_s = np.where(ok, nh, 1.0)
    tan2 = (1.0 - nh_s**2) / nh_s**2
    d = np.exp(-tan2 / m**2) / (np.pi * m**2 * nh_s**4)  # Beckmann
    g = np.minimum(1.0, np.minimum(2 * nh * no / c, 2 * nh * ni / c))  # V-cavity
    eta = np.asarray(eta, np.float64)
    gg = np.sqrt(eta**2 + c**2 - 1.0)  # REFERENCE §2 (with the corrected - 1)
    fr = 0.5 * (gg - c) ** 2 / (gg + c) ** 2 * (1 + ((c * (gg + c) - 1) / (c * (gg - c) + 1)) ** 2)
    spec = (d * g / (4 * np.where(ok, ni, 1.0) * np.where(ok, no, 1.0)))[..., None]
    f = np.asarray(kd) / np.pi + np.asarray(ks) * fr * spec
    return np.where(ok[..., None], f, 0.0)


def _radiance(f, n, hit):
    ni = np.maximum(n @ L, 0.0)
    return np.where(hit[..., None], f * np.pi * ni[..., None], 0.0)


CASES = {
    "lambert": (bf.Lambert(kd=[0.9, 0.5, 0.2]), lambda n: _lambert([0.9, 0.5, 0.2], n)),
    "phong": (
        bf.Phong(kd=[0.3, 0.2, 0.1], ks=0.6, shininess=40.0),
        lambda n: _phong([0.3, 0.2, 0.1], 0.6, 40.0, n),
    ),
    "cook-torrance": (
        bf.CookTorrance(kd=[0.1, 0.2, 0.3], ks=0.8, m=0.2, eta=[1.5, 1.7, 2.0]),
        lambda n: _cook_torrance([0.1, 0.2, 0.3], 0.8, 0.2, [1.5, 1.7, 2.0], n),
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_exact_matches_closed_form(name):
    model, reference = CASES[name]
    n, hit = _scene_geometry(SIZE)
    want = _radiance(reference(n), n, hit)
    got = np.asarray(bf.exact(model, size=SIZE))
    assert got.shape == (SIZE, SIZE, 3)
    assert np.count_nonzero(want[..., 0]) > 100  # the test sees a lit sphere
    # 1e-5 relative is the bound; atol only covers pixels where both are exactly 0.
    assert_allclose(got, want, rtol=1e-5, atol=1e-12)


def test_exact_white_lambert_is_n_dot_l():
    n, hit = _scene_geometry(SIZE)
    got = np.asarray(bf.exact(bf.Lambert(1.0), size=SIZE))[..., 0]
    assert_allclose(got, np.where(hit, np.maximum(n @ L, 0.0), 0.0), rtol=1e-12, atol=1e-14)
    # Row 0 is the top of the image (y = +1.1): the light from +y lights the upper half.
    assert got[: SIZE // 2].sum() > got[SIZE // 2 :].sum()
