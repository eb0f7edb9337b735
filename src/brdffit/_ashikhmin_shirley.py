r"""The isotropic Ashikhmin-Shirley model (Ashikhmin & Shirley, JGT 2000; REFERENCE §7.2)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from jax import Array

from ._models import AbstractBRDF, Geometry, _per_channel
from ._parameters import Interval, NonNegative, Positive, parameter
from ._registry import register_model
from ._terms import ashikhmin_shirley_diffuse, ashikhmin_shirley_specular


@register_model
class AshikhminShirley(AbstractBRDF):
    r"""Ashikhmin-Shirley 2000, isotropic: a normalised lobe (Schlick Rs) and a coupled diffuse Rd.

    .. math::
        f = \frac{n + 1}{8\pi}
            \frac{\cos^n\theta_h\, F(\omega_o\cdot h)}{(\omega_o\cdot h)\max(c_i, c_o)}
          + \frac{28 R_d}{23\pi}(1 - R_s)
            \Big(1 - \big(1 - \tfrac{c_i}{2}\big)^5\Big)
            \Big(1 - \big(1 - \tfrac{c_o}{2}\big)^5\Big),

    with Schlick's ``F = Rs + (1 - Rs)(1 - wo.h)^5`` (:func:`~brdffit.ashikhmin_shirley_specular`,
    :func:`~brdffit.ashikhmin_shirley_diffuse`).

    Args:
        rd: diffuse reflectance ``Rd``, scalar or ``(C,)``, in ``[0, 1]``.
        rs: specular reflectance at normal incidence ``Rs``, scalar or ``(C,)``, in ``[0, 1]``.
        n: the lobe exponent, scalar, ``>= 0`` (1 to 1e5 tested).

    Reciprocal and finite. The diffuse albedo is ``Rd (1 - Rs)(1 - (1 - ci/2)^5)``; with
    ``Rs = 1`` the lobe's albedo at normal incidence is 0.70 (``n = 10``) and 0.96 (``n =
    100``), so the model conserves energy in the range tested (``tests/test_family.py``).
    The gradient is not smooth where ``ci = co`` (the max). ``f`` is affine in ``Rd`` alone:
    ``Rs`` scales the lobe and ``1 - Rs`` the diffuse term.
    """

    rd: Array = parameter(
        per_channel=True,
        constraint=Interval(0.0, 1.0),
        default=0.5,
        linear=True,
        doc="diffuse reflectance Rd",
    )
    rs: Array = parameter(
        per_channel=True,
        constraint=Interval(0.0, 1.0),
        default=0.05,
        grid=(0.01, 0.03, 0.06, 0.12, 0.25, 0.5, 0.8, 0.97),
        doc="specular reflectance at normal incidence Rs",
    )
    n: Array = parameter(
        per_channel=False,
        constraint=Positive(),
        domain=NonNegative(),
        default=100.0,
        grid=tuple(float(x) for x in np.geomspace(1.0, 1e5, 16)),
        doc="lobe exponent n",
    )
    name: ClassVar[str] = "ashikhmin-shirley"
    channels_independent: ClassVar[bool] = True
    isotropic: ClassVar[bool] = True

    def evaluate(self, g: Geometry) -> Array:
        n = self.n

        def channel(shared, rd, rs):
            ch, cd, ci, co = shared
            spec = ashikhmin_shirley_specular(ch, cd, ci, co, n, rs)  # normalised lobe
            return spec + ashikhmin_shirley_diffuse(ci, co, rd, rs)  # coupled diffuse

        return _per_channel(channel, (g.hz, g.hd, g.ci, g.co), self.rd, self.rs)


__all__ = ["AshikhminShirley"]
