r"""``albedo``: directional albedo against ``theta_i``, with the energy bound at 1.

.. math:: a(\theta_i) = \int_{H^2} f(\omega_i, \omega_o) \cos\theta_o \, d\omega_o,

the fraction of the light arriving from ``theta_i`` that leaves in any direction,
computed by :func:`brdffit.albedo`'s half-vector quadrature with the roles of ``wi`` and
``wo`` exchanged (for a reciprocal model the two are the same; a measured RGL table is
not reciprocal, and this is the integral over the viewer). An energy-conserving
material stays at or below 1.

Scattered samples are not drawn: they do not cover the hemisphere, so their integral
is not defined.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._albedo import albedo as directional_albedo
from ._slice import Curve
from ._sources import (
    as_sources,
    broadcast_channels,
    channels_of,
    describe,
    material_of,
    n_channels_of,
)
from ._style import DEG, LINE_STYLES, curve_colour, finish, new_figure, pick_channels, title_of

#: Light elevations of the curve, degrees.
THETA_I = np.linspace(0.0, 89.0, 90)
#: The quadrature's size (``2 n^2`` nodes per angle; see :func:`brdffit.albedo`).
RULE_N = 64


@dataclass
class AlbedoData:
    """What :func:`albedo` draws (``fig.plot_data``): one :class:`~brdffit.plot.Curve` per
    model or table, ``x = theta_i`` (degrees), ``y`` the albedo ``(V, C)`` (unitless)."""

    curves: list[Curve] = field(default_factory=list)
    channels: tuple = ()
    drawn: list[int] = field(default_factory=list)
    title: str = ""


@eqx.filter_jit
def _albedo_over_wo(brdf, angles, n):
    """:func:`brdffit.albedo` of ``f`` with its arguments exchanged: the integral over ``wo``."""
    return directional_albedo(lambda wi, wo: brdf(wo, wi), angles, n=n)


def albedo_data(*sources, theta_i=None, channel=None, labels=None, n: int = RULE_N):
    """The :class:`AlbedoData` :func:`albedo` draws; ``theta_i`` in degrees (default 0..89)."""
    srcs = as_sources(sources, labels)
    brdfs = [s for s in srcs if s.brdf is not None]
    if not brdfs:
        raise ValueError("albedo: needs a model or a table; scattered samples have no integral.")
    x = THETA_I if theta_i is None else np.atleast_1d(np.asarray(theta_i, np.float64))
    if np.any(~np.isfinite(x)) or np.any((x < 0) | (x >= 90)):
        raise ValueError(f"theta_i must lie in [0, 90) degrees, got {x.tolist()}.")
    n_ch = n_channels_of(brdfs, (np.array([[0.0, 0.0, 1.0]]),) * 2)
    channels = channels_of(srcs, n_ch)
    data = AlbedoData(channels=channels, drawn=pick_channels(channels, channel))
    data.title = title_of(material_of(srcs), describe(brdfs))
    angles = jnp.asarray(np.radians(x), jnp.result_type(float))
    for s in brdfs:
        a = np.asarray(_albedo_over_wo(s.brdf, angles, int(n)), np.float64)
        data.curves.append(Curve(s.label, x, broadcast_channels(a, n_ch), s.measured))
    return data


def albedo(*sources, theta_i=None, channel=None, labels=None, title=None, out=None, fig=None):
    """Directional albedo against ``theta_i`` of each model and table, and the bound at 1.

    Arguments as :func:`~brdffit.plot.slice` (``theta_i``: the curve's angles, default
    0° to 89°). Returns the Figure; ``fig.plot_data`` is the :class:`AlbedoData` drawn.
    """
    data = albedo_data(*sources, theta_i=theta_i, channel=channel, labels=labels)
    fig = new_figure((5.2, 3.6), fig)
    ax = fig.subplots()
    colour = curve_colour(data.channels, data.drawn, len(data.curves))
    for j, c in enumerate(data.curves):
        for ch in data.drawn:
            name = f"{c.label} ({data.channels[ch]})" if len(data.drawn) > 1 else c.label
            ax.plot(
                c.x,
                c.y[:, ch],
                color=colour(j, ch),
                ls=LINE_STYLES[j % len(LINE_STYLES)],
                lw=1.3,
                label=name,
            )
    ax.axhline(1.0, color="0.3", lw=0.8, ls="--", label="energy bound")
    top = max(1.1, max(float(np.nanmax(c.y[:, data.drawn])) for c in data.curves) * 1.05)
    ax.set_ylim(0.0, top)
    ax.set_xlim(0, 90)
    ax.set_xlabel(f"θi ({DEG})")
    ax.set_ylabel("directional albedo (unitless)")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(title or data.title, fontsize=10)
    return finish(fig, out, data)


__all__ = ["AlbedoData", "albedo", "albedo_data"]
