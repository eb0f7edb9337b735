r"""Residual metrics: how a model value ``f`` is compared with a measured ``f_ref``.

Every metric returns one residual per sample and channel; the solver minimises
the sum of their squares. ``cos_i = cos theta_i`` (local frame). ``f`` and
``f_ref`` are BRDF values in sr^-1 **without** the cosine factor.

====================  ==============================================================
``"l2"``              ``f - f_ref``  (sr^-1)
``"cosine-weighted"`` ``(f - f_ref) cos_i``  (Ngan et al. 2005, as in bbm)
``"log"``             ``log(1 + f cos_i) - log(1 + f_ref cos_i)``  (Löw et al. 2012)
``"cube-root"``       ``cbrt(f) - cbrt(f_ref)``, sign-preserving  (sr^-1/3)
``"lightness"``       ``cbrt(f cos_i) - cbrt(f_ref cos_i)``, sign-preserving  (sr^-1/3)
====================  ==============================================================

``lightness`` compares the cube roots of the reflected radiance under unit irradiance,
``f cos_i``: CIELAB's lightness is ``L* = 116 (Y/Y_n)^{1/3} - 16`` (above ``Y/Y_n =
0.009``), so its residual is proportional to the ``L*`` error of a rendering at any
exposure (a cube root turns a scale into a constant factor), and each channel's to its
share of the colour error.

The optional per-sample weights multiply the residual (so the squared error is
weighted by ``w^2``). Measured tables hold small negative values (noise around 0):
all metrics accept them. ``log`` requires ``f_ref cos_i > -1``; ``cube-root`` is
odd-symmetric (``cbrt(-x) = -cbrt(x)``) and linear within ``|x| < eps^1.5`` so its
gradient stays finite at 0.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from .._safe import eps, float_dtype

#: Metric names (``fit(metric=...)``, ``--metric``); the table above defines each.
METRICS = ("l2", "cosine-weighted", "log", "cube-root", "lightness")

#: Units of each metric's residual, for reports.
UNITS = {
    "l2": "sr^-1",
    "cosine-weighted": "sr^-1",
    "log": "log units",
    "cube-root": "sr^-1/3",
    "lightness": "sr^-1/3",
}


def check_metric(metric: str) -> str:
    if metric not in METRICS:
        options = ", ".join(repr(m) for m in METRICS)
        raise ValueError(f"`fit(metric=...)` must be one of {options}, got {metric!r}.")
    return metric


def signed_cbrt(x: ArrayLike) -> Array:
    r"""Sign-preserving cube root with a finite gradient at 0.

    ``sign(x) |x|^{1/3}`` for ``|x| >= t``; the chord ``x t^{-2/3}`` below, with
    ``t = eps^{3/2}`` of the dtype (continuous at ``|x| = t``). It departs from the
    true cube root only for ``|x| < t`` (2e-24 in float64, 4e-11 in float32), by
    less than ``t^{1/3} = sqrt(eps)``.
    """
    x = jnp.asarray(x)
    t = eps(float_dtype(x)) ** 1.5
    big = jnp.abs(x) >= t
    x_safe = jnp.where(big, x, t)
    return jnp.where(big, jnp.cbrt(x_safe), x * t ** (-2.0 / 3.0))


def _transform(metric: str, f: Array, cos_i: Array) -> Array:
    """The metric's image of ``f`` so that residual = image(f) - image(f_ref)."""
    if metric == "l2":
        return f
    if metric == "cosine-weighted":
        return f * cos_i
    if metric == "log":
        # log(1 + f cos_i) for f cos_i > -1; double-where keeps the discarded branch finite
        a = f * cos_i
        ok = a > -1.0
        return jnp.where(ok, jnp.log1p(jnp.where(ok, a, 0.0)), -jnp.inf)
    if metric == "cube-root":
        return signed_cbrt(f)
    if metric == "lightness":
        return signed_cbrt(f * cos_i)
    raise ValueError(check_metric(metric))


def residual(
    metric: str,
    f: ArrayLike,
    f_ref: ArrayLike,
    cos_i: ArrayLike,
    weight: ArrayLike | None = None,
    *,
    channel_axis: int = -1,
) -> Array:
    """Residuals ``(N, C)`` of model values ``f`` against ``f_ref`` (both ``(N, C)``, sr^-1).

    Args:
        metric: one of :data:`METRICS`.
        f, f_ref: BRDF values without the cosine, ``(N, C)``, or ``(C, N)`` with
            ``channel_axis=0``.
        cos_i: ``cos theta_i`` per sample, ``(N,)``.
        weight: optional ``(N,)`` factor multiplying every residual of a sample.
        channel_axis: the channel axis of ``f`` and ``f_ref`` (and of the result).
    """
    cos_i = jnp.expand_dims(jnp.asarray(cos_i), channel_axis)
    f, f_ref = jnp.asarray(f), jnp.asarray(f_ref)
    r = _transform(metric, f, cos_i) - _transform(metric, f_ref, cos_i)
    if weight is not None:
        r = r * jnp.expand_dims(jnp.asarray(weight), channel_axis)
    return r


def transform_data(metric: str, f_ref: ArrayLike, cos_i: ArrayLike) -> Array:
    """The metric's image of measured values (used for scaling and validity checks)."""
    return _transform(metric, jnp.asarray(f_ref), jnp.asarray(cos_i)[..., None])
