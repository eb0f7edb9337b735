"""Values and gradients stay finite at the extremes; gradients agree three ways.

The grid samples on purpose what breaks naive kernels: theta exactly 0, 89.999
and 90 degrees, ``wi == wo``, ``wo`` the mirror of ``wi`` and ``wo == -wi``
(``|wi + wo| = 0``), roughness ``m`` 1e-4 and 2, ``eta`` 1 + 1e-7 and 1e3, and
``f0`` 0 and 1 - 1e-7, in float32 and float64. The model family adds ``alpha`` 1e-4 to 2,
Oren-Nayar's ``sigma`` 0 to pi/2, a conductor's ``n`` 0 to 1e3 and ``k`` 0 to 1e3, ABC's
``B`` 0 to 3e6 and ``C`` 0, and Ashikhmin-Shirley's ``n`` 1 to 1e5, one compiled call per
dtype over every structure.
"""

from __future__ import annotations

import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_allclose, assert_finite, central_difference
from jax.flatten_util import ravel_pytree

import brdffit as bf

DTYPES = [np.float32, np.float64]
THETAS_DEG = [0.0, 45.0, 89.999, 90.0]
PHIS_DEG = [0.0, 90.0, 180.0]


def _dir(theta_deg: float, phi_deg: float, exact_horizon: bool) -> np.ndarray:
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    z = 0.0 if (exact_horizon and theta_deg == 90.0) else math.cos(t)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), z])


def _pairs(dtype) -> tuple[np.ndarray, np.ndarray]:
    """Direction pairs of the extreme grid, shape (P, 3) each, in ``dtype``.

    90 degrees appears twice: with z exactly 0 and with z = cos(pi/2) (6e-17 in
    float64, -4e-8 in float32 after rounding pi/2); one more direction has
    z = 1e-30, whose square underflows in float32.
    """
    dirs = [
        _dir(t, p, exact)
        for t in THETAS_DEG
        for p in PHIS_DEG
        for exact in ((True, False) if t == 90.0 else (True,))
    ]
    dirs.append(np.array([1.0, 0.0, 1e-30]))  # z^2 underflows in float32
    wi, wo = [], []
    for a, b in itertools.product(dirs, dirs):  # includes every wi == wo
        wi.append(a)
        wo.append(b)
    for a in dirs:
        wi += [a, a]
        wo += [a * np.array([-1.0, -1.0, 1.0]), -a]  # mirror (wo = reflect(wi)) and wo = -wi
    return np.array(wi, dtype), np.array(wo, dtype)


def _cast(model, dtype):
    return jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype), model)


@jax.jit
def _values_and_grads(model, wi, wo):
    """``f`` at every pair and, per pair, the gradient of sum_c f_c w.r.t. every parameter."""

    f = model(wi, wo)
    grads = jax.vmap(jax.grad(lambda mdl, a, b: jnp.sum(mdl(a, b))), in_axes=(None, 0, 0))(
        model, wi, wo
    )
    return f, grads


M_EXTREMES = [1e-4, 0.3, 2.0]
ETA_EXTREMES = [1.0 + 1e-7, 1.5, 1e3]


def _model_grid():
    for m, eta in itertools.product(M_EXTREMES, ETA_EXTREMES):
        for dist, fres in itertools.product(("beckmann", "phong"), ("dielectric", "schlick")):
            yield (
                f"ct-{dist}-{fres}-m{m}-eta{eta}",
                bf.CookTorrance(0.5, 1.0, m, eta, distribution=dist, fresnel=fres),
            )
        yield f"ct-coupled-m{m}-eta{eta}", bf.CookTorrance.coupled(0.7, m, eta)
    for n in (0.0, 2.0, 1e4):
        yield f"phong-n{n}", bf.Phong(0.5, 1.0, n)
        yield f"blinn-phong-n{n}", bf.BlinnPhong(0.5, 1.0, n)
    for kd in (0.0, 1.0):
        yield f"lambert-kd{kd}", bf.Lambert(kd)


MODEL_GRID = dict(_model_grid())


@pytest.mark.parametrize("dtype", DTYPES, ids=["float32", "float64"])
def test_models_finite_at_extremes(dtype):
    wi, wo = _pairs(dtype)
    for name, model in MODEL_GRID.items():
        f, grads = _values_and_grads(_cast(model, dtype), wi, wo)
        assert f.dtype == dtype, name
        assert_finite(f)
        assert np.all(np.asarray(f) >= 0), name
        leaves = jax.tree_util.tree_leaves(grads)
        assert len(leaves) == len(jax.tree_util.tree_leaves(model)), name
        for leaf in leaves:
            assert np.all(np.isfinite(np.asarray(leaf))), f"non-finite gradient in {name}"


@pytest.mark.parametrize("dtype", DTYPES, ids=["float32", "float64"])
def test_models_extreme_grid_is_meaningful(dtype):
    # The grid really contains the degenerate geometries it claims to.
    wi, wo = _pairs(dtype)
    s = wi + wo
    assert np.any(np.all(s == 0, axis=-1))  # wo = -wi
    assert np.any(np.all(wi == wo, axis=-1) & (wi[:, 2] == 1))  # both at the normal
    assert np.any(wi[:, 2] == 0) and np.any((wi[:, 2] > 0) & (wi[:, 2] < 2e-5))
    # wi = wo = z with m = 1e-4 hits the top of the narrowest lobe:
    # f = F0 D G / 4 = 0.04 / (pi 1e-8) / 4 = 3.18e5 sr^-1.
    f = _values_and_grads(_cast(bf.CookTorrance(0.0, 1.0, 1e-4, 1.5), dtype), wi, wo)[0]
    at_normal = (wi[:, 2] == 1) & (wo[:, 2] == 1)
    # 1e-5: float32 rounding of m^2 and pi
    assert_allclose(np.asarray(f)[at_normal], 0.04 / (4 * math.pi * 1e-8), rtol=1e-5)


# ---------------------------------------------------------------- the terms

COS_EXTREMES = [-0.5, 0.0, math.cos(math.radians(89.999)), 1e-30, 0.5, 1.0 - 1e-7, 1.0]


def _term_cases():
    c = COS_EXTREMES
    yield "beckmann_d", bf.beckmann_d, [c, [1e-4, 0.3, 2.0]]
    yield "phong_d", bf.phong_d, [c, [0.0, 2.0, 2e8]]  # 2e8 = 2/m^2 - 2 at m = 1e-4
    yield "vcavity_g", bf.vcavity_g, [c, c, c, c]
    yield "fresnel_dielectric", bf.fresnel_dielectric, [c, [1.0 + 1e-7, 0.5, 1.5, 1e3]]
    yield "fresnel_schlick", bf.fresnel_schlick, [c, [0.0, 0.04, 1.0 - 1e-7]]
    yield "eta_from_f0", bf.eta_from_f0, [[0.0, 1e-12, 0.04, 1.0 - 1e-7]]
    yield "f0_from_eta", bf.f0_from_eta, [[1.0 + 1e-7, 1.5, 1e3]]


TERM_CASES = {name: (fn, grids) for name, fn, grids in _term_cases()}


@pytest.mark.parametrize("dtype", DTYPES, ids=["float32", "float64"])
@pytest.mark.parametrize("name", list(TERM_CASES))
def test_terms_finite_at_extremes(name, dtype):
    fn, grids = TERM_CASES[name]
    mesh = np.meshgrid(*[np.asarray(g, dtype) for g in grids], indexing="ij")
    args = [x.ravel() for x in mesh]
    argnums = tuple(range(len(args)))
    value = jax.jit(fn)(*args)
    grads = jax.jit(jax.vmap(jax.grad(fn, argnums=argnums)))(*args)
    assert value.dtype == dtype
    assert_finite(value, grads)


def test_fresnel_near_one_is_accurate_in_float32():
    # eta = 1 + 1e-6: F0 = (1e-6 / 2)^2 = 2.5e-13; g - c is formed without cancellation.
    f = bf.fresnel_dielectric(np.float32(1.0), np.float32(1.0 + 1e-6))
    # 0.1: 1 + 1e-6 itself is only known to 6% in float32 (ulp 1.2e-7)
    assert_allclose(f, 2.5e-13, rtol=0.15)


# ---------------------------------------------------------------- jacfwd vs jacrev vs FD

GRAD_ZOO = {
    "lambert": bf.Lambert(np.array([0.2, 0.5, 0.7])),
    "phong": bf.Phong(np.array([0.2, 0.5, 0.7]), np.array([0.3, 0.2, 0.1]), 12.0),
    "blinn-phong": bf.BlinnPhong(np.array([0.2, 0.5, 0.7]), np.array([0.3, 0.2, 0.1]), 12.0),
    **{
        f"ct-{d}-{f}": bf.CookTorrance(
            np.array([0.2, 0.5, 0.7]),
            np.array([0.3, 0.2, 0.1]),
            0.35,
            np.array([1.4, 2.5, 6.0]),
            distribution=d,
            fresnel=f,
        )
        for d in ("beckmann", "phong")
        for f in ("dielectric", "schlick")
    },
}


def _generic_pairs():
    rng = np.random.default_rng(7)
    t = np.radians(rng.uniform(5, 75, size=(2, 6)))
    p = np.radians(rng.uniform(0, 360, size=(2, 6)))
    d = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    return d[0], d[1]


@pytest.mark.parametrize("name", list(GRAD_ZOO))
def test_jacobians_agree_with_finite_differences(name):
    model = GRAD_ZOO[name]
    wi, wo = _generic_pairs()
    flat, unravel = ravel_pytree(model)

    def f(p):
        return unravel(p)(wi, wo).ravel()

    fwd = jax.jit(jax.jacfwd(f))(flat)
    rev = jax.jit(jax.jacrev(f))(flat)
    fd = central_difference(jax.jit(f), flat, h=1e-6)
    scale = np.max(np.abs(fd))
    assert scale > 0
    assert_allclose(fwd, rev, rtol=1e-12, atol=1e-14 * scale)
    # 1e-6 relative (of the largest entry): central differences with h = 1e-6 carry
    # O(h^2) truncation and O(eps/h) ~ 1e-10 rounding error
    assert_allclose(fwd, fd, rtol=1e-6, atol=1e-6 * scale)
    # every parameter influences f (so the check covers each column)
    assert np.all(np.max(np.abs(fd), axis=0) > 0)


# ---------------------------------------------------------------- the model family


def _family_grid() -> dict[str, list]:
    """Per model structure, the variants at the issue's extremes (scalar parameters).

    Roughness 1e-4 to 2, ``sigma`` 0 to pi/2, ``eta`` 1 + 1e-7 to 1e3, ``k`` 0 to 1e3 and
    Ashikhmin-Shirley's ``n`` 1 to 1e5, crossed where two of them meet in one term.
    """
    alphas, etas = [1e-4, 0.3, 2.0], [1.0 + 1e-7, 1.5, 1e3]
    ns, ks = [0.0, 1.0 + 1e-7, 1.5, 1e3], [0.0, 1.0, 1e3]
    grid = {
        "oren-nayar-full": [bf.OrenNayar(1.0, s) for s in (0.0, 0.4, math.pi / 2)],
        "oren-nayar-qualitative": [
            bf.OrenNayar(1.0, s, form="qualitative") for s in (0.0, 0.4, math.pi / 2)
        ],
        "ashikhmin-shirley": [
            bf.AshikhminShirley(0.5, rs, n) for n in (1.0, 100.0, 1e5) for rs in (0.0, 1.0)
        ],
        "abc": [
            bf.ABC(0.1, 2.0, b, c, ior)
            for b in (0.0, 100.0, 3e6)
            for c in (0.0, 1.5)
            for ior in etas
        ],
        "ggx": [bf.GGX(0.5, 1.0, a, e) for a in alphas for e in etas],
        "ggx-conductor": [bf.GGXConductor(a, n, k) for a in alphas for n in ns for k in ks],
        "lambert+ggx+ggx": [
            bf.Lambert(0.5) + bf.GGX(0.0, 1.0, a, e) + bf.GGX(0.0, 0.5, 2.0, e)
            for a in alphas
            for e in etas
        ],
    }
    # Microfacet: each D, G (both Beckmann G1 forms) and F at least once beside the named
    # models (ggx: GGX, height-correlated, dielectric; ggx-conductor: GGX, separable, conductor)
    combos = [
        ("beckmann", "smith-separable", "walter", "conductor"),
        ("beckmann", "smith-height-correlated", "exact", "dielectric"),
        ("phong", "vcavity", "exact", "schlick"),
        ("phong", "smith-height-correlated", "exact", "conductor"),
        ("ggx", "vcavity", "exact", "dielectric"),
    ]
    for dist, shadowing, g1, fresnel in combos:
        if fresnel == "dielectric":
            params = [{"eta": e} for e in etas]
        elif fresnel == "schlick":
            params = [{"f0": f} for f in (0.0, 0.04, 1.0 - 1e-7)]
        else:
            params = [{"eta": n, "k": k} for n in ns for k in ks]
        grid[f"microfacet-{dist}-{shadowing}-{g1}-{fresnel}"] = [
            bf.Microfacet(0.5, 1.0, a, distribution=dist, shadowing=shadowing,
                          fresnel=fresnel, g1=g1, **p)  # fmt: skip
            for a in alphas
            for p in params
        ]
    return grid


FAMILY_GRID = _family_grid()


def _stack(models):
    return jax.tree_util.tree_map(lambda *xs: np.stack([np.asarray(x) for x in xs]), *models)


@jax.jit
def _family_values_and_grads(batches, wi, wo):
    """``_values_and_grads`` of every variant of every structure, in one compiled call."""
    return {
        name: jax.vmap(_values_and_grads, in_axes=(0, None, None))(batch, wi, wo)
        for name, batch in batches.items()
    }


@pytest.mark.parametrize("dtype", DTYPES, ids=["float32", "float64"])
def test_family_finite_at_extremes(dtype):
    wi, wo = _pairs(dtype)
    batches = {name: _cast(_stack(models), dtype) for name, models in FAMILY_GRID.items()}
    out = _family_values_and_grads(batches, wi, wo)
    for name, (f, grads) in out.items():
        assert f.dtype == dtype, name
        f = np.asarray(f)
        assert np.all(np.isfinite(f)), f"non-finite f in {name}"
        assert np.all(f >= 0), name
        leaves = jax.tree_util.tree_leaves(grads)
        assert len(leaves) == len(jax.tree_util.tree_leaves(batches[name])), name
        for leaf in leaves:
            assert np.all(np.isfinite(np.asarray(leaf))), f"non-finite gradient in {name}"
    # the grid is meaningful: wi = wo = z on the narrowest GGX lobe (alpha = 1e-4, eta 1.5)
    # is its peak, ks F0 D(1) / 4 with D(1) = 1/(pi alpha^2), plus kd/pi
    f = np.asarray(out["ggx"][0])[1]  # alphas[0] x etas[1]
    at_normal = (wi[:, 2] == 1) & (wo[:, 2] == 1)
    want = 0.04 / (4 * math.pi * 1e-8) + 0.5 / math.pi
    assert_allclose(f[at_normal], want, rtol=1e-5)
