"""The model family (Oren-Nayar, Ashikhmin-Shirley, ABC, GGX, the GGX conductor, Microfacet
and sums of lobes): physics invariants, hand values, gradients, transformations, dtypes, JSON.

Independent values come from REFERENCE §7 worked out here with ``math`` scalars, from
midpoint quadrature over the hemisphere and from central differences.
"""

from __future__ import annotations

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_allclose, assert_finite, hemisphere_grid
from jax.flatten_util import ravel_pytree

import brdffit as bf

RGB_KD = np.array([0.1, 0.3, 0.5])
RGB_KS = np.array([0.6, 0.4, 0.2])
RGB_ETA = np.array([1.4, 2.0, 8.0])
GOLD_N = np.array([0.17, 0.42, 1.37])  # gold near 610, 550 and 470 nm
GOLD_K = np.array([3.4, 2.35, 1.8])

# Every new model and the Microfacet options, with per-channel (RGB) parameters.
ZOO = {
    "oren-nayar-full": lambda: bf.OrenNayar(RGB_KD, 0.4),
    "oren-nayar-qualitative": lambda: bf.OrenNayar(RGB_KD, 0.4, form="qualitative"),
    "ashikhmin-shirley": lambda: bf.AshikhminShirley(RGB_KD, np.array([0.05, 0.1, 0.4]), 40.0),
    "abc": lambda: bf.ABC(RGB_KD, np.array([2.0, 1.5, 1.0]), 300.0, 0.9, 1.6),
    "ggx": lambda: bf.GGX(RGB_KD, RGB_KS, 0.3, RGB_ETA),
    "ggx-conductor": lambda: bf.GGXConductor(0.3, GOLD_N, GOLD_K),
    "mf-beckmann-separable-walter-conductor": lambda: bf.Microfacet(
        ks=RGB_KS, alpha=0.25, eta=GOLD_N, k=GOLD_K, distribution="beckmann",
        shadowing="smith-separable", fresnel="conductor", diffuse=False, g1="walter",
    ),  # fmt: skip
    "mf-beckmann-correlated-exact-dielectric": lambda: bf.Microfacet(
        RGB_KD, RGB_KS, 0.25, 1.5, distribution="beckmann"
    ),
    "mf-phong-vcavity-schlick": lambda: bf.Microfacet(
        RGB_KD, RGB_KS, 0.3, f0=np.array([0.04, 0.5, 0.9]), distribution="phong",
        shadowing="vcavity", fresnel="schlick",
    ),  # fmt: skip
    "lambert+ggx+ggx": lambda: bf.Lambert(RGB_KD)
    + bf.GGX(0.0, RGB_KS, 0.08, 1.5)
    + bf.GGX(0.0, 0.5 * RGB_KS, 0.4, 1.5),
}
# the zoo's entries whose f has a diffuse part at every pair above the horizon
NO_DIFFUSE = {"ggx-conductor", "mf-beckmann-separable-walter-conductor"}


def sph(theta_deg, phi_deg) -> np.ndarray:
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)


def _upper_pairs(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t, p = rng.uniform(0, 89, (2, n)), rng.uniform(0, 360, (2, n))
    return sph(t[0], p[0]), sph(t[1], p[1])


def _sphere_directions(n: int, seed: int) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@jax.jit
def evaluate(model, wi, wo):
    return model(wi, wo)


_RECIP = _upper_pairs(300, 0)
_SPHERE = (_sphere_directions(4000, 1), _sphere_directions(4000, 2))
_GENERIC = tuple(sph(t, p) for t, p in zip(np.random.default_rng(7).uniform(5, 75, (2, 6)),
                                           np.random.default_rng(8).uniform(0, 360, (2, 6))))
_FD_STEP = 1e-6


@jax.jit
def _checks(model):
    """Everything the per-model tests check, in one compiled call per model structure.

    ``f`` in both orders (reciprocity), on random pairs of the sphere (positivity, horizon),
    ``jacfwd`` of ``f`` at generic pairs with respect to the flat parameters, and ``f`` on
    a vmapped batch of models: the parameters themselves and each one moved by
    ``+-h max(1, |p|)`` (central differences). The derivatives are taken of the model's
    green channel alone (channels are independent; three would triple the compile time).
    """
    green = jax.tree_util.tree_map(lambda x: x[1:2] if jnp.ndim(x) == 1 else x, model)
    flat, unravel = ravel_pytree(green)
    wi, wo = _GENERIC

    def f(p):
        return unravel(p)(wi, wo).ravel()

    h = _FD_STEP * jnp.maximum(1.0, jnp.max(jnp.abs(flat)))
    eye = h * jnp.eye(flat.size, dtype=flat.dtype)
    batch = jnp.concatenate([flat[None], flat[None] + eye, flat[None] - eye])
    moved = jax.vmap(f)(batch)
    p, n = flat.size, _RECIP[0].shape[0]
    # one evaluation of every pair set: wi -> wo, wo -> wi, then the sphere
    both = model(np.concatenate([_RECIP[0], _RECIP[1], _SPHERE[0]]),
                 np.concatenate([_RECIP[1], _RECIP[0], _SPHERE[1]]))  # fmt: skip
    return {
        "recip": (both[:n], both[n : 2 * n]),
        "sphere": both[2 * n :],
        "jacfwd": jax.jacfwd(f)(flat),
        "vmapped": moved[0],
        "plain": unravel(flat)(wi, wo).ravel(),
        "fd": (moved[1 : 1 + p] - moved[1 + p :]).T / (2 * h),
    }


_CHECKS: dict = {}


def checks(name: str) -> dict:
    if name not in _CHECKS:
        _CHECKS[name] = jax.tree_util.tree_map(np.asarray, _checks(ZOO[name]()))
    return _CHECKS[name]


# ---------------------------------------------------------------- reciprocity, positivity


@pytest.mark.parametrize("name", list(ZOO))
def test_reciprocal_positive_and_zero_below_horizon(name):
    out = checks(name)
    a, b = out["recip"]
    # rtol: the two orders round differently (a few ulp of a value up to ~1e3)
    assert_allclose(a, b, rtol=1e-10, atol=1e-13)
    wi, wo = _SPHERE
    f = out["sphere"]
    assert f.shape == (4000, 3)
    assert_finite(f)
    assert np.all(f >= 0)
    below = (wi[:, 2] <= 0) | (wo[:, 2] <= 0)
    assert below.sum() > 2000
    assert np.all(f[below] == 0)
    if name not in NO_DIFFUSE:
        assert np.all(f[~below].sum(-1) > 0)
    else:  # a conductor lobe alone (Beckmann's underflows to 0 far from the mirror)
        assert np.mean(f[~below] > 0) > 0.9


# ---------------------------------------------------------------- albedo by quadrature

_GRID_W, _GRID_DW = hemisphere_grid(128, 256)
_VIEW_ANGLES = [0.0, 30.0, 60.0, 80.0, 88.0]


def _albedo(model, theta_o_deg: float) -> np.ndarray:
    """Directional albedo int f(wi, wo) cos(theta_i) dw_i by midpoint quadrature."""
    wo = np.broadcast_to(sph(theta_o_deg, 0.0), _GRID_W.shape)
    f = np.asarray(evaluate(model, _GRID_W, wo))
    return np.sum(f * (_GRID_W[:, 2] * _GRID_DW)[:, None], axis=0)


# Energy-conserving models at their worst (F near 1, the largest weights). Not in the list,
# by design: ABC (A is a free scale, D is not normalised), Oren-Nayar's full form (above 1
# near grazing, below), sums (each lobe conserves energy; their sum need not) and the Phong
# distribution with a Smith G (it borrows Beckmann's G1, not its own: 1.005 at 88 degrees).
CONSERVING = {
    "ggx-f1": bf.GGX(0.0, 1.0, 0.3, 1e3),
    "ggx-rough": bf.GGX(0.0, 1.0, 1.0, 1e3),
    "ggx-conductor-mirror": bf.GGXConductor(0.3, 0.0, 1.0),  # n = 0, k = 1: F = 1
    "ggx-conductor-gold": bf.GGXConductor(0.3, GOLD_N, GOLD_K),
    "mf-beckmann-separable": bf.Microfacet(
        0.0, 1.0, 0.3, 1e3, distribution="beckmann", shadowing="smith-separable"
    ),
    "mf-beckmann-walter": bf.Microfacet(
        0.0, 1.0, 0.3, 1e3, distribution="beckmann", shadowing="smith-separable", g1="walter"
    ),
    "mf-ggx-vcavity": bf.Microfacet(0.0, 1.0, 0.3, 1e3, shadowing="vcavity"),
    "mf-phong-schlick-vcavity": bf.Microfacet(0.0, 1.0, 0.3, f0=1.0, distribution="phong",
                                              fresnel="schlick", shadowing="vcavity"),  # fmt: skip
    "ashikhmin-shirley-rs1": bf.AshikhminShirley(0.0, 1.0, 10.0),
    "ashikhmin-shirley-mix": bf.AshikhminShirley(1.0, 0.5, 20.0),
    "oren-nayar-qualitative": bf.OrenNayar(1.0, 1.2, form="qualitative"),
}


@pytest.mark.parametrize("name", list(CONSERVING))
def test_albedo_at_most_one(name):
    model = CONSERVING[name]
    for t in _VIEW_ANGLES:
        a = _albedo(model, t)
        assert np.all(a > 0)
        # 2e-3: the 128 x 256 midpoint rule on a lobe of roughness 0.3
        assert np.all(a <= 1.0 + 2e-3), f"{name}: albedo {a} at theta_o = {t}"


def test_albedo_closed_forms():
    # Oren-Nayar qualitative at normal view: cp's term vanishes (sin a tan b with b = 0), so
    # the albedo is rho A, A = 1 - 0.5 s2/(s2 + 0.33) (REFERENCE §7.1): 0.78 rho at 0.5
    s2 = 0.25
    a_on = 1 - 0.5 * s2 / (s2 + 0.33)
    assert_allclose(_albedo(bf.OrenNayar(1.0, 0.5, form="qualitative"), 0.0), a_on, rtol=1e-4)
    # Ashikhmin-Shirley's diffuse alone: Rd (1 - Rs)(1 - (1 - co/2)^5) (REFERENCE §7.2)
    rd, rs = 0.8, 0.3
    co = math.cos(math.radians(60.0))
    diffuse = rd * (1 - rs) * (1 - (1 - co / 2) ** 5)
    spec_only = _albedo(bf.AshikhminShirley(0.0, rs, 10.0), 60.0)
    both = _albedo(bf.AshikhminShirley(rd, rs, 10.0), 60.0)
    assert_allclose(both - spec_only, diffuse, rtol=1e-4)
    # the full Oren-Nayar model exceeds 1 near grazing (rho = 1, sigma = 0.3: 1.016 at 80)
    full = _albedo(bf.OrenNayar(1.0, 0.3), 80.0)
    assert_allclose(full, 1.016, atol=2e-3)
    # Ashikhmin-Shirley's lobe with Rs = 1 at normal incidence: 0.70 (n = 10), 0.96 (n = 100)
    assert_allclose(_albedo(bf.AshikhminShirley(0.0, 1.0, 10.0), 0.0), 0.70, atol=6e-3)
    assert_allclose(_albedo(bf.AshikhminShirley(0.0, 1.0, 100.0), 0.0), 0.96, atol=6e-3)


def test_smith_albedo_of_a_white_furnace_is_below_one_by_the_masking():
    # F = 1, single scattering: the albedo misses what multiple scattering would return, more
    # for rougher lobes and grazing views; separable G (more shadowing) loses more than
    # height-correlated G
    a = {}
    for shadowing in ("smith-separable", "smith-height-correlated"):
        model = bf.Microfacet(0.0, 1.0, 0.8, 1e6, shadowing=shadowing)
        a[shadowing] = _albedo(model, 75.0)[0]
    assert 0.5 < a["smith-separable"] < a["smith-height-correlated"] < 1.0


# ---------------------------------------------------------------- hand values


def _fresnel(c: float, eta: float) -> float:
    """REFERENCE §2's unpolarised dielectric F."""
    g = math.sqrt(eta * eta + c * c - 1)
    return 0.5 * (g - c) ** 2 / (g + c) ** 2 * (1 + ((c * (g + c) - 1) / (c * (g - c) + 1)) ** 2)


def test_ggx_hand_value():
    # REFERENCE §7.3 at wi = (30°, 0), wo = (45°, 180°): D, Lambda, F, G by math scalars
    wi, wo = sph(30.0, 0.0), sph(45.0, 180.0)
    alpha, eta, kd, ks = 0.3, 1.5, 0.2, 0.7
    h = (wi + wo) / np.linalg.norm(wi + wo)
    ch, cd = h[2], float(wo @ h)
    a2 = alpha * alpha
    d = a2 / (math.pi * (ch * ch * (a2 - 1) + 1) ** 2)

    def lam(c):
        return (math.sqrt(1 + a2 * (1 - c * c) / (c * c)) - 1) / 2

    g2 = 1 / (1 + lam(wi[2]) + lam(wo[2]))
    fr = _fresnel(cd, eta)
    want = kd / math.pi + ks * fr * d * g2 / (4 * wi[2] * wo[2])
    assert_allclose(evaluate(bf.GGX(kd, ks, alpha, eta), wi, wo), [want], rtol=1e-12)


def test_ggx_conductor_hand_value():
    # Mitsuba's roughconductor: F_cond D G1(wi) G1(wo) / (4 ci co), F by complex arithmetic
    wi, wo = sph(20.0, 10.0), sph(50.0, 200.0)
    alpha = 0.2
    h = (wi + wo) / np.linalg.norm(wi + wo)
    ch, cd = h[2], float(wo @ h)
    a2 = alpha * alpha
    d = a2 / (math.pi * (ch * ch * (a2 - 1) + 1) ** 2)

    def g1(c):
        return 2 / (1 + math.sqrt(1 + a2 * (1 - c * c) / (c * c)))

    want = []
    for n, k in zip(GOLD_N, GOLD_K, strict=True):
        eta = complex(n, k)
        ct = np.sqrt(1 - (1 - cd * cd) / eta**2)  # cos of the refracted angle, complex
        rs = (cd - eta * ct) / (cd + eta * ct)
        rp = (eta * cd - ct) / (eta * cd + ct)
        fr = (abs(rs) ** 2 + abs(rp) ** 2) / 2
        want.append(fr * d * g1(wi[2]) * g1(wo[2]) / (4 * wi[2] * wo[2]))
    assert_allclose(evaluate(bf.GGXConductor(alpha, GOLD_N, GOLD_K), wi, wo), want, rtol=1e-10)


def test_abc_hand_value():
    # REFERENCE §7.6 with one published fit (red-plastic): kD/pi + F D G / (pi ci co)
    kd, a, b, c, ior = 0.268, 1.081538, 34.117554, 1.529797, 1.66645
    wi, wo = sph(40.0, 0.0), sph(35.0, 170.0)
    h = (wi + wo) / np.linalg.norm(wi + wo)
    ch, cd = h[2], float(wi @ h)
    d = a / (1 + b * (1 - ch)) ** c
    gv = min(1.0, 2 * ch * wi[2] / cd, 2 * ch * wo[2] / cd)
    fr = _fresnel(cd, ior)
    want = kd / math.pi + fr * d * gv / (math.pi * wi[2] * wo[2])
    assert_allclose(evaluate(bf.ABC(kd, a, b, c, ior), wi, wo), [want], rtol=1e-12)


def test_ashikhmin_shirley_hand_value():
    rd, rs, n = 0.4, 0.2, 30.0
    wi, wo = sph(25.0, 30.0), sph(55.0, 190.0)
    h = (wi + wo) / np.linalg.norm(wi + wo)
    ch, cd, ci, co = h[2], float(wo @ h), wi[2], wo[2]
    fr = rs + (1 - rs) * (1 - cd) ** 5
    spec = (n + 1) / (8 * math.pi) * ch**n * fr / (cd * max(ci, co))
    diff = 28 * rd / (23 * math.pi) * (1 - rs) * (1 - (1 - ci / 2) ** 5) * (1 - (1 - co / 2) ** 5)
    assert_allclose(evaluate(bf.AshikhminShirley(rd, rs, n), wi, wo), [spec + diff], rtol=1e-12)


@pytest.mark.parametrize("form", ["full", "qualitative"])
def test_oren_nayar_hand_value(form):
    rho, sigma = 0.6, 0.5
    ti, pi_, to, po = 40.0, 10.0, 60.0, 70.0
    wi, wo = sph(ti, pi_), sph(to, po)
    s2 = sigma * sigma
    a, b = math.radians(max(ti, to)), math.radians(min(ti, to))
    cp = math.cos(math.radians(pi_ - po))
    if form == "qualitative":
        big_a, big_b = 1 - 0.5 * s2 / (s2 + 0.33), 0.45 * s2 / (s2 + 0.09)
        want = rho / math.pi * (big_a + big_b * max(0.0, cp) * math.sin(a) * math.tan(b))
    else:
        c1 = 1 - 0.5 * s2 / (s2 + 0.33)
        c2 = 0.45 * s2 / (s2 + 0.09) * (math.sin(a) - (0 if cp >= 0 else (2 * b / math.pi) ** 3))
        c3 = 0.125 * s2 / (s2 + 0.09) * (4 * a * b / math.pi**2) ** 2
        tan_mean = math.tan((a + b) / 2)
        want = rho / math.pi * (c1 + cp * c2 * math.tan(b) + (1 - abs(cp)) * c3 * tan_mean)
        want += 0.17 * rho**2 / math.pi * s2 / (s2 + 0.13) * (1 - cp * (2 * b / math.pi) ** 2)
    assert_allclose(evaluate(bf.OrenNayar(rho, sigma, form=form), wi, wo), [want], rtol=1e-12)


@pytest.mark.parametrize("form", ["full", "qualitative"])
def test_oren_nayar_sigma_zero_is_lambert_with_finite_gradient(form):
    wi, wo = _RECIP
    on = bf.OrenNayar(RGB_KD, 0.0, form=form)
    f = np.asarray(evaluate(on, wi, wo))
    lam = np.asarray(evaluate(bf.Lambert(RGB_KD), wi, wo))
    assert_allclose(f, lam, rtol=2e-16)  # exactly, up to the order of one product

    @jax.jit
    def total(sigma):
        return jnp.sum(bf.OrenNayar(RGB_KD, sigma, form=form)(wi, wo))

    grad = jax.jit(jax.grad(total))(jnp.float64(0.0))
    assert np.isfinite(grad)
    assert grad == 0.0  # f depends on sigma through sigma^2 only
    # one-sided difference from 0: f - Lambert grows like sigma^2
    h = 1e-4
    assert abs(float(total(h) - total(0.0)) / h) < 1e-2 * float(total(0.0))


# ---------------------------------------------------------------- jacfwd vs differences


@pytest.mark.parametrize("name", list(ZOO))
def test_jacfwd_agrees_with_central_differences(name):
    out = checks(name)
    fwd, fd = out["jacfwd"], out["fd"]
    scale = np.max(np.abs(fd))
    assert scale > 0
    # central differences with a relative step 1e-6: O(h^2) truncation, O(eps/h) rounding
    assert_allclose(fwd, fd, rtol=2e-5, atol=2e-6 * scale)
    # every parameter moves f (so the check covers each column)
    assert np.all(np.max(np.abs(fd), axis=0) > 0)


@pytest.mark.parametrize("name", list(ZOO))
def test_vmap_over_models_matches_one_model(name):
    out = checks(name)
    assert_allclose(out["vmapped"], out["plain"], rtol=1e-14, atol=1e-300)


# ---------------------------------------------------------------- transformations and dtypes


@pytest.mark.parametrize("name", list(ZOO))
def test_float32_in_float32_out(name):
    model = ZOO[name]()
    wi, wo = _RECIP
    f32 = evaluate(model, wi.astype(np.float32), wo.astype(np.float32))
    f64 = checks(name)["recip"][0]
    assert f32.dtype == np.float32 and f64.dtype == np.float64
    # float32 rounding of the directions and the terms, relative to the largest value
    scale = float(np.max(np.abs(f64)))
    assert_allclose(f32, f64, rtol=1e-3, atol=1e-5 * scale)


# ---------------------------------------------------------------- JSON and sums


@pytest.mark.parametrize("name", list(ZOO))
def test_json_round_trip(name):
    model = ZOO[name]()
    d = json.loads(json.dumps(model.to_dict()))
    back = bf.model_from_dict(d)
    assert type(back) is type(model) and back.options() == model.options()
    assert set(d["params"]) == set(model.parameters())
    assert_allclose(np.asarray(_checks(back)["sphere"]), checks(name)["sphere"], rtol=0)


def test_named_models_json_names():
    assert bf.GGXConductor().to_dict() == {
        "model": "ggx-conductor",
        "params": {"alpha": 0.2, "eta": 0.5, "k": 3.0},
        "options": {},
    }
    assert set(bf.GGX().to_dict()["params"]) == {"kd", "ks", "alpha", "eta"}
    assert set(bf.ABC().to_dict()["params"]) == {"kd", "a", "b", "c", "ior"}
    assert set(bf.AshikhminShirley().to_dict()["params"]) == {"rd", "rs", "n"}
    assert bf.OrenNayar().to_dict()["options"] == {"form": "full"}
    mf = bf.Microfacet(fresnel="conductor", diffuse=False).to_dict()
    assert set(mf["params"]) == {"ks", "alpha", "eta", "k"}
    assert mf["options"]["fresnel"] == "conductor"


def test_microfacet_defaults_are_the_ggx_model():
    wi, wo = _RECIP
    mf = bf.Microfacet(RGB_KD, RGB_KS, 0.3, RGB_ETA)
    assert_allclose(evaluate(mf, wi, wo), checks("ggx")["recip"][0], rtol=1e-15)
    assert bf.Microfacet().to_dict()["params"] == bf.GGX().to_dict()["params"]
    conductor = bf.Microfacet(ks=1.0, alpha=0.3, eta=GOLD_N, k=GOLD_K, fresnel="conductor",
                              shadowing="smith-separable", diffuse=False)  # fmt: skip
    assert_allclose(evaluate(conductor, wi, wo), checks("ggx-conductor")["recip"][0], rtol=1e-15)
    ct = bf.Microfacet(RGB_KD, RGB_KS, 0.3, RGB_ETA, distribution="beckmann", shadowing="vcavity")
    want = evaluate(bf.CookTorrance(RGB_KD, RGB_KS, 0.3, RGB_ETA), wi, wo)
    assert_allclose(evaluate(ct, wi, wo), want, rtol=1e-15)


def test_microfacet_rejects_parameters_its_options_do_not_use():
    with pytest.raises(ValueError, match="k.*not a parameter"):
        bf.Microfacet(k=1.0)
    with pytest.raises(ValueError, match="distribution"):
        bf.Microfacet(distribution="ward")
    with pytest.raises(ValueError, match="must be"):
        bf.Microfacet(fresnel="conductor", diffuse=False, k=-1.0)


def test_sum_is_the_sum_of_its_lobes_with_namespaced_parameters():
    lam = bf.Lambert(RGB_KD)
    g1, g2 = bf.GGX(0.0, RGB_KS, 0.08, 1.5), bf.GGX(0.0, 0.3, 0.4, 2.0)
    total = lam + g1 + g2
    assert isinstance(total, bf.Sum) and total.name == "lambert+ggx+ggx"
    assert len(total.lobes) == 3  # flattened, not nested
    wi, wo = _RECIP
    lobes = [evaluate(m, wi, wo) for m in (lam, g1, g2)]
    assert_allclose(evaluate(total, wi, wo), sum(lobes), rtol=1e-14)
    names = ["lambert.kd", "ggx.ks", "ggx.alpha", "ggx.eta", "ggx2.ks", "ggx2.alpha", "ggx2.eta"]
    assert list(total.parameters()) == names
    assert list(total.to_dict()["params"]) == names
    assert float(total.get("ggx2.alpha")) == 0.4
    with pytest.raises(KeyError):
        total.get("ggx.kd")  # held at 0: only the first diffuse albedo is a parameter
    # the registry's sum class builds the same lobes from namespaced arguments
    cls = bf.model_class("lambert+ggx+ggx")
    assert type(total) is cls
    built = cls(**{"lambert.kd": RGB_KD, "ggx.ks": RGB_KS, "ggx.alpha": 0.08, "ggx.eta": 1.5,
                   "ggx2.ks": 0.3, "ggx2.alpha": 0.4, "ggx2.eta": 2.0})  # fmt: skip
    assert_allclose(evaluate(built, wi, wo), evaluate(total, wi, wo), rtol=0)
    assert float(built.lobes[1].kd) == 0.0 and float(built.lobes[2].kd) == 0.0
    # a replace by namespaced name moves that lobe only
    moved = total.replace(**{"ggx2.alpha": jnp.float64(0.2)})
    assert float(moved.lobes[2].alpha) == 0.2 and float(moved.lobes[1].alpha) == 0.08
    # diffuse="each" fits every lobe's kd
    each = bf.Sum(lam, bf.GGX(0.1, 0.3, 0.2, 1.5), diffuse="each")
    assert "ggx.kd" in each.parameters()


def test_sum_errors_name_the_lobe():
    with pytest.raises(ValueError, match="ggx.kd"):
        bf.Lambert(0.5) + bf.GGX(0.2, 1.0, 0.1, 1.5)
    with pytest.raises(ValueError, match="unknown argument 'ggx3.alpha'"):
        bf.model_class("lambert+ggx+ggx")(**{"ggx3.alpha": 0.1})
    with pytest.raises(ValueError, match="unknown model 'gxx'"):
        bf.model_class("lambert+gxx")
    with pytest.raises(ValueError, match="joins model names"):
        bf.model_class("lambert+")


def test_registry_names():
    names = set(bf.model_names())
    want = {"lambert", "oren-nayar", "phong", "blinn-phong", "cook-torrance",
            "coupled-cook-torrance", "ashikhmin-shirley", "abc", "ggx", "ggx-conductor",
            "microfacet"}  # fmt: skip
    assert want <= names
    for name in want:
        assert bf.model_class(name)().name == name


def test_published_abc_fits_reproduce_the_formula():
    # Löw et al. 2012's fits (dj_brdf's values) through bf.ABC against REFERENCE §7.6 in numpy
    fits = bf.ABC.low2012()
    assert len(fits) == 16 and "gold-paint" in fits
    wi, wo = _upper_pairs(40, 11)
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=-1, keepdims=True)
    ch, cd = h[:, 2], np.sum(wi * h, -1)
    ci, co = wi[:, 2], wo[:, 2]
    gv = np.minimum(1.0, np.minimum(2 * ch * ci / cd, 2 * ch * co / cd))
    for name, model in fits.items():
        p = model.values()
        g = np.sqrt(p["ior"] ** 2 + cd**2 - 1)
        fr = 0.5 * (g - cd) ** 2 / (g + cd) ** 2 * (
            1 + ((cd * (g + cd) - 1) / (cd * (g - cd) + 1)) ** 2
        )
        d = p["a"][None] / (1 + p["b"] * (1 - ch[:, None])) ** p["c"]
        want = p["kd"][None] / np.pi + (fr * gv / (np.pi * ci * co))[:, None] * d
        assert_allclose(evaluate(model, wi, wo), want, rtol=1e-10, err_msg=name)


def test_cli_names_a_sum_and_its_namespaced_parameters():
    from brdffit.cli import build_parser
    from brdffit.cli._fit import model_help
    from brdffit.cli._fit_options import settings_from_args

    parser = build_parser()

    def settings(*argv):
        return settings_from_args(parser.parse_args(["fit", "t.csv", *argv]))

    s = settings("--model", "lambert+ggx+ggx", "--init", "ggx2.alpha=0.3",
                 "--fixed", "ggx.eta=1.5", "--bounds", "ggx.alpha=0.001,0.1")  # fmt: skip
    assert s.model == "lambert+ggx+ggx"
    assert float(s.kwargs["init"]["ggx2.alpha"]) == 0.3
    assert float(np.asarray(s.kwargs["fixed"]["ggx.eta"])) == 1.5
    assert s.kwargs["bounds"]["ggx.alpha"] == (0.001, 0.1)
    with pytest.raises(ValueError, match="ggx3.alpha.*ggx2.alpha"):
        settings("--model", "lambert+ggx+ggx", "--init", "ggx3.alpha=0.3")
    s = settings("--model", "microfacet", "--fresnel", "conductor", "--shadowing",
                 "smith-separable", "--distribution", "beckmann")  # fmt: skip
    assert s.options["model_options"]["fresnel"] == "conductor"
    assert s.options["model_options"]["shadowing"] == "smith-separable"
    text = model_help()
    for name in ("oren-nayar", "ashikhmin-shirley", "abc", "ggx", "ggx-conductor", "microfacet"):
        assert f"\n  {name} " in text
    assert "lambert+ggx+ggx" in text
