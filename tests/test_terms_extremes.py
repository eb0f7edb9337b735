"""The new terms stay finite, values and gradients, at the extremes; jacfwd = differences.

Extremes (issue 15): theta exactly 0, 89.999 and 90 degrees (with z exactly 0 and
z = cos(pi/2)), z = 1e-30, ``wi = wo``, ``wo`` the mirror of ``wi`` and ``wo = -wi``;
roughness 1e-4 to 2; sigma 0 to pi/2; eta (n) 1 + 1e-7 to 1e3; k 0 to 1e3;
Ashikhmin-Shirley n 1 to 1e5; in float32 and float64.

Terms of independent cosines are checked on the full product grid of their
arguments. Terms of a direction pair get cosines computed from the pairs (as a
model will), and gradients with respect to the cosines, the parameters and the
direction vectors themselves.
"""

from __future__ import annotations

import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_allclose

from brdffit import _terms as T
from brdffit._safe import safe_normalize

DTYPES = [np.float32, np.float64]
COS = [-0.5, 0.0, 1e-30, math.cos(math.radians(89.999)), 0.5, 1.0 - 1e-7, 1.0]
ALPHA = [1e-4, 0.3, 2.0]
N_ETA = [0.0, 1.0 + 1e-7, 1.5, 1e3]
K = [0.0, 1e-3, 1.0, 1e3]

# name -> (function, grid of each argument)
SCALAR_CASES = {
    "ggx_d": (T.ggx_d, [COS, ALPHA]),
    "abc_d": (T.abc_d, [COS, [0.0, 1.0, 50.0], [0.0, 1.0, 1e5], [0.0, 0.5, 8.0]]),
    "smith_lambda_ggx": (T.smith_lambda_ggx, [COS, ALPHA]),
    "smith_lambda_beckmann": (T.smith_lambda_beckmann, [COS, ALPHA]),
    "fresnel_conductor": (T.fresnel_conductor, [COS, N_ETA, K]),
    "gulbrandsen_nk": (T.gulbrandsen_nk, [[0.0, 1e-6, 0.04, 0.99, 0.995], [0.0, 0.5, 1.0]]),
    "gulbrandsen_rg": (T.gulbrandsen_rg, [N_ETA, K]),
}


def _values_and_grads(fn, n_args):
    """Jitted, per element: ``fn`` (tuples summed) and its gradient w.r.t. every argument."""

    def summed(*args):
        out = fn(*args)
        return sum(jnp.sum(o) for o in out) if isinstance(out, tuple) else jnp.sum(out)

    return jax.jit(jax.vmap(jax.value_and_grad(summed, argnums=tuple(range(n_args)))))


def _check_all(cases, dtype):
    """Evaluate every case (name -> (fn, args)) in one compiled call; assert all finite.

    One ``jax.jit`` over all cases: one compilation per dtype instead of one per term.
    """
    fns = {name: _values_and_grads(fn, len(args)) for name, (fn, args) in cases.items()}
    results = jax.jit(lambda a: {k: fns[k](*a[k]) for k in fns})(
        {name: args for name, (_, args) in cases.items()}
    )
    for name, (value, grads) in results.items():
        assert value.dtype == dtype, name
        for leaf in (value, *grads):
            assert np.all(np.isfinite(np.asarray(leaf))), f"non-finite value or gradient: {name}"
    return {name: np.asarray(value) for name, (value, _) in results.items()}


@pytest.mark.parametrize("dtype", DTYPES, ids=["float32", "float64"])
def test_scalar_terms_finite_at_extremes(dtype):
    cases = {}
    for name, (fn, grids) in SCALAR_CASES.items():
        mesh = np.meshgrid(*[np.asarray(g, dtype) for g in grids], indexing="ij")
        cases[name] = (fn, [x.ravel() for x in mesh])
    _check_all(cases, dtype)


# ---------------------------------------------------------------- terms of a direction pair


def _dir(theta_deg: float, phi_deg: float, exact_horizon: bool) -> np.ndarray:
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    z = 0.0 if (exact_horizon and theta_deg == 90.0) else math.cos(t)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), z])


def _pairs(dtype):
    """Every pair of the extreme directions, plus each one's mirror and its negative."""
    dirs = [
        _dir(t, p, exact)
        for t, phis in ((0.0, (0.0,)), (45.0, (0.0, 90.0)), (89.999, (0.0, 180.0)))
        for p in phis
        for exact in (True,)
    ]
    dirs += [_dir(90.0, p, True) for p in (0.0, 180.0)] + [_dir(90.0, 0.0, False)]
    dirs.append(np.array([1.0, 0.0, 1e-30]))  # z^2 underflows in float32
    wi, wo = [list(x) for x in zip(*itertools.product(dirs, dirs), strict=True)]
    for a in dirs:
        wi += [a, a]
        wo += [a * np.array([-1.0, -1.0, 1.0]), -a]
    return np.array(wi, dtype), np.array(wo, dtype)


def _cosines(wi, wo):
    """``ch, cd, ci, co, cos_io`` of direction pairs, NaN-free at ``wi = -wo``."""
    h = safe_normalize(wi + wo)
    return h[..., 2], jnp.sum(wo * h, -1), wi[..., 2], wo[..., 2], jnp.sum(wi * wo, -1)


def _pair_terms():
    """name -> (f(ch, cd, ci, co, cio, *params), parameter grid)."""
    sigma = [0.0, 0.3, math.pi / 2]
    rho = [0.0, 1.0]
    out = {}
    for dist in ("ggx", "beckmann", "beckmann-walter"):
        # separable and height-correlated G, and through them each G1 (sum: both checked)
        def smith(ch, cd, ci, co, cio, alpha, dist=dist):
            sep = T.smith_g_separable(ci, co, cd, alpha, dist)
            return sep + T.smith_g_height_correlated(ci, co, cd, alpha, dist)

        out[f"smith_g_{dist}"] = (smith, [ALPHA])
    for form in ("full", "qualitative"):

        def on(ch, cd, ci, co, cio, r, s, form=form):
            return T.oren_nayar(ci, co, cio, r, s, form)

        out[f"oren_nayar_{form}"] = (on, [rho, sigma])

    def ashikhmin_shirley(ch, cd, ci, co, cio, n, rs, rd):
        spec = T.ashikhmin_shirley_specular(ch, cd, ci, co, n, rs)
        return spec + T.ashikhmin_shirley_diffuse(ci, co, rd, rs)

    out["ashikhmin_shirley"] = (ashikhmin_shirley, [[0.0, 1.0, 1e5], [0.0, 0.04, 1.0], [0.0, 1.0]])
    return out


PAIR_CASES = _pair_terms()


@pytest.mark.parametrize("dtype", DTYPES, ids=["float32", "float64"])
def test_pair_terms_finite_at_extremes(dtype):
    cases = {}
    for name, (term, grids) in PAIR_CASES.items():
        wi, wo = _pairs(dtype)
        params = [np.asarray(x, dtype).ravel() for x in np.meshgrid(*grids, indexing="ij")]
        n_pairs, n_params = wi.shape[0], params[0].size
        # every pair with every parameter combination
        wi = np.repeat(wi, n_params, axis=0)
        wo = np.repeat(wo, n_params, axis=0)
        params = [np.tile(p, n_pairs) for p in params]

        def from_dirs(a, b, *p, term=term):
            return term(*_cosines(a, b), *p)

        cases[name] = (from_dirs, [wi, wo, *params])
    # the gradient w.r.t. the directions passes through every cosine (a NaN in any
    # cosine's cotangent would reach it), and is taken w.r.t. the parameters too
    values = _check_all(cases, dtype)
    for name, value in values.items():
        assert np.all(value >= 0), name


def test_pair_grid_contains_the_degenerate_geometries():
    wi, wo = _pairs(np.float64)
    assert np.any(np.all(wi + wo == 0, axis=-1))  # wo = -wi
    assert np.any(np.all(wi == wo, axis=-1) & (wi[:, 2] == 1))  # both at the normal
    assert np.any(wi[:, 2] == 0) and np.any((wi[:, 2] > 0) & (wi[:, 2] < 2e-5))


@jax.jit
def _limits():
    return (
        T.ggx_d(1.0, 1e-4),
        T.smith_g1_ggx(np.float32(1e-30), np.float32(0.3)),
        T.fresnel_conductor(0.5, 1e3, 1e3),
        T.ashikhmin_shirley_specular(1.0, 1.0, 1.0, 1.0, 1e5, 1.0),
    )


def test_extreme_values_are_the_right_limits():
    # spot values at the extremes, from the closed forms
    ggx, g1, fresnel, spec = _limits()
    assert_allclose(ggx, 1 / (math.pi * 1e-8), rtol=1e-12)
    assert_allclose(g1, 2e-30 / 0.3, rtol=1e-6)
    # n = k = 1e3 at 60 degrees, by complex arithmetic (Snell's law with eta = n + ik)
    eta = 1e3 + 1e3j
    cos_t = np.sqrt(1 - 0.75 / eta**2)
    rs = abs((0.5 - eta * cos_t) / (0.5 + eta * cos_t)) ** 2
    rp = abs((eta * 0.5 - cos_t) / (eta * 0.5 + cos_t)) ** 2
    assert_allclose(fresnel, (rs + rp) / 2, rtol=1e-12)
    assert_allclose(spec, (1e5 + 1) / (8 * math.pi), rtol=1e-12)


# ---------------------------------------------------------------- jacfwd against differences


def _interior_pairs():
    rng = np.random.default_rng(11)
    t = rng.uniform(0.1, 1.3, size=(2, 5))
    p = rng.uniform(-np.pi, np.pi, size=(2, 5))
    d = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    return d[0], d[1]


# name -> (f(cosines, params), params at an interior point): the terms whose gradients
# have branches or rewritten forms (stable square roots, erf, atan2, the trig-free
# Oren-Nayar), composed as the models will compose them
JAC_CASES = {
    "ggx_d_smith_hc_ggx": (
        lambda c, p: T.ggx_d(c[0], p[0]) * T.smith_g_height_correlated(c[2], c[3], c[1], p[0]),
        [0.35],
    ),
    "smith_sep_beckmann_and_walter": (
        lambda c, p: (
            T.smith_g_separable(c[2], c[3], c[1], p[0], "beckmann")
            + T.smith_g_separable(c[2], c[3], c[1], p[1], "beckmann-walter")
        ),
        [0.4, 0.9],
    ),
    "fresnel_conductor": (lambda c, p: T.fresnel_conductor(c[1], p[0], p[1]), [0.3, 2.5]),
    "oren_nayar_full": (lambda c, p: T.oren_nayar(c[2], c[3], c[4], p[0], p[1]), [0.7, 0.4]),
    "oren_nayar_qualitative": (
        lambda c, p: T.oren_nayar(c[2], c[3], c[4], p[0], p[1], "qualitative"),
        [0.7, 0.4],
    ),
    "ashikhmin_shirley": (
        lambda c, p: (
            T.ashikhmin_shirley_specular(c[0], c[1], c[2], c[3], p[0], p[1])
            + T.ashikhmin_shirley_diffuse(c[2], c[3], p[2], p[1])
        ),
        [15.0, 0.1, 0.6],
    ),
}


def test_jacfwd_agrees_with_central_differences():
    wi, wo = _interior_pairs()
    h = 1e-6
    points, fns = {}, {}
    for name, (fn, p0) in JAC_CASES.items():
        x0 = np.concatenate([wi.ravel(), wo.ravel(), p0])

        def f(x, fn=fn):
            a, b = x[:15].reshape(5, 3), x[15:30].reshape(5, 3)
            return fn(_cosines(a, b), x[30:]).ravel()

        points[name], fns[name] = x0, f

    def all_cases(xs):
        # the forward-mode Jacobian and f at x0 +- h e_j, every case in one compiled call
        out = {}
        for name, x in xs.items():
            steps = h * jnp.eye(x.size)
            shifted = jax.vmap(fns[name])(jnp.concatenate([x[None] + steps, x[None] - steps]))
            out[name] = jax.jacfwd(fns[name])(x), shifted
        return out

    for name, (fwd, shifted) in jax.jit(all_cases)(points).items():
        ups, downs = np.split(np.asarray(shifted), 2)
        fd = (ups - downs).T / (2 * h)
        scale = np.max(np.abs(fd))
        assert scale > 0, name
        # 1e-6 of the largest entry: O(h^2) truncation and O(eps/h) rounding of the differences
        assert_allclose(fwd, fd, rtol=1e-6, atol=1e-6 * scale, err_msg=name)
        assert np.all(np.max(np.abs(fd[:, 30:]), axis=0) > 0), name  # every parameter counts
