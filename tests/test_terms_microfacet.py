"""GGX and ABC D, Smith G, conductor Fresnel and Gulbrandsen's mapping (REFERENCE §7.3-7.6).

Expected values come from closed forms written here with ``math``/numpy, from
numerical integration of the defining integrals, or from complex arithmetic
(numpy's complex Fresnel equations), never from brdffit itself.

Quadrature: every polar integral over a lobe of width ``alpha`` is taken in the
variable ``psi`` with ``tan(theta) = alpha tan(psi)``, Gauss-Legendre in ``psi``.
The map spreads the peak (width ``alpha``) and the tail (to 90 degrees) over the
whole ``psi`` range, so one rule resolves alpha = 0.01 and alpha = 1 alike; the
GGX normalisation integrand becomes ``sin(2 psi)`` exactly.
"""

from __future__ import annotations

import functools
import inspect
import math

import jax
import numpy as np
import pytest
from helpers import assert_allclose
from hypothesis import example, given, settings, strategies as st

from brdffit import _terms


@functools.cache
def _leggauss(n: int):
    """Gauss-Legendre nodes and weights on [-1, 1], cached (an eigenvalue problem each)."""
    return np.polynomial.legendre.leggauss(n)


class _Jitted:
    """The terms of ``brdffit._terms``, each under ``jax.jit`` (one compile per signature)."""

    @functools.cache
    def __getattr__(self, name):
        fn = getattr(_terms, name)
        static = [a for a in ("distribution", "form") if a in inspect.signature(fn).parameters]
        return jax.jit(fn, static_argnames=static)


T = bf = _Jitted()

ALPHAS = [0.01, 0.05, 0.2, 0.5, 1.0]


def _mapped_nodes(alpha: float, theta0: float, theta1: float, n: int = 256):
    """Nodes ``theta`` and weights for ``int_theta0^theta1 g(theta) dtheta`` (see module doc)."""
    x, w = _leggauss(n)
    psi0 = math.atan(math.tan(theta0) / alpha)
    psi1 = math.pi / 2 if theta1 >= math.pi / 2 else math.atan(math.tan(theta1) / alpha)
    psi = psi0 + (psi1 - psi0) * (x + 1) / 2
    dpsi = w * (psi1 - psi0) / 2
    theta = np.arctan(alpha * np.tan(psi))
    dtheta_dpsi = alpha / (np.cos(psi) ** 2 + alpha**2 * np.sin(psi) ** 2)
    return theta, dpsi * dtheta_dpsi


# ---------------------------------------------------------------- D: GGX


@pytest.mark.parametrize("theta_deg, alpha", [(0.0, 0.3), (30.0, 0.3), (10.0, 0.05), (75.0, 1.5)])
def test_ggx_d_golden(theta_deg, alpha):
    # Walter 2007 eq. 33: D = alpha^2 / (pi cos^4 (alpha^2 + tan^2)^2)
    t = math.radians(theta_deg)
    expected = alpha**2 / (math.pi * math.cos(t) ** 4 * (alpha**2 + math.tan(t) ** 2) ** 2)
    assert_allclose(bf.ggx_d(math.cos(t), alpha), expected, rtol=1e-12)


def test_ggx_d_below_horizon_and_peak_in_float32():
    assert_allclose(bf.ggx_d(np.array([0.0 - 1e-9, -0.5]), 0.3), [0.0, 0.0])
    # alpha = 1e-4 at the normal: 1/(pi alpha^2), although alpha^2 = 1e-8 is below
    # float32's resolution of 1 - ch^2 near 1 (the denominator is formed exactly)
    d = bf.ggx_d(np.float32(1.0), np.float32(1e-4))
    assert d.dtype == np.float32
    # 1e-6: float32 rounding of alpha^2 and pi
    assert_allclose(d, 1.0 / (math.pi * 1e-8), rtol=1e-6)


_DISTRIBUTIONS = {
    "ggx": lambda c, alpha: bf.ggx_d(c, alpha),
    "beckmann": lambda c, alpha: bf.beckmann_d(c, alpha),
    # Walter 2007's Beckmann-equivalent Phong exponent n = 2/alpha^2 - 2
    "phong": lambda c, alpha: bf.phong_d(c, 2.0 / alpha**2 - 2.0),
}


@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("name", list(_DISTRIBUTIONS))
def test_d_normalised(name, alpha):
    # int D(h) cos(theta_h) dw_h = 2 pi int D cos sin dtheta = 1
    theta, w = _mapped_nodes(alpha, 0.0, math.pi / 2)
    d = np.asarray(_DISTRIBUTIONS[name](np.cos(theta), alpha))
    integral = 2 * math.pi * np.sum(d * np.cos(theta) * np.sin(theta) * w)
    assert_allclose(integral, 1.0, rtol=1e-10)


def test_ggx_tail_is_heavier_than_beckmann():
    # The distinguishing fact of GGX: at 60 degrees, alpha = 0.2, GGX is far above Beckmann.
    c = math.cos(math.radians(60.0))
    assert float(bf.ggx_d(c, 0.2)) > 1e3 * float(bf.beckmann_d(c, 0.2))


# ---------------------------------------------------------------- D: ABC


@pytest.mark.parametrize("ch", [0.0, 0.3, 0.9, 0.999999, 1.0])
@pytest.mark.parametrize("a, b, c", [(1.0, 10.0, 0.8), (20.0, 1e5, 1.5), (0.3, 0.0, 2.0)])
def test_abc_d_golden(ch, a, b, c):
    expected = a / (1.0 + b * (1.0 - ch)) ** c
    assert_allclose(T.abc_d(ch, a, b, c), expected, rtol=1e-12)


def test_abc_d_finite_on_the_hemisphere_and_constant_as_c_vanishes():
    ch = np.linspace(0.0, 1.0, 1001)
    for dtype in (np.float32, np.float64):
        d = np.asarray(T.abc_d(ch.astype(dtype), 3.0, 1e5, 4.0))
        assert d.dtype == dtype and np.all(np.isfinite(d)) and np.all(d > 0)
        assert_allclose(d[-1], 3.0, rtol=1e-6)  # peak A at ch = 1
    assert_allclose(T.abc_d(ch, 0.7, 1e3, 0.0), np.full(ch.size, 0.7), rtol=1e-15)
    # C -> 0: D -> A, the deviation linear in C: A C log(1 + B (1 - ch))
    small = np.asarray(T.abc_d(0.5, 0.7, 1e3, 1e-9))
    assert_allclose(0.7 - small, 0.7 * 1e-9 * math.log1p(500.0), rtol=1e-6)
    assert_allclose(T.abc_d(np.array([-0.1, -1.0]), 1.0, 1.0, 1.0), [0.0, 0.0])


def test_abc_d_float32_accurate_with_large_b():
    # B (1 - ch) = 1e5 * 2e-7 = 0.02: log1p keeps 4 digits where log(1 + x) in float32
    # loses them (1 + 0.02 is exact, but the x = 0.02 step comes from 1 - ch itself;
    # compare against the float64 value at the same float32 ch)
    ch32 = np.float32(1.0 - 2.4e-7)
    expected = 2.0 / (1.0 + 1e5 * (1.0 - float(ch32))) ** 3.0
    # 1e-5: float32 arithmetic on an O(1) result
    assert_allclose(T.abc_d(ch32, np.float32(2.0), np.float32(1e5), np.float32(3.0)), expected,
                    rtol=1e-5)  # fmt: skip


# ---------------------------------------------------------------- Smith: closed forms


def _lambda_beckmann_math(c: float, alpha: float) -> float:
    a = c / (alpha * math.sqrt(1 - c * c))
    return (math.erf(a) - 1) / 2 + math.exp(-a * a) / (2 * a * math.sqrt(math.pi))


def _lambda_ggx_math(c: float, alpha: float) -> float:
    t2 = (1 - c * c) / (c * c)
    return (math.sqrt(1 + alpha * alpha * t2) - 1) / 2


@pytest.mark.parametrize("theta_deg", [1.0, 30.0, 60.0, 80.0, 89.0])
@pytest.mark.parametrize("alpha", [0.05, 0.3, 1.0, 2.0])
def test_smith_lambda_and_g1_golden(theta_deg, alpha):
    c = math.cos(math.radians(theta_deg))
    lg, lb = _lambda_ggx_math(c, alpha), _lambda_beckmann_math(c, alpha)
    # 1e-12 absolute: Beckmann's erf form cancels near the normal (Lambda ~ 1e-300)
    assert_allclose(T.smith_lambda_ggx(c, alpha), lg, rtol=1e-12, atol=1e-14)
    assert_allclose(T.smith_lambda_beckmann(c, alpha), lb, rtol=1e-11, atol=1e-14)
    assert_allclose(T.smith_g1_ggx(c, alpha), 1 / (1 + lg), rtol=1e-12)
    assert_allclose(T.smith_g1_beckmann(c, alpha), 1 / (1 + lb), rtol=1e-12)


@pytest.mark.parametrize(
    "g1",
    [T.smith_g1_ggx, T.smith_g1_beckmann, T.smith_g1_beckmann_walter],
    ids=lambda f: f.__name__,
)
def test_smith_g1_at_the_normal_and_grazing(g1):
    for dtype in (np.float32, np.float64):
        one = g1(np.asarray(1.0, dtype), np.asarray(0.3, dtype))
        assert one.dtype == dtype
        assert_allclose(one, 1.0, rtol=0)
        assert_allclose(g1(np.asarray([0.0, -0.2], dtype), np.asarray(0.3, dtype)), [0.0, 0.0])
    # G1 falls like w.z at grazing: G1 / c -> 2/alpha (GGX), 2 sqrt(pi)/alpha (Beckmann,
    # G1 ~ 2 sqrt(pi) a with a = c/alpha), 3.535/alpha (Walter's fit)
    slope = {"smith_g1_ggx": 2.0, "smith_g1_beckmann": 2 * math.sqrt(math.pi)}
    slope["smith_g1_beckmann_walter"] = 3.535
    c = np.array([1e-6, 1e-9])
    assert_allclose(np.asarray(g1(c, 0.5)) / c, np.full(2, slope[g1.__name__] / 0.5), rtol=1e-5)


def test_smith_g1_gradients_at_the_normal_and_grazing():
    c = np.array([0.0, 1e-12, 1.0])
    for g1 in (T.smith_g1_ggx, T.smith_g1_beckmann, T.smith_g1_beckmann_walter):
        grads = jax.jit(jax.vmap(jax.grad(g1, argnums=(0, 1)), in_axes=(0, None)))(c, 0.4)
        assert np.all(np.isfinite(np.asarray(grads))), g1.__name__
        if g1 is T.smith_g1_ggx:
            assert_allclose(grads[0][1], 2 / 0.4, rtol=1e-6)  # dG1/dc = 2/alpha at grazing


# ---------------------------------------------------------------- Smith: the masking integral


def _projected_area(theta_v: float, alpha: float, d) -> float:
    """``int max(0, v.m) D(m) dm`` over the hemisphere of normals ``m``, v at ``theta_v``.

    The azimuthal integral has a closed form: with ``v.m = A cos(phi) + B``,
    ``A = sin(theta_v) sin(theta_m)``, ``B = cos(theta_v) cos(theta_m)`` (both >= 0),
    it is ``2 pi B`` where ``B >= A`` and ``2 (B phi0 + A sin(phi0))`` with
    ``phi0 = acos(-B/A)`` elsewhere. The polar integral is split at the kink
    ``theta_m = pi/2 - theta_v`` (where ``B = A``) into two mapped Gauss rules.
    """
    total = 0.0
    kink = math.pi / 2 - theta_v
    for lo, hi in ((0.0, kink), (kink, math.pi / 2)):
        theta, w = _mapped_nodes(alpha, lo, hi, n=400)
        a = math.sin(theta_v) * np.sin(theta)
        b = math.cos(theta_v) * np.cos(theta)
        ratio = np.clip(-b / np.where(a > 0, a, 1.0), -1.0, 1.0)
        phi0 = np.arccos(ratio)
        azimuthal = np.where(b >= a, 2 * math.pi * b, 2 * (b * phi0 + a * np.sin(phi0)))
        total += np.sum(np.asarray(d(np.cos(theta), alpha)) * azimuthal * np.sin(theta) * w)
    return total


@pytest.mark.parametrize("theta_v_deg", [30.0, 60.0, 85.0])
@pytest.mark.parametrize("alpha", [0.05, 0.3, 1.0])
@pytest.mark.parametrize(
    "d, g1",
    [(bf.ggx_d, T.smith_g1_ggx), (bf.beckmann_d, T.smith_g1_beckmann)],
    ids=["ggx", "beckmann"],
)
def test_smith_g1_satisfies_the_masking_integral(theta_v_deg, alpha, d, g1):
    # Heitz 2014 eq. 12 (the projected area of the visible microsurface):
    # int G1(v) max(0, v.m) D(m) dm = v.z
    theta_v = math.radians(theta_v_deg)
    area = _projected_area(theta_v, alpha, d)
    # 1e-9: the quadrature converges algebraically at the kink (an |x|^{3/2} term)
    assert_allclose(float(g1(math.cos(theta_v), alpha)) * area, math.cos(theta_v), rtol=1e-9)


def test_masking_integral_detects_a_wrong_g1():
    # the same check rejects G1 = 1 and GGX's G1 on Beckmann's D
    theta_v, alpha = math.radians(85.0), 0.5
    area = _projected_area(theta_v, alpha, bf.beckmann_d)
    assert abs(area - math.cos(theta_v)) > 1e-3
    assert abs(float(T.smith_g1_ggx(math.cos(theta_v), alpha)) * area - math.cos(theta_v)) > 1e-3


def test_walter_g1_is_within_0313_percent_of_the_exact():
    # REFERENCE §7.3 quotes 0.31 %; measured here: 0.3127 % at a = 1.336.
    theta = np.linspace(1e-4, math.pi / 2 - 1e-4, 20001)
    c = np.cos(theta)
    for alpha in (0.01, 0.3, 2.0):
        exact = np.asarray(T.smith_g1_beckmann(c, alpha))
        walter = np.asarray(T.smith_g1_beckmann_walter(c, alpha))
        err = np.abs(walter - exact) / exact
        assert_allclose(err.max(), 0.0031271, rtol=1e-3)
    # Mitsuba's cut: exactly 1 from a = 1.6 on; 1.0000569 just below it
    cut = 1.6 * 0.3 / math.sqrt(1 + (1.6 * 0.3) ** 2)  # c with c/(alpha s) = 1.6
    assert_allclose(T.smith_g1_beckmann_walter(cut * (1 + 1e-9), 0.3), 1.0, rtol=0)
    below = (3.535 * 1.6 + 2.181 * 1.6**2) / (1 + 2.276 * 1.6 + 2.577 * 1.6**2)
    assert_allclose(T.smith_g1_beckmann_walter(cut * (1 - 1e-12), 0.3), below, rtol=1e-9)


# ---------------------------------------------------------------- Smith: combined G


def _half_vector_cosines(theta_i, phi_i, theta_o, phi_o):
    wi = np.array(
        [np.sin(theta_i) * np.cos(phi_i), np.sin(theta_i) * np.sin(phi_i), np.cos(theta_i)]
    )
    wo = np.array(
        [np.sin(theta_o) * np.cos(phi_o), np.sin(theta_o) * np.sin(phi_o), np.cos(theta_o)]
    )
    h = wi + wo
    h /= np.linalg.norm(h)
    return wi[2], wo[2], float(wo @ h)


_angles = st.floats(0.0, 1.55)
_phis = st.floats(0.0, 2 * math.pi)


@settings(max_examples=100, deadline=None)
@given(_angles, _phis, _angles, _phis, st.floats(0.01, 2.0), st.sampled_from(["ggx", "beckmann"]))
def test_height_correlated_between_separable_and_min(ti, pi_, to, po, alpha, dist):
    ci, co, cd = _half_vector_cosines(ti, pi_, to, po)
    g1 = {"ggx": T.smith_g1_ggx, "beckmann": T.smith_g1_beckmann}[dist]
    g1i, g1o = float(g1(ci, alpha)), float(g1(co, alpha))
    sep = float(T.smith_g_separable(ci, co, cd, alpha, dist))
    hc = float(T.smith_g_height_correlated(ci, co, cd, alpha, dist))
    assert_allclose(sep, g1i * g1o, rtol=1e-14)
    tol = 1e-14
    assert sep - tol <= hc <= min(g1i, g1o) + tol
    assert 0.0 <= hc <= 1.0


@pytest.mark.parametrize("ti, to", [(0.1, 0.2), (0.7, 1.2), (1.5, 1.55), (0.0, 1.5707)])
@pytest.mark.parametrize("alpha", [0.05, 0.5, 1.7])
def test_height_correlated_ggx_against_the_gltf_visibility(ti, to, alpha):
    # glTF 2.0 Appendix B: Vis = G/(4 ci co) = 1/(2 (co sqrt(a2 + (1-a2) ci^2) +
    # ci sqrt(a2 + (1-a2) co^2))), so G = 2 ci co / (co sqrt(...) + ci sqrt(...))
    ci, co = math.cos(ti), math.cos(to)
    a2 = alpha * alpha
    expected = (
        2
        * ci
        * co
        / (co * math.sqrt(a2 + (1 - a2) * ci**2) + ci * math.sqrt(a2 + (1 - a2) * co**2))
    )
    assert_allclose(T.smith_g_height_correlated(ci, co, 0.5, alpha), expected, rtol=1e-12)
    lam = _lambda_ggx_math(ci, alpha) + _lambda_ggx_math(co, alpha)
    assert_allclose(expected, 1 / (1 + lam), rtol=1e-12)


def test_beckmann_height_correlated_from_lambdas():
    ci, co, alpha = math.cos(1.2), math.cos(0.4), 0.35
    lam = _lambda_beckmann_math(ci, alpha) + _lambda_beckmann_math(co, alpha)
    got = T.smith_g_height_correlated(ci, co, 0.7, alpha, "beckmann")
    assert_allclose(got, 1 / (1 + lam), rtol=1e-12)


def test_smith_g_chi_factors_and_horizon():
    for g in (T.smith_g_separable, T.smith_g_height_correlated):
        for dist in ("ggx", "beckmann", "beckmann-walter"):
            v = g(np.array([0.5, 0.5, 0.0, 0.5]), np.array([0.6, 0.6, 0.6, -0.1]),
                  np.array([0.0, -0.3, 0.7, 0.7]), 0.3, dist)  # fmt: skip
            assert_allclose(v, np.zeros(4))


def test_smith_g_rejects_an_unknown_distribution():
    with pytest.raises(ValueError, match=r"smith_g_separable\(distribution=\.\.\.\).*'ggz'"):
        T.smith_g_separable(0.5, 0.5, 0.9, 0.3, "ggz")
    with pytest.raises(ValueError, match=r"smith_g_height_correlated.*'phong'"):
        T.smith_g_height_correlated(0.5, 0.5, 0.9, 0.3, "phong")


# ---------------------------------------------------------------- F: conductor


def _fresnel_complex(c, n, k):
    """pbrt-v4's FrComplex: the s/p amplitudes with a complex index, by complex arithmetic."""
    eta = np.asarray(n) + 1j * np.asarray(k)
    c = np.asarray(c, np.complex128)
    with np.errstate(invalid="ignore", divide="ignore"):  # 0/0 at c = 0, n = 1, k = 0
        sin2_t = (1 - c * c) / (eta * eta)
        cos_t = np.sqrt(1 - sin2_t)
        r_parl = (eta * c - cos_t) / (eta * c + cos_t)
        r_perp = (c - eta * cos_t) / (c + eta * cos_t)
    return (np.abs(r_parl) ** 2 + np.abs(r_perp) ** 2) / 2


def test_conductor_against_complex_arithmetic_on_a_grid():
    c = np.linspace(0.0, 1.0, 41)[:, None, None]
    n = np.array([0.03, 0.2, 0.5, 0.99, 1.0, 1.01, 1.5, 3.0, 30.0, 1e3])[None, :, None]
    k = np.array([0.0, 1e-6, 0.01, 0.5, 1.0, 3.0, 10.0, 1e3])[None, None, :]
    # c = 0, n = 1, k = 0 is 0/0 in the complex form too: leave it out of the expected side
    expected = _fresnel_complex(np.broadcast_to(c, (41, 10, 8)), n, k)
    got = np.asarray(T.fresnel_conductor(c, n, k))
    ok = np.isfinite(expected)
    assert ok.sum() >= expected.size - 1
    assert_allclose(got[ok], expected[ok], rtol=1e-11, atol=1e-15)
    assert np.all((got >= 0) & (got <= 1))


@settings(max_examples=100, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(1e-3, 1e3), st.floats(0.0, 1e3))
# found by hypothesis: n < 1, k and c ~ eps (total reflection at grazing), F came out 1.13
@example(2.220446049250313e-16, 0.5, 2.220446049250313e-16)
def test_conductor_against_complex_arithmetic_hypothesis(c, n, k):
    expected = float(_fresnel_complex(c, n, k))
    if math.isfinite(expected):
        assert_allclose(T.fresnel_conductor(c, n, k), expected, rtol=1e-10, atol=1e-14)


def test_conductor_float32_against_complex_arithmetic():
    rng = np.random.default_rng(3)
    c = rng.uniform(0, 1, 5000).astype(np.float32)
    n = (10 ** rng.uniform(-2, 3, 5000)).astype(np.float32)
    k = np.where(rng.uniform(size=5000) < 0.2, 0, 10 ** rng.uniform(-3, 3, 5000)).astype(np.float32)
    got = T.fresnel_conductor(c, n, k)
    assert got.dtype == np.float32
    # 2e-5: float32 rounding of the O(1) intermediate terms (measured 5e-6)
    assert_allclose(got, _fresnel_complex(c.astype(float), n.astype(float), k.astype(float)),
                    rtol=2e-5, atol=1e-7)  # fmt: skip


def test_conductor_with_k_zero_is_the_dielectric():
    c = np.linspace(0.0, 1.0, 101)[:, None]
    eta = np.array([0.5, 0.9, 1.0 + 1e-7, 1.33, 1.5, 2.4, 1e3])
    assert_allclose(T.fresnel_conductor(c, eta, 0.0), bf.fresnel_dielectric(c, eta),
                    rtol=1e-12, atol=3e-16)  # fmt: skip


def test_conductor_limits():
    n = np.array([0.2, 1.5, 0.05, 2.9, 1e3])
    k = np.array([3.0, 0.0, 4.0, 3.1, 1e3])
    f0 = ((n - 1) ** 2 + k * k) / ((n + 1) ** 2 + k * k)
    assert_allclose(T.fresnel_conductor(1.0, n, k), f0, rtol=1e-12)
    assert_allclose(T.f0_from_nk(n, k), f0, rtol=1e-14)
    assert_allclose(T.fresnel_conductor(0.0, n, k), np.ones(5), rtol=1e-14)
    # c -> 0 continuously (F = 1 - O(|n + ik| c))
    c = np.array([1e-4, 1e-8, 1e-12])[:, None]
    assert_allclose(T.fresnel_conductor(c, n, k), _fresnel_complex(c, n, k), rtol=1e-12)


def test_conductor_mitsuba_default_is_a_mirror():
    # n = 0, k = 1 (Mitsuba 3's roughconductor defaults) reflects everything
    assert_allclose(T.fresnel_conductor(np.linspace(0, 1, 51), 0.0, 1.0), np.ones(51), rtol=1e-14)


def test_conductor_float32_near_one_is_accurate():
    # n = 1 + 1e-6, k = 0: F0 = 2.5e-13, formed without cancellation as in the dielectric
    f = T.fresnel_conductor(np.float32(1.0), np.float32(1.0 + 1e-6), np.float32(0.0))
    # 0.15: 1 + 1e-6 is itself only known to 6 % in float32 (ulp 1.2e-7)
    assert_allclose(f, 2.5e-13, rtol=0.15)


def test_conductor_dips_below_schlick():
    # Lazanyi & Szirmay-Kalos 2005: a metal's F dips near 80 degrees, which Schlick with
    # F0(n, k) misses. Iron near 550 nm (Johnson & Christy 1974): n = 2.9, k = 3.1.
    c = math.cos(math.radians(83.0))
    exact = float(_fresnel_complex(c, 2.9, 3.1))
    assert_allclose(T.fresnel_conductor(c, 2.9, 3.1), exact, rtol=1e-12)
    assert exact < float(bf.fresnel_schlick(c, T.f0_from_nk(2.9, 3.1))) - 0.15


# ---------------------------------------------------------------- Gulbrandsen


def _gulbrandsen_reference(r, g):
    """REFERENCE §7.4 written out with numpy."""
    r = min(max(r, 0.0), 0.99)
    n_min = (1 - r) / (1 + r)
    n_max = (1 + math.sqrt(r)) / (1 - math.sqrt(r))
    n = g * n_min + (1 - g) * n_max
    k = math.sqrt(max(0.0, (r * (n + 1) ** 2 - (n - 1) ** 2) / (1 - r)))
    return n, k


@pytest.mark.parametrize("r, g", [(0.04, 0.0), (0.5, 0.3), (0.9, 0.9), (0.99, 1.0), (0.995, 0.5)])
def test_gulbrandsen_against_reference(r, g):
    n, k = T.gulbrandsen_nk(r, g)
    en, ek = _gulbrandsen_reference(r, g)
    assert_allclose(n, en, rtol=1e-12)
    # 1e-7 absolute: at g = 0, k is the square root of a rounding residue (~1e-16)
    assert_allclose(k, ek, rtol=1e-12, atol=1e-7)


@settings(max_examples=100, deadline=None)
@given(st.floats(1e-4, 0.99), st.floats(0.0, 1.0))
def test_gulbrandsen_round_trip(r, g):
    n, k = T.gulbrandsen_nk(r, g)
    assert_allclose(T.f0_from_nk(n, k), r, rtol=1e-9)  # every g keeps F0 = r
    r2, g2 = T.gulbrandsen_rg(n, k)
    assert_allclose(r2, r, rtol=1e-9)
    assert_allclose(g2, g, rtol=1e-6, atol=1e-7)


def test_gulbrandsen_dielectric_has_no_edge_tint():
    for eta in (1.2, 1.5, 2.4):
        r, g = T.gulbrandsen_rg(eta, 0.0)
        assert_allclose(r, ((eta - 1) / (eta + 1)) ** 2, rtol=1e-14)
        assert_allclose(g, 0.0, atol=1e-12)
        n, k = T.gulbrandsen_nk(r, 0.0)
        assert_allclose(n, eta, rtol=1e-12)
        assert_allclose(k, 0.0, atol=1e-6)
    assert_allclose(T.gulbrandsen_rg(1.0, 0.0), (0.0, 0.0))  # r = 0: g undefined, 0
