r"""The Oren-Nayar rough diffuse model (Oren & Nayar, SIGGRAPH 1994; REFERENCE §7.1)."""

from __future__ import annotations

import math
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
from jax import Array

from ._models import AbstractBRDF, Geometry, _choice, _per_channel
from ._parameters import Interval, NonNegative, Param, parameter
from ._registry import register_model
from ._terms import oren_nayar

FORMS = ("full", "qualitative")

#: Guess candidates of ``kd`` where it is not linear (the full form), as fractions of the
#: data's own level (:meth:`OrenNayar.guess_grid`).
_KD_LEVELS = (0.6, 0.8, 0.9, 1.0, 1.1, 1.25)


@register_model
class OrenNayar(AbstractBRDF):
    r"""Oren-Nayar 1994 rough diffuse: full (with interreflection) or qualitative; sigma in radians.

    .. math::
        f = \frac{k_d}{\pi}\Big(C_1 + c_p C_2 \tan b + (1 - |c_p|)\,C_3
              \tan\tfrac{a + b}{2}\Big)
          + \frac{0.17\,k_d^2}{\pi}\frac{\sigma^2}{\sigma^2 + 0.13}
            \Big(1 - c_p\big(\tfrac{2b}{\pi}\big)^2\Big)

    (``form="full"``; ``a = max(theta_i, theta_o)``, ``b = min``, ``cp = cos(phi_i -
    phi_o)``), or ``kd/pi (A + B max(0, cp) sin a tan b)`` (``form="qualitative"``); the
    terms are :func:`~brdffit.oren_nayar`'s.

    Args:
        kd: albedo ``rho``, scalar or ``(C,)``, ``>= 0`` (fits: ``[0, 1]``).
        sigma: standard deviation of the facet slope angle in **radians**, scalar, in
            ``[0, pi/2]``. ``sigma = 0`` is Lambert exactly, with a finite gradient.
        form: ``"full"`` (default) or ``"qualitative"``; static.

    Neither form is energy-normalised: the qualitative albedo at normal incidence is
    ``kd A`` (below 1), but the full model with ``kd = 1, sigma = 0.3`` reaches 1.016 at
    80 degrees. The full form is quadratic in ``kd`` (the interreflection term), so ``kd``
    is linear, and solved for in the fit's guess, only in the qualitative form.
    """

    kd: Array = parameter(
        per_channel=True,
        constraint=Interval(0.0, 1.0),
        domain=NonNegative(),
        default=0.5,
        linear=True,
        doc="albedo rho",
    )
    sigma: Array = parameter(
        per_channel=False,
        constraint=Interval(0.0, math.pi / 2),
        default=0.3,
        grid=(0.05, 0.12, 0.2, 0.3, 0.42, 0.55, 0.7, 0.9, 1.2),
        doc="facet slope angle deviation, radians",
    )
    form: str = eqx.field(static=True, default="full")
    name: ClassVar[str] = "oren-nayar"
    channels_independent: ClassVar[bool] = True
    isotropic: ClassVar[bool] = True

    def __check_init__(self):
        _choice(type(self).__name__, "form", self.form, FORMS)

    def parameters(self) -> dict[str, Param]:
        params = super().parameters()
        if self.form == "full":  # not affine in kd: on the guess's grid instead
            kd = params["kd"]
            params["kd"] = Param(**{**kd.__dict__, "linear": False, "grid": _KD_LEVELS})
        return params

    def guess_grid(self, data) -> dict[str, Array]:
        """The declared ``sigma`` grid and, in the full form, ``kd`` around the data's level.

        The level is ``pi`` times the median of ``f`` over the samples with weight (all
        channels): Lambert's albedo of the data, which the candidates scale.
        """
        grid = super().guess_grid(data)
        if self.form == "full":
            values = data["values"]
            used = jnp.broadcast_to(data["weight"] > 0, values.shape)
            level = jnp.pi * jnp.nanmedian(jnp.where(used, values, jnp.nan))
            level = jnp.clip(level, 0.02, 0.8)
            grid["kd"] = level * jnp.asarray(_KD_LEVELS, values.dtype)
        return grid

    def evaluate(self, g: Geometry) -> Array:
        form = self.form

        def channel(shared, kd):
            ci, co, cio = shared
            return oren_nayar(ci, co, cio, kd, self.sigma, form=form)

        return _per_channel(channel, (g.ci, g.co, g.wi_dot_wo), self.kd)


__all__ = ["OrenNayar"]
