r"""The ABC model of Löw, Kronander, Ynnerman & Unger (TOG 2012; REFERENCE §7.6)."""

from __future__ import annotations

import csv
from importlib import resources
from typing import ClassVar

import numpy as np
from jax import Array

from ._models import _INV_PI, AbstractBRDF, Geometry, _per_channel
from ._parameters import IorFromF0, NonNegative, Positive, parameter
from ._registry import register_model
from ._terms import abc_d, fresnel_dielectric, vcavity_g

#: Normal-incidence reflectances of the guess's ``ior`` candidates (published fits: 0.008-0.96).
_IOR_F0 = (0.02, 0.05, 0.1, 0.3, 0.7)


@register_model
class ABC(AbstractBRDF):
    r"""The ABC model (Löw et al. 2012): Lambert plus a V-cavity lobe, D = A/(1 + B(1 - cos))^C.

    .. math::
        f = \frac{k_d}{\pi}
          + \frac{F(\omega_i\cdot h; \eta)\, D(\theta_h)\, G}{\pi \cos\theta_i \cos\theta_o},
        \qquad D = \frac{A}{(1 + B (1 - \cos\theta_h))^C}

    with §2's dielectric ``F`` (:func:`~brdffit.fresnel_dielectric`), the V-cavity ``G``
    (:func:`~brdffit.vcavity_g`) and :func:`~brdffit.abc_d`. The ``pi`` (not 4) in the
    denominator is how the published fits are evaluated (dj_brdf's ``abc``).

    Args:
        kd: diffuse albedo ``kD``, scalar or ``(C,)``, ``>= 0``.
        a: the lobe's peak ``A``, scalar or ``(C,)``, ``>= 0``: it carries the lobe's scale,
            so ``D`` is not normalised (published fits reach 5.7e3).
        b: the inverse width ``B >= 0``, shared (published fits reach 3e6).
        c: the tail exponent ``C >= 0``, shared; ``C -> 0`` makes ``D`` the constant ``A``.
        ior: relative index of refraction, shared, ``> 0`` (fits: above 1, through ``F0``).

    Not energy-normalised: nothing bounds the albedo (``A`` is free). ``f`` is affine in
    ``kd`` and ``a`` jointly; the fit's guess solves for them on a grid over ``b``, ``c``
    and ``ior``. The V-cavity ``G`` leaves ``1/(cos_i cos_o)`` growing at grazing angles.
    """

    kd: Array = parameter(
        per_channel=True,
        constraint=NonNegative(),
        default=0.1,
        linear=True,
        doc="diffuse albedo kD",
    )
    a: Array = parameter(
        per_channel=True,
        constraint=NonNegative(),
        default=1.0,
        linear=True,
        doc="lobe peak A (the lobe's scale)",
    )
    b: Array = parameter(
        per_channel=False,
        constraint=Positive(),
        domain=NonNegative(),
        default=100.0,
        grid=tuple(float(x) for x in np.geomspace(10.0, 1e7, 13)),
        doc="inverse lobe width B",
    )
    c: Array = parameter(
        per_channel=False,
        constraint=Positive(),
        domain=NonNegative(),
        default=1.0,
        grid=(0.2, 0.45, 0.8, 1.2, 1.8),
        doc="tail exponent C",
    )
    ior: Array = parameter(
        per_channel=False,
        constraint=IorFromF0(1e-4, 0.995),
        domain=Positive(),
        default=1.5,
        grid=tuple((1.0 + np.sqrt(f)) / (1.0 - np.sqrt(f)) for f in _IOR_F0),
        may_be_per_channel=True,
        doc="relative index of refraction (fitted through F0)",
    )
    name: ClassVar[str] = "abc"
    channels_independent: ClassVar[bool] = True
    isotropic: ClassVar[bool] = True

    @classmethod
    def low2012(cls) -> dict[str, ABC]:
        """The published fits of the 16 development MERL materials (Löw et al. 2012), by name.

        From ``brdffit/data/low2012_abc_dev16.csv`` (dj_brdf's ``abc::s_data``, values
        unchanged): ``kD`` and ``A`` per channel, ``B``, ``C`` and ``ior`` shared, in this
        model's form exactly (dj_brdf evaluates them as :meth:`evaluate` does).
        """
        text = resources.files("brdffit").joinpath("data", "low2012_abc_dev16.csv").read_text()
        out = {}
        for row in csv.DictReader(text.splitlines()):
            out[row["name"]] = cls(
                kd=np.array([float(row[f"kD_{c}"]) for c in "rgb"]),
                a=np.array([float(row[f"A_{c}"]) for c in "rgb"]),
                b=float(row["B"]),
                c=float(row["C"]),
                ior=float(row["ior"]),
            )
        return out

    def evaluate(self, g: Geometry) -> Array:
        # D without A, V-cavity shadowing/masking and the pi ci co denominator, shared
        shape = abc_d(g.hz, 1.0, self.b, self.c)
        gv = vcavity_g(g.hz, g.ci, g.co, g.hd)
        lobe = shape * gv * _INV_PI / (g.ci_safe * g.co_safe)

        def channel(shared, kd, a, ior):
            lobe, cos_d = shared
            return kd * _INV_PI + a * fresnel_dielectric(cos_d, ior) * lobe

        return _per_channel(channel, (lobe, g.hd), self.kd, self.a, self.ior)


__all__ = ["ABC"]
