r"""The residual vector of a fit, and its fast Jacobian where the channels are independent.

``residual_fn(layout, metric)(v, (template, data))`` returns the flat, scaled
residuals at the flat coordinates ``v``: channel after channel (row ``c n + k`` is
channel ``c`` of sample ``k``), the metric's residual times the sample weight, divided
by ``data["scale"]`` (:func:`data_scale`).

Where the model declares its channels independent (``channels_independent``), channel
``c`` of the residual depends on a per-channel parameter only through its entry ``c``.
The JVP along the indicator of parameter ``a`` (ones on all its coordinates) is then
exactly each channel's non-zero column ``q_a``, of shape ``(C, n)``, and
``J t = sum_a q_a t[index[a]]``: ``A`` forward products instead of ``p`` (4 instead of
8 for a three-channel Cook-Torrance). The JVP rule forms ``q`` once per linearisation;
:func:`~brdffit.fit._normal.channel_normal` forms the normal equations from it. A
model that does not declare it is differentiated by plain forward mode.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from .._albedo import albedo
from ._layout import Layout
from ._metrics import residual, transform_data
from ._normal import indicators


def model_values(model, data):
    """``f`` at the data's directions, channel-major ``(C, n)``."""
    return model(data["wi"], data["wo"]).T


#: ``fit(energy="conserve")``: view angles (degrees) at which the albedo is held at 1,
#: the quadrature's size there, and the weight of a penalty row against the data's.
ENERGY_ANGLES_DEG = (0.0, 40.0, 70.0, 85.0)
_ENERGY_RULE = 24
_ENERGY_WEIGHT = 1e3


def residual_fn(layout: Layout, metric: str, energy: str = "free"):
    """``fn(v, (template, data))``: the flat scaled residuals (see the module docstring).

    With ``energy="conserve"`` each channel's residuals end in one row per angle of
    :data:`ENERGY_ANGLES_DEG`: ``1e3 sqrt(n) max(0, a - 1)`` for the directional albedo
    ``a`` there (:func:`brdffit.albedo`), zero while the albedo is at most 1. Against
    data residuals of RMS 1 this holds the albedo within about 1e-5 of 1 where the data
    would take it above. A channel's albedo depends on that channel's parameters only,
    so the rows keep the channels independent.
    """

    def channels(v, args):
        template, data = args
        model = layout.model(v, template)
        f = model_values(model, data)
        r = residual(metric, f, data["values"], data["wi"][:, 2], data["weight"], channel_axis=0)
        r = r / data["scale"]
        if energy == "conserve":
            angles = jnp.deg2rad(jnp.asarray(ENERGY_ANGLES_DEG, r.dtype))
            a = albedo(model, angles, n=_ENERGY_RULE).T  # (C, V)
            weight = _ENERGY_WEIGHT * jnp.sqrt(jnp.sum(data["weight"] > 0).astype(r.dtype))
            excess = jnp.broadcast_to(jnp.maximum(a - 1.0, 0.0), (r.shape[0], a.shape[1]))
            r = jnp.concatenate([r, weight * excess], axis=1)
        return r

    if not layout.independent:
        return lambda v, args: channels(v, args).reshape(-1)

    index = layout.channel_index()  # (A, C)
    indicator = indicators(index, layout.size)

    @jax.custom_jvp
    def fn(v, args):
        return channels(v, args).reshape(-1)

    @fn.defjvp
    def _jvp(primals, tangents):
        v, args = primals
        t, _ = tangents  # the data and the template are never differentiated
        ones = jnp.asarray(indicator, v.dtype)
        r, q = jax.vmap(
            lambda e: jax.jvp(lambda v_: channels(v_, args), (v,), (e,)), out_axes=(None, 0)
        )(ones)  # r (C, n), q (A, C, n)
        # sum_a q_a t[index[a]] written out: as a contraction over a, XLA's CPU backend
        # emitted a slow reduction (a per-channel parameter's coordinates are consecutive,
        # a shared one's repeated)
        out = sum(q[a] * t[c[0] : c[-1] + 1, None] for a, c in enumerate(index))
        return r.reshape(-1), out.reshape(-1)

    return fn


def data_scale(metric: str, data: dict):
    """RMS of the metric's image of the data, over samples with weight (jittable).

    Residuals are divided by it: the solution and both covariance forms are invariant
    to it, and it makes the absolute tolerance ``atol`` relative to the data.
    """
    img = transform_data(metric, data["values"].T, data["wi"][:, 2]) * data["weight"][:, None]
    used = (data["weight"] > 0)[:, None]
    ms = jnp.sum(jnp.where(used, img * img, 0.0)) / jnp.maximum(jnp.sum(used, dtype=img.dtype), 1)
    return jnp.where(ms > 0, jnp.sqrt(ms), 1.0)


def with_scale(metric: str, fn):
    """``fn(..., data)`` called with ``data["scale"]`` (:func:`data_scale`) added."""

    @functools.wraps(fn)
    def wrapped(*args):
        *rest, data = args
        return fn(*rest, {**data, "scale": data_scale(metric, data)})

    return wrapped
