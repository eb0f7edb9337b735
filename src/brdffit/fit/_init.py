r"""The data-driven initial guess and the multistart perturbations around it.

The guess (:func:`guess`, jittable, masked so that padded samples are ignored):

1. **Diffuse level.** ``kd = pi * median(f)`` per channel over the off-specular
   samples (``theta_h > 45°``; all valid samples when fewer than 16 are there).
2. **Highlight width.** The specular excess ``s = mean_c(f - kd/pi)`` of the
   samples in the highlight (``s > 1%`` of its peak, ``theta_i, theta_o < 60°``
   where ``G ~ 1`` and ``F ~ F0``) follows the Beckmann law
   ``log(4 s cos_i cos_o cos^4 theta_h) = const - tan^2 theta_h / m^2``.
   A straight-line fit (weighted by ``s``) of the left side against
   ``tan^2 theta_h`` gives ``m0 = sqrt(-1/slope)``; Phong exponents start from
   the equivalent ``n = 2/m^2 - 2`` (Blinn-Phong) or ``1/(2 m^2)`` (Phong).
3. **Specular scale, diffuse level and eta (variable projection).** On a grid of
   widths ``m0 x [0.5 .. 2]`` (9 values) and indices ``eta`` in ``[1.01, 201]``
   (28 values, log-spaced in ``eta - 1``) the *model itself* is evaluated with
   ``kd = 0, ks = 1`` (no formula is repeated here) giving the unit lobe ``u``.
   ``f ~ kd/pi + ks u`` is linear in ``(kd, ks)``, so per channel they follow from
   a 2x2 weighted least-squares solve (weights ``cos^2 theta_i``, the default
   metric); the grid point with the smallest residual wins. Near-normal highlight
   samples pin ``ks F0``, those at larger ``theta_d`` the rise of ``F`` and hence
   ``eta``. For the coupled form ``ks`` is then limited to ``[0.02, 0.98]`` (a
   start, not a fitted value, so this is not clipping of a fitted parameter).
   Tables of more than 4096 samples run this grid on 4096 of them: the 1024 with
   the largest specular excess and 3072 at an even stride (:func:`_grid_subset`).

:func:`starts` turns one guess into ``multistart`` starting points: the first is
the guess; the others scale the width (``m`` or the shininess) by factors from
0.35 to 2.8 and ``eta - 1`` by factors from 1/3 to 3, and rescale ``ks`` so the
peak height ``ks F0 / m^2`` stays put. All starts are solved in one batched
solve and the lowest final cost wins.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._frame import half_vector
from .._terms import f0_from_eta
from ._parameters import ModelSpec

_M_GRID = (0.5, 0.6, 0.7, 0.85, 1.0, 1.2, 1.45, 1.7, 2.0)
_ETA_GRID = tuple(1.0 + np.geomspace(0.01, 200.0, 28))
#: Samples the grid search uses on large tables: the brightest, and an even stride.
_GRID_BRIGHT, _GRID_STRIDED = 1024, 3072


def _masked_median(values, mask):
    """Per-channel median of ``values (N, C)`` over rows where ``mask``; NaN if none."""
    x = jnp.where(mask[:, None], values, jnp.nan)
    return jnp.nanmedian(x, axis=0)


def _wmean(x, w):
    return jnp.sum(w * x) / jnp.maximum(jnp.sum(w), 1e-300)


def guess(spec: ModelSpec, wi, wo, values, valid) -> dict:
    """Physical starting values (a dict of ``(C,)`` or scalar arrays), see the module doc."""
    dtype = values.dtype
    ci, co = wi[:, 2], wo[:, 2]
    hz = half_vector(wi, wo)[:, 2]
    valid = valid & (ci > 0) & (co > 0) & (hz > 0)
    scale = jnp.max(jnp.where(valid[:, None], jnp.abs(values), 0.0))
    tiny = jnp.maximum(scale * 1e-6, jnp.finfo(dtype).tiny)

    # 1. diffuse level from off-specular samples
    off = valid & (hz < np.cos(np.deg2rad(45.0)))
    use = jnp.where(jnp.sum(off) >= 16, off, valid)
    kd = np.pi * _masked_median(values, use)
    kd = jnp.where(jnp.isfinite(kd), kd, 0.0)
    kd = jnp.maximum(kd, np.pi * tiny)
    if spec.name == "lambert":
        return {"kd": kd}

    # 2. highlight width from the Beckmann law in the highlight core
    s_c = values - kd / np.pi
    s = jnp.mean(s_c, axis=1)
    smax = jnp.max(jnp.where(valid, s, -jnp.inf))
    hl = valid & (s > 0.01 * smax) & (smax > 0)
    core = hl & (ci > 0.5) & (co > 0.5)
    w = jnp.where(core, s, 0.0)
    hz_safe = jnp.where(valid, hz, 1.0)
    t = (1.0 - hz_safe * hz_safe) / (hz_safe * hz_safe)  # tan^2 theta_h
    y = jnp.log(jnp.where(core, 4.0 * s * ci * co, 1.0)) + 4.0 * jnp.log(hz_safe)
    tm, ym = _wmean(t, w), _wmean(y, w)
    slope = _wmean((t - tm) * (y - ym), w) / jnp.maximum(_wmean((t - tm) ** 2, w), 1e-300)
    ok = (jnp.sum(core) >= 3) & (slope < 0)
    m0 = jnp.where(ok, jnp.sqrt(-1.0 / jnp.where(ok, slope, -1.0)), 0.3)
    m0 = jnp.clip(m0, 2e-3, 1.5)  # a starting value only

    # 3. specular scale, diffuse level and eta by variable projection on a grid:
    # for each (width, eta) the model's unit lobe u (kd = 0, ks = 1) is evaluated and
    # (kd, ks) per channel solve the linear least squares f ~ kd/pi + ks u under
    # cos_i weighting; the grid point with the smallest residual wins.
    # on large tables the grid runs on a subset: the highlight's brightest samples and
    # an even stride through all of them
    sub = _grid_subset(jnp.where(valid, s, -jnp.inf), wi.shape[0])
    wi, wo, values, valid, ci = wi[sub], wo[sub], values[sub], valid[sub], ci[sub]
    wsq = jnp.where(valid, ci * ci, 0.0)

    def score(width, eta):
        u = _unit_lobe(spec, width, eta)(wi, wo)[:, 0]
        u = jnp.where(valid, u, 0.0)
        a11 = jnp.sum(wsq) / np.pi**2
        a12 = jnp.sum(wsq * u) / np.pi
        a22 = jnp.sum(wsq * u * u)
        b1 = jnp.sum(wsq[:, None] * values, 0) / np.pi
        b2 = jnp.sum((wsq * u)[:, None] * values, 0)
        det = a11 * a22 - a12 * a12
        ok = det > 1e-12 * a11 * a22
        det = jnp.where(ok, det, 1.0)
        kd_ = jnp.where(ok, (a22 * b1 - a12 * b2) / det, kd)
        ks_ = jnp.where(ok, (a11 * b2 - a12 * b1) / det, 0.0)
        pred = kd_ / np.pi + ks_ * u[:, None]
        ss = jnp.sum(wsq[:, None] * (pred - values) ** 2)
        ss = jnp.where(jnp.isfinite(ss) & ok & jnp.all(ks_ > 0), ss, jnp.inf)
        return ss, kd_, ks_

    if spec.name == "cook-torrance":
        widths = m0 * jnp.asarray(_M_GRID, dtype)
        etas = jnp.asarray(_ETA_GRID, dtype)
    else:
        base = 2.0 / (m0 * m0) - 2.0 if spec.name == "blinn-phong" else 0.5 / (m0 * m0)
        widths = jnp.maximum(base, 1.0) / jnp.asarray(_M_GRID, dtype) ** 2
        etas = jnp.ones((1,), dtype)
    ww, ee = jnp.meshgrid(widths, etas, indexing="ij")
    # one grid point after another: (grid, N) intermediates would not stay in cache
    ss, kds, kss = jax.lax.map(lambda a: score(*a), (ww.reshape(-1), ee.reshape(-1)))
    best = jnp.argmin(ss)
    found = jnp.isfinite(ss[best])
    ks = jnp.where(found, kss[best], 1e-3 * jnp.ones_like(kd))
    kd = jnp.where(found & (kds[best] > 0), kds[best], kd)
    ks = jnp.maximum(ks, tiny)
    kd = jnp.maximum(kd, np.pi * tiny)
    width = jnp.where(found, ww.reshape(-1)[best], ww.reshape(-1)[len(_M_GRID) // 2])
    if spec.name != "cook-torrance":
        return {"kd": kd, "ks": ks, "shininess": width}
    eta = jnp.where(found, ee.reshape(-1)[best], 1.5)
    if spec.coupled:
        return {"ks": jnp.clip(ks, 0.02, 0.98), "m": width, "eta": eta}
    return {"kd": kd, "ks": ks, "m": width, "eta": eta}


def _grid_subset(excess, n: int):
    """Indices of the samples the grid search of step 3 uses (all of them up to 4096).

    Beyond that: the 1024 with the largest specular ``excess`` (the highlight, which a
    sharp lobe confines to a few samples) and 3072 at an even stride through the table
    (the diffuse level); a sample may appear in both.
    """
    if n <= _GRID_BRIGHT + _GRID_STRIDED:
        return jnp.arange(n)
    bright = jax.lax.top_k(excess, _GRID_BRIGHT)[1]
    strided = jnp.asarray(np.linspace(0, n - 1, _GRID_STRIDED).round().astype(np.int32))
    return jnp.concatenate([bright, strided])


def _unit_lobe(spec: ModelSpec, width, eta):
    """The model with ``kd = 0, ks = 1``: its specular lobe alone."""
    if spec.name == "cook-torrance":
        phys = {"kd": 0.0, "ks": 1.0, "m": width, "eta": eta}
        return ModelSpec.make(
            "cook-torrance",
            spec.option_dict,
            coupled=False,
            eta_per_channel=False,
            n_channels=1,
        ).build(phys)
    return ModelSpec.make(spec.name, {}, coupled=False, eta_per_channel=False, n_channels=1).build(
        {"kd": 0.0, "ks": 1.0, "shininess": width}
    )


# Multistart factors: start k scales the lobe width by _WIDTH[k] and eta - 1 by _ETA[k].
_WIDTH = (1.0, 0.7, 1.4, 1.0, 1.0, 0.5, 2.0, 0.85, 1.2, 0.35, 2.8, 0.7, 1.4, 0.6, 1.7, 1.0)
_ETA = (1.0, 1.0, 1.0, 3.0, 1 / 3, 1.0, 1.0, 2.0, 0.5, 1.0, 1.0, 3.0, 1 / 3, 0.5, 2.0, 10.0)


def starts(spec: ModelSpec, phys: dict, n: int) -> list[dict]:
    """``n`` physical starting points around ``phys`` (host arrays); the first is ``phys``."""
    phys = {k: np.asarray(v, np.float64) for k, v in phys.items()}
    if n == 1:
        return [phys]  # the guess alone (no F0 to compute)
    factors = []
    for k in range(n):
        wf, ef = _WIDTH[k % len(_WIDTH)], _ETA[k % len(_ETA)]
        if k >= len(_WIDTH):  # beyond the table: a deterministic spread
            rng = np.random.default_rng(k)
            wf, ef = float(np.exp(rng.normal(0, 0.5))), float(np.exp(rng.normal(0, 0.8)))
        factors.append((wf, ef))
    if spec.name == "cook-torrance":
        etas = np.stack([1.0 + (phys["eta"] - 1.0) * ef for _, ef in factors])
        # F0 of every start's eta and of the guess's, in one call
        f0 = np.asarray(f0_from_eta(np.concatenate([etas, phys["eta"][None]])))
    out = []
    for k, (wf, ef) in enumerate(factors):
        p = dict(phys)
        if k == 0:
            pass  # the guess itself
        elif spec.name == "cook-torrance":
            gain = wf * wf * f0[-1] / f0[k]
            p["m"], p["eta"] = phys["m"] * wf, etas[k]
            if spec.coupled:
                p["ks"] = np.clip(phys["ks"] * np.mean(gain), 0.02, 0.98)
            else:
                p["ks"] = phys["ks"] * gain
        elif "shininess" in phys:
            n_new = phys["shininess"] / (wf * wf)
            p["shininess"] = n_new
            p["ks"] = phys["ks"] * (phys["shininess"] + 2.0) / (n_new + 2.0)
        out.append(p)
    return out
