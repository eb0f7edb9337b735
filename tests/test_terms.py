"""Golden values and normalisation of the Cook-Torrance terms (REFERENCE §2).

Every expected value is computed here by hand from REFERENCE's formulas with
``math`` scalars, or from an independent formula (Snell's law plus the s/p
Fresnel amplitudes), never from brdffit itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import assert_allclose

import brdffit as bf

# ---------------------------------------------------------------- D: Beckmann


@pytest.mark.parametrize("theta_deg, m", [(0.0, 0.3), (30.0, 0.3), (20.0, 0.05), (60.0, 1.0)])
def test_beckmann_golden(theta_deg, m):
    c = math.cos(math.radians(theta_deg))
    tan2 = math.tan(math.radians(theta_deg)) ** 2
    expected = math.exp(-tan2 / m**2) / (math.pi * m**2 * c**4)
    assert_allclose(bf.beckmann_d(c, m), expected, rtol=1e-12)


def test_beckmann_below_horizon_is_zero():
    assert_allclose(bf.beckmann_d(np.array([0.0, -0.5]), 0.3), [0.0, 0.0])


def test_beckmann_broadcasts_cosines_with_params():
    c = np.array([[1.0], [0.8]])  # (2, 1)
    m = np.array([[0.1, 0.2, 0.5]])  # (1, 3): equal ranks, as strict rank promotion requires
    d = bf.beckmann_d(c, m)
    assert d.shape == (2, 3)
    assert_allclose(d[0], 1.0 / (math.pi * m[0] ** 2), rtol=1e-12)  # tan = 0 at normal


# ---------------------------------------------------------------- D: Phong


@pytest.mark.parametrize("theta_deg, n", [(0.0, 10.0), (25.0, 10.0), (10.0, 200.0), (70.0, 0.5)])
def test_phong_d_golden(theta_deg, n):
    c = math.cos(math.radians(theta_deg))
    expected = (n + 2) / (2 * math.pi) * c**n
    assert_allclose(bf.phong_d(c, n), expected, rtol=1e-12)


def test_phong_d_below_horizon_is_zero():
    assert_allclose(bf.phong_d(np.array([0.0, -0.3]), 5.0), [0.0, 0.0])


# ---------------------------------------------------------------- normalisation


def _tan_quadrature(m: float, n_points: int = 4001):
    """Nodes theta(t) and weights for int_0^{pi/2} g(theta) dtheta with t = tan(theta).

    ``dtheta = dt / (1 + t^2)``; the grid in t spans ``[0, 30 m]`` (beyond it the
    Beckmann integrand is below exp(-900)) and is uniform, so it resolves the
    lobe equally well for m = 0.01 and m = 1. Simpson weights.
    """
    t = np.linspace(0.0, 30.0 * m, n_points)
    h = t[1] - t[0]
    w = np.full(n_points, 2.0)
    w[1::2] = 4.0
    w[0] = w[-1] = 1.0
    w *= h / 3.0
    return np.arctan(t), w / (1.0 + t * t)


@pytest.mark.parametrize("m", [0.01, 0.05, 0.2, 0.6, 1.0])
def test_beckmann_normalised(m):
    # int D(h) cos(theta_h) dw_h = 2 pi int D cos sin dtheta over the hemisphere.
    theta, w = _tan_quadrature(m)
    d = np.asarray(bf.beckmann_d(np.cos(theta), m))
    integral = 2 * np.pi * np.sum(d * np.cos(theta) * np.sin(theta) * w)
    assert_allclose(integral, 1.0, rtol=1e-9)


@pytest.mark.parametrize("n", [0.0, 1.0, 10.0, 100.0, 1e4])
def test_phong_d_normalised(n):
    # The lobe has width ~ 1/sqrt(n); integrate theta over [0, min(pi/2, 12/sqrt(n+1))]
    # (cos^n beyond it is below exp(-72)) with Simpson's rule.
    upper = min(np.pi / 2, 12.0 / np.sqrt(n + 1.0))
    k = 4001
    theta = np.linspace(0.0, upper, k)
    w = np.full(k, 2.0)
    w[1::2] = 4.0
    w[0] = w[-1] = 1.0
    w *= (theta[1] - theta[0]) / 3.0
    d = np.asarray(bf.phong_d(np.cos(theta), n))
    integral = 2 * np.pi * np.sum(d * np.cos(theta) * np.sin(theta) * w)
    assert_allclose(integral, 1.0, rtol=1e-9)


# ---------------------------------------------------------------- G: V-cavity


def _in_plane_cosines(theta_i_deg, theta_o_deg):
    """Cosines of an in-plane pair: wi at phi = 180 deg, wo at phi = 0 (opposite sides).

    Then h lies in the plane at angle (theta_o - theta_i)/2 from z and
    theta_d = (theta_i + theta_o)/2.
    """
    ti, to = math.radians(theta_i_deg), math.radians(theta_o_deg)
    th, td = (to - ti) / 2, (ti + to) / 2
    return math.cos(th), math.cos(ti), math.cos(to), math.cos(td)


def test_vcavity_no_interference():
    ch, ci, co, cd = _in_plane_cosines(20.0, 30.0)
    # masking 2*ch*co/cd and shadowing 2*ch*ci/cd both exceed 1 here
    assert 2 * ch * co / cd > 1 and 2 * ch * ci / cd > 1
    assert_allclose(bf.vcavity_g(ch, ci, co, cd), 1.0)


def test_vcavity_masking():
    ch, ci, co, cd = _in_plane_cosines(10.0, 80.0)  # viewer near grazing
    expected = 2 * ch * co / cd
    assert expected < 1 and expected < 2 * ch * ci / cd
    assert_allclose(bf.vcavity_g(ch, ci, co, cd), expected, rtol=1e-12)
    # by hand: 2 cos35 cos80 / cos45
    assert_allclose(expected, 2 * 0.8191520443 * 0.1736481777 / 0.7071067812, rtol=1e-9)


def test_vcavity_shadowing():
    ch, ci, co, cd = _in_plane_cosines(80.0, 10.0)  # light near grazing
    expected = 2 * ch * ci / cd
    assert expected < 1 and expected < 2 * ch * co / cd
    assert_allclose(bf.vcavity_g(ch, ci, co, cd), expected, rtol=1e-12)


def test_vcavity_below_horizon_is_zero():
    ch, ci, co, cd = _in_plane_cosines(20.0, 30.0)
    assert_allclose(bf.vcavity_g(ch, -ci, co, cd), 0.0)
    assert_allclose(bf.vcavity_g(ch, ci, -co, cd), 0.0)


# ---------------------------------------------------------------- F: dielectric


def _fresnel_snell(cos_i: float, eta: float) -> float:
    """Unpolarised reflectance from Snell's law and the s/p amplitudes (independent form)."""
    sin_t2 = (1 - cos_i**2) / eta**2
    if sin_t2 >= 1:
        return 1.0  # total internal reflection
    cos_t = math.sqrt(1 - sin_t2)
    rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    rp = (cos_t - eta * cos_i) / (cos_t + eta * cos_i)
    return 0.5 * (rs * rs + rp * rp)


def _fresnel_reference_formula(c: float, eta: float, plus_one_typo: bool = False) -> float:
    """REFERENCE §2 written out with math scalars; optionally with the lecture's typo."""
    g2 = eta**2 + c**2 + (1.0 if plus_one_typo else -1.0)
    g = math.sqrt(g2)
    return 0.5 * (g - c) ** 2 / (g + c) ** 2 * (1 + ((c * (g + c) - 1) / (c * (g - c) + 1)) ** 2)


@pytest.mark.parametrize("eta", [1.0001, 1.33, 1.5, 2.4, 10.0, 1e3])
def test_fresnel_normal_incidence_is_f0(eta):
    assert_allclose(bf.fresnel_dielectric(1.0, eta), ((eta - 1) / (eta + 1)) ** 2, rtol=1e-9)


def test_fresnel_normal_incidence_bk7_by_hand():
    # eta = 1.5: F0 = (0.5/2.5)^2 = 0.04 exactly
    assert_allclose(bf.fresnel_dielectric(1.0, 1.5), 0.04, rtol=1e-12)


@pytest.mark.parametrize("eta", [1.01, 1.5, 3.0, 200.0])
def test_fresnel_grazing_is_one(eta):
    assert_allclose(bf.fresnel_dielectric(0.0, eta), 1.0, rtol=1e-12)


def test_fresnel_mid_angle_hand_formula():
    c, eta = math.cos(math.radians(45.0)), 1.5
    expected = _fresnel_reference_formula(c, eta)
    assert_allclose(bf.fresnel_dielectric(c, eta), expected, rtol=1e-12)
    # and the same physics from Snell's law: 0.0502 for glass at 45 degrees
    assert_allclose(expected, _fresnel_snell(c, eta), rtol=1e-12)
    assert abs(expected - 0.0502) < 1e-3


@pytest.mark.parametrize("eta", [0.5, 0.75, 1.2, 1.5, 2.4, 8.0])
def test_fresnel_matches_snell_over_angles(eta):
    cs = np.linspace(0.0, 1.0, 41)
    expected = [_fresnel_snell(float(c), eta) for c in cs]
    assert_allclose(bf.fresnel_dielectric(cs, eta), expected, rtol=1e-10, atol=1e-14)


def test_fresnel_total_internal_reflection():
    eta = 1 / 1.5  # from glass into air; critical cos = sqrt(1 - eta^2) = 0.745
    cs = np.array([0.0, 0.3, 0.7, 0.745])
    assert np.all(eta**2 + cs**2 - 1 < 0)
    assert_allclose(bf.fresnel_dielectric(cs, eta), np.ones(4))
    # just above the critical angle the reflectance is below 1 again
    assert float(bf.fresnel_dielectric(0.9, eta)) < 1.0


def test_fresnel_is_not_the_lecture_typo():
    eta = 1.5
    typo = _fresnel_reference_formula(1.0, eta, plus_one_typo=True)
    got = float(bf.fresnel_dielectric(1.0, eta))
    assert abs(got - typo) > 1e-3, "implements g^2 = eta^2 + c^2 + 1 (the lecture's typo)"
    assert_allclose(got, 0.04, rtol=1e-12)
    c = 0.5
    assert (
        abs(float(bf.fresnel_dielectric(c, eta)) - _fresnel_reference_formula(c, eta, True)) > 1e-3
    )


def test_fresnel_broadcasts_per_channel():
    c = np.array([1.0, 0.5])[:, None]
    eta = np.array([[1.5, 2.0, 3.0]])  # (1, 3): equal ranks
    f = bf.fresnel_dielectric(c, eta)
    assert f.shape == (2, 3)
    assert_allclose(f[0], ((eta[0] - 1) / (eta[0] + 1)) ** 2, rtol=1e-12)


# ---------------------------------------------------------------- F: Schlick and eta <-> F0


@pytest.mark.parametrize("c, f0", [(1.0, 0.04), (0.0, 0.04), (0.5, 0.04), (0.3, 0.9), (0.7, 0.0)])
def test_schlick_golden(c, f0):
    assert_allclose(bf.fresnel_schlick(c, f0), f0 + (1 - f0) * (1 - c) ** 5, rtol=1e-12)


def test_schlick_close_to_dielectric_for_glass():
    # An approximation: for eta = 1.5 its error peaks at 0.036 near 85 degrees and is
    # below 0.01 for c > 0.68; it is exact at c = 0 and c = 1.
    cs = np.linspace(0.0, 1.0, 101)
    diff = np.asarray(bf.fresnel_schlick(cs, 0.04)) - [_fresnel_snell(c, 1.5) for c in cs]
    assert np.max(np.abs(diff)) < 0.04
    assert np.max(np.abs(diff[cs > 0.68])) < 0.01


def test_eta_from_f0_by_hand():
    # sqrt(0.04) = 0.2 -> eta = 1.2 / 0.8 = 1.5
    assert_allclose(bf.eta_from_f0(0.04), 1.5, rtol=1e-12)
    assert_allclose(bf.eta_from_f0(0.0), 1.0)
    # F0 = 0.25 -> sqrt = 0.5 -> eta = 3
    assert_allclose(bf.eta_from_f0(0.25), 3.0, rtol=1e-12)


def test_f0_from_eta_by_hand():
    assert_allclose(bf.f0_from_eta(np.array([1.5, 3.0, 1.0])), [0.04, 0.25, 0.0], rtol=1e-12)


def test_eta_f0_round_trip():
    f0 = np.array([0.0, 1e-4, 0.02, 0.04, 0.5, 0.9, 0.99])
    assert_allclose(bf.f0_from_eta(bf.eta_from_f0(f0)), f0, rtol=1e-10, atol=1e-15)
    eta = np.array([1.0, 1.01, 1.33, 1.5, 2.4, 10.0, 100.0])
    assert_allclose(bf.eta_from_f0(bf.f0_from_eta(eta)), eta, rtol=1e-10)
