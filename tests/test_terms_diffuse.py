"""Oren-Nayar and Ashikhmin-Shirley lobes (REFERENCE §7.1, §7.2).

Expected values: an independent numpy transcription of the 1994 formula written
the obvious way (acos for the polar angles, atan2 for the azimuths), closed forms,
and Gauss-Legendre quadrature over the hemisphere, split at every kink of the
integrand (``theta_o = theta_i`` for the max/min, ``phi = +-90 degrees`` for the
sign of ``cos(phi_i - phi_o)``).
"""

from __future__ import annotations

import functools
import math

import jax
import numpy as np
import pytest
from helpers import assert_allclose
from hypothesis import given, settings, strategies as st

from brdffit import _terms as T


@functools.cache
def _leggauss(n: int):
    """Gauss-Legendre nodes and weights on [-1, 1], cached (an eigenvalue problem each)."""
    return np.polynomial.legendre.leggauss(n)


oren_nayar = jax.jit(T.oren_nayar, static_argnames="form")
as_specular = jax.jit(T.ashikhmin_shirley_specular)
as_diffuse = jax.jit(T.ashikhmin_shirley_diffuse)


def _dirs(theta, phi):
    theta, phi = np.asarray(theta, float), np.asarray(phi, float)
    st_ = np.sin(theta)
    return np.stack([st_ * np.cos(phi), st_ * np.sin(phi), np.cos(theta)], -1)


def _gauss(lo, hi, n):
    x, w = _leggauss(n)
    return lo + (hi - lo) * (x + 1) / 2, w * (hi - lo) / 2


def _albedo(f, wi, theta_splits=(), n=48):
    """``int f(wi, wo) cos(theta_o) dw_o`` by Gauss-Legendre on pieces of (theta_o, phi_o).

    ``wi`` lies in the xz-plane (phi_i = 0); ``f(wi, wo)`` takes ``(..., 3)`` arrays.
    """
    edges = [0.0, *sorted(theta_splits), math.pi / 2]
    total = 0.0
    for t0, t1 in zip(edges[:-1], edges[1:], strict=True):
        th, wth = _gauss(t0, t1, n)
        for p0 in (0.0, 0.5, 1.0, 1.5):
            ph, wph = _gauss(p0 * math.pi, (p0 + 0.5) * math.pi, n)
            tt, pp = np.meshgrid(th, ph, indexing="ij")
            wo = _dirs(tt, pp)
            total += np.sum(np.asarray(f(wi, wo)) * np.cos(tt) * np.sin(tt) * np.outer(wth, wph))
    return total


# ---------------------------------------------------------------- Oren-Nayar


def _on_obvious(wi, wo, rho, sigma):
    """REFERENCE §7.1 transcribed with angles (acos, atan2): the independent reference."""
    ti, to = np.arccos(wi[..., 2]), np.arccos(wo[..., 2])
    cp = np.cos(np.arctan2(wi[..., 1], wi[..., 0]) - np.arctan2(wo[..., 1], wo[..., 0]))
    a, b = np.maximum(ti, to), np.minimum(ti, to)
    s2 = sigma * sigma
    c1 = 1 - 0.5 * s2 / (s2 + 0.33)
    c2 = np.where(
        cp >= 0,
        0.45 * s2 / (s2 + 0.09) * np.sin(a),
        0.45 * s2 / (s2 + 0.09) * (np.sin(a) - (2 * b / np.pi) ** 3),
    )
    c3 = 0.125 * s2 / (s2 + 0.09) * (4 * a * b / np.pi**2) ** 2
    direct = rho / np.pi * (c1 + cp * c2 * np.tan(b) + (1 - np.abs(cp)) * c3 * np.tan((a + b) / 2))
    inter = 0.17 * rho**2 / np.pi * s2 / (s2 + 0.13) * (1 - cp * (2 * b / np.pi) ** 2)
    return direct + inter


def _on(wi, wo, rho, sigma, form="full"):
    return oren_nayar(wi[..., 2], wo[..., 2], np.sum(wi * wo, -1), rho, sigma, form=form)


def _random_pairs(seed, size, max_theta=1.5):
    rng = np.random.default_rng(seed)
    wi = _dirs(rng.uniform(1e-3, max_theta, size), rng.uniform(-np.pi, np.pi, size))
    wo = _dirs(rng.uniform(1e-3, max_theta, size), rng.uniform(-np.pi, np.pi, size))
    return wi, wo


@pytest.mark.parametrize("sigma", [0.1, 0.35, 1.0, math.pi / 2])
def test_oren_nayar_full_against_the_obvious_formula(sigma):
    wi, wo = _random_pairs(1, 400)
    rho = np.linspace(0.05, 1.0, 400)
    # 1e-9: acos loses digits for the near-normal directions of the reference side
    assert_allclose(_on(wi, wo, rho, sigma), _on_obvious(wi, wo, rho, sigma), rtol=1e-9)


def test_oren_nayar_qualitative_against_the_angle_form():
    # f = rho/pi (A + B max(0, cp) sin a tan b), written with angles
    wi, wo = _random_pairs(2, 300)
    sigma, rho = 0.4, 0.8
    ti, to = np.arccos(wi[..., 2]), np.arccos(wo[..., 2])
    cp = np.cos(np.arctan2(wi[..., 1], wi[..., 0]) - np.arctan2(wo[..., 1], wo[..., 0]))
    a, b = np.maximum(ti, to), np.minimum(ti, to)
    s2 = sigma**2
    big_a, big_b = 1 - 0.5 * s2 / (s2 + 0.33), 0.45 * s2 / (s2 + 0.09)
    expected = rho / np.pi * (big_a + big_b * np.maximum(0, cp) * np.sin(a) * np.tan(b))
    assert_allclose(_on(wi, wo, rho, sigma, "qualitative"), expected, rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("form", ["full", "qualitative"])
def test_oren_nayar_sigma_zero_is_lambert_exactly(form):
    wi, wo = _random_pairs(3, 200, max_theta=1.5707)
    wi[0] = wo[1] = [0.0, 0.0, 1.0]  # the normal, where cp is undefined
    for dtype in (np.float32, np.float64):
        rho = np.linspace(0.0, 1.0, 200).astype(dtype)
        f = _on(wi.astype(dtype), wo.astype(dtype), rho, dtype(0.0), form)
        assert f.dtype == dtype
        np.testing.assert_array_equal(np.asarray(f), rho * dtype(1.0 / math.pi))


@pytest.mark.parametrize("form", ["full", "qualitative"])
def test_oren_nayar_sigma_gradient_at_zero_is_finite(form):
    wi, wo = _random_pairs(4, 50)
    wi[0] = [0.0, 0.0, 1.0]

    def f(sigma):
        return _on(wi, wo, 0.6, sigma, form).sum()

    g0 = jax.grad(f)(0.0)
    assert_allclose(g0, 0.0)  # every sigma enters as sigma^2
    # and a small sigma already changes f (the test is not of a constant)
    assert np.isfinite(float(jax.grad(f)(1e-3))) and abs(float(jax.grad(f)(1e-3))) > 0


@settings(max_examples=100, deadline=None)
@given(
    st.floats(0.0, 1.5707),
    st.floats(-math.pi, math.pi),
    st.floats(0.0, 1.5707),
    st.floats(-math.pi, math.pi),
    st.floats(0.0, 1.57),
    st.sampled_from(["full", "qualitative"]),
)
def test_oren_nayar_reciprocal_and_positive(ti, pi_, to, po, sigma, form):
    wi, wo = _dirs(ti, pi_), _dirs(to, po)
    f1, f2 = _on(wi, wo, 0.9, sigma, form), _on(wo, wi, 0.9, sigma, form)
    assert_allclose(f1, f2, rtol=1e-12)
    assert float(f1) >= 0


def test_oren_nayar_at_the_normal_uses_cp_zero():
    # wi at the normal: b = 0 removes every cp term; only C1 and the interreflection remain
    sigma, rho = 0.5, 0.7
    s2 = sigma**2
    wo = _dirs(np.array([0.3, 1.0, 1.4]), np.array([0.2, 2.0, -1.0]))
    wi = np.broadcast_to([0.0, 0.0, 1.0], wo.shape)
    expected = rho / np.pi * (1 - 0.5 * s2 / (s2 + 0.33)) + 0.17 * rho**2 / np.pi * s2 / (s2 + 0.13)
    assert_allclose(_on(wi, wo, rho, sigma), np.full(3, expected), rtol=1e-13)


def test_oren_nayar_qualitative_albedo_at_normal_incidence_is_rho_a():
    sigma, rho = 0.5, 0.8
    s2 = sigma**2
    wi = np.array([0.0, 0.0, 1.0])
    albedo = _albedo(
        lambda a, b: _on(np.broadcast_to(a, b.shape), b, rho, sigma, "qualitative"), wi
    )
    assert_allclose(albedo, rho * (1 - 0.5 * s2 / (s2 + 0.33)), rtol=1e-12)
    assert_allclose(albedo, 0.78 * rho, rtol=0.01)  # REFERENCE: 0.78 rho at sigma = 0.5


def test_oren_nayar_full_albedo_exceeds_one_at_80_degrees():
    # REFERENCE §7.1 (ours): rho = 1, sigma = 0.3 reaches 1.016 at 80 degrees
    ti = math.radians(80.0)
    wi = _dirs(ti, 0.0)
    albedo = _albedo(lambda a, b: _on(np.broadcast_to(a, b.shape), b, 1.0, 0.3), wi, (ti,))
    assert_allclose(albedo, 1.0158, rtol=1e-4)


def test_oren_nayar_rejects_an_unknown_form():
    with pytest.raises(ValueError, match=r"oren_nayar\(form=\.\.\.\).*'qualitive'"):
        T.oren_nayar(0.5, 0.5, 0.3, 0.5, 0.2, form="qualitive")


def test_oren_nayar_below_horizon_and_both_grazing():
    f = oren_nayar(np.array([-0.1, 0.5, 0.0, 1e-30]), np.array([0.5, -0.2, 0.5, 1e-30]),
                   np.array([0.0, 0.0, 0.0, -1.0]), 0.5, 0.3)  # fmt: skip
    assert_allclose(f, np.zeros(4))


# ---------------------------------------------------------------- Ashikhmin-Shirley


def _as_cosines(wi, wo):
    h = wi + wo
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    return h[..., 2], np.sum(wo * h, -1), wi[..., 2], wo[..., 2]


def test_as_specular_golden():
    # wi at 30 degrees, wo at 50 degrees on opposite sides: h at 10 degrees, wo.h = cos 40
    ch, cd, ci, co = (math.cos(math.radians(d)) for d in (10.0, 40.0, 30.0, 50.0))
    n, rs = 20.0, 0.3
    fresnel = rs + (1 - rs) * (1 - cd) ** 5
    expected = (n + 1) / (8 * math.pi) * ch**n * fresnel / (cd * max(ci, co))
    assert_allclose(as_specular(ch, cd, ci, co, n, rs), expected, rtol=1e-13)
    wi, wo = _dirs(math.radians(30.0), math.pi), _dirs(math.radians(50.0), 0.0)
    assert_allclose(_as_cosines(wi, wo), (ch, cd, ci, co), rtol=1e-13)


def test_as_diffuse_golden():
    ci, co, rd, rs = 0.3, 0.8, 0.6, 0.2
    expected = (
        28 * rd / (23 * math.pi) * (1 - rs) * (1 - (1 - ci / 2) ** 5) * (1 - (1 - co / 2) ** 5)
    )
    assert_allclose(as_diffuse(ci, co, rd, rs), expected, rtol=1e-14)
    assert_allclose(as_diffuse(np.array([-0.1, 0.5]), np.array([0.5, 0.0]), rd, rs), [0.0, 0.0])


@pytest.mark.parametrize("theta_i_deg", [0.0, 45.0, 80.0])
def test_as_diffuse_albedo_by_quadrature(theta_i_deg):
    # int (28/(23 pi))(1 - (1 - c/2)^5) c dw = 1, so the albedo is Rd (1-Rs)(1-(1-ci/2)^5)
    rd, rs = 0.8, 0.3
    wi = _dirs(math.radians(theta_i_deg), 0.0)

    def f(a, b):
        return as_diffuse(a[..., 2], b[..., 2], rd, rs)

    ci = math.cos(math.radians(theta_i_deg))
    assert_allclose(_albedo(f, wi), rd * (1 - rs) * (1 - (1 - ci / 2) ** 5), rtol=1e-12)


@pytest.mark.parametrize("n, expected", [(10.0, 0.6957), (100.0, 0.9612)])
def test_as_specular_albedo_at_normal_incidence(n, expected):
    # REFERENCE §7.2 (ours): 0.70 at n = 10 and 0.96 at n = 100 with Rs = 1. At wi = z
    # the integrand depends on theta_o only: h at theta_o / 2, wo.h = cos(theta_o / 2).
    x, w = _leggauss(400)
    theta = (x + 1) * math.pi / 4
    half = np.cos(theta / 2)
    f = np.asarray(as_specular(half, half, 1.0, np.cos(theta), n, 1.0))
    albedo = 2 * math.pi * np.sum(f * np.cos(theta) * np.sin(theta) * w * math.pi / 4)
    assert_allclose(albedo, expected, rtol=1e-4)
    # the same by the 2-D rule over (theta_o, phi_o), from direction vectors
    wi = np.array([0.0, 0.0, 1.0])

    def spec(a, b):
        return as_specular(*_as_cosines(np.broadcast_to(a, b.shape), b), n, 1.0)

    assert_allclose(_albedo(spec, wi, n=64), albedo, rtol=1e-6)


@settings(max_examples=100, deadline=None)
@given(
    st.floats(0.0, 1.5707),
    st.floats(-math.pi, math.pi),
    st.floats(0.0, 1.5707),
    st.floats(-math.pi, math.pi),
    st.floats(1.0, 1e4),
)
def test_as_reciprocal_and_positive(ti, pi_, to, po, n):
    wi, wo = _dirs(ti, pi_), _dirs(to, po)
    s1 = as_specular(*_as_cosines(wi, wo), n, 0.05)
    s2 = as_specular(*_as_cosines(wo, wi), n, 0.05)
    assert_allclose(s1, s2, rtol=1e-12)
    d1, d2 = as_diffuse(wi[2], wo[2], 0.5, 0.05), as_diffuse(wo[2], wi[2], 0.5, 0.05)
    assert_allclose(d1, d2, rtol=1e-14)
    assert float(s1) >= 0 and float(d1) >= 0
