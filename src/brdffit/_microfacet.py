r"""Microfacet models with any D x G x F: :class:`Microfacet`, :class:`GGX`, :class:`GGXConductor`.

.. math::
    f = \frac{k_d}{\pi} + k_s \frac{F(\omega_o\cdot h)\, D(h)\, G(\omega_i, \omega_o)}
                              {4 \cos\theta_i \cos\theta_o}

(REFERENCE §7.3), returned without the cosine factor. The terms are the kernels of
:mod:`brdffit._terms`, chosen by static options (the branches not chosen are not traced):

- D: ``"beckmann"`` (:func:`~brdffit.beckmann_d`), ``"ggx"`` (:func:`~brdffit.ggx_d`) or
  ``"phong"`` (:func:`~brdffit.phong_d` with the shininess ``max(2/alpha^2 - 2, 0)``,
  Walter et al. 2007, as :class:`~brdffit.CookTorrance` does);
- G: ``"vcavity"`` (:func:`~brdffit.vcavity_g`), ``"smith-separable"``
  (:func:`~brdffit.smith_g_separable`) or ``"smith-height-correlated"``
  (:func:`~brdffit.smith_g_height_correlated`), the Smith forms with the distribution's own
  G1: GGX's for ``"ggx"``, Beckmann's for ``"beckmann"`` and for ``"phong"`` (Walter et al.
  use it for both), exact or Walter's rational fit (``g1="walter"``, Mitsuba 3's). Beckmann's
  G1 is not the Phong distribution's own, so ``"phong"`` with a Smith G is not strictly
  energy-conserving (albedo 1.005 at 88 degrees for ``alpha = 0.3``, F = 1; tests/test_family.py);
- F: ``"dielectric"`` (real ``eta``, :func:`~brdffit.fresnel_dielectric`), ``"schlick"``
  (``f0`` per channel, :func:`~brdffit.fresnel_schlick`) or ``"conductor"`` (``eta`` and
  ``k`` per channel, :func:`~brdffit.fresnel_conductor`, exact and unpolarised).

``alpha`` is clamped at ``1e-4`` where the model is evaluated, as Mitsuba 3 clamps it when a
BSDF is built (a fitted value never goes below the fit range's floor, ``1e-3``).

The named models fix the options, so their JSON holds parameters only:

- ``ggx``: Lambert plus a GGX, height-correlated Smith, dielectric lobe (``kd, ks, alpha,
  eta``), the lobe of pbrt-v4's ``dielectric``-coated materials and glTF's (REFERENCE §8);
- ``ggx-conductor``: exactly Mitsuba 3's ``roughconductor`` with ``distribution="ggx"``:
  no diffuse term, no scale, separable Smith (REFERENCE §8.1), ``alpha`` shared and ``eta``,
  ``k`` per channel, named as Mitsuba names them.
"""

from __future__ import annotations

import functools
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from ._models import (
    _INV_PI,
    KS_MAX,
    M_FLOOR,
    AbstractBRDF,
    Geometry,
    _choice,
    _eta_grid,
    _per_channel,
)
from ._parameters import (
    Interval,
    IorFromF0,
    NonNegative,
    Param,
    Positive,
    declared,
    parameter,
    show,
)
from ._registry import register_model
from ._terms import (
    beckmann_d,
    fresnel_conductor,
    fresnel_dielectric,
    fresnel_schlick,
    ggx_d,
    phong_d,
    smith_g_height_correlated,
    smith_g_separable,
    vcavity_g,
)

#: Roughness floor where a microfacet model is evaluated (Mitsuba 3 clamps ``alpha`` at it).
ALPHA_MIN = 1e-4

DISTRIBUTIONS = ("beckmann", "ggx", "phong")
SHADOWING = ("vcavity", "smith-separable", "smith-height-correlated")
FRESNELS = ("dielectric", "schlick", "conductor")
G1_FORMS = ("exact", "walter")

#: Guess grids of the conductor's index: real part and extinction, shared candidates that the
#: solver then moves per channel (measured metals: n 0.05-3, k 1-8 in the visible).
_N_GRID = (0.1, 0.3, 1.0, 2.5)
_K_GRID = (0.7, 2.0, 3.5, 6.0)
_F0_GRID = (0.02, 0.04, 0.1, 0.25, 0.5, 0.8, 0.95)


# -- declarations ---------------------------------------------------------------------------


def _kd():
    return parameter(
        per_channel=True,
        constraint=Interval(0.0, 1.0),
        domain=NonNegative(),
        default=0.5,
        linear=True,
        doc="diffuse albedo (Lambert)",
    )


def _ks():
    return parameter(
        per_channel=True,
        constraint=Interval(0.0, KS_MAX),
        domain=NonNegative(),
        default=1.0,
        linear=True,
        doc="specular weight",
    )


def _alpha():
    return parameter(
        per_channel=False,
        constraint=Interval(M_FLOOR, 2.0),
        domain=Positive(),
        default=0.2,
        grid=tuple(float(x) for x in np.geomspace(0.002, 1.0, 14)),
        doc="microfacet roughness alpha (Beckmann: RMS slope)",
    )


def _eta_dielectric(domain=None):
    return parameter(
        per_channel=False,
        constraint=IorFromF0(1e-4, 0.995),
        domain=domain or Positive(),
        default=1.5,
        grid=_eta_grid(),
        may_be_per_channel=True,
        doc="relative index of refraction (fitted through F0)",
    )


def _eta_conductor():
    return parameter(
        per_channel=True,
        constraint=Positive(),
        domain=NonNegative(),
        default=0.5,
        grid=_N_GRID,
        doc="real part n of the complex index n + ik",
    )


def _k():
    return parameter(
        per_channel=True,
        constraint=NonNegative(),
        default=3.0,
        grid=_K_GRID,
        doc="extinction coefficient k of the complex index n + ik",
    )


def _f0():
    return parameter(
        per_channel=True,
        constraint=Interval(0.0, 1.0),
        default=0.04,
        grid=_F0_GRID,
        doc="normal-incidence reflectance F0 (Schlick)",
    )


class _Declarations(eqx.Module):
    """Holder of the per-option declarations of :class:`Microfacet` (never evaluated)."""

    kd: Array = _kd()
    ks: Array = _ks()
    alpha: Array = _alpha()
    eta: Array = _eta_dielectric()
    eta_conductor: Array = _eta_conductor()
    k: Array = _k()
    f0: Array = _f0()


@functools.cache
def _declaration(name: str, fresnel: str) -> Param:
    params = {p.name: p for p in declared(_Declarations)}
    if name == "eta" and fresnel == "conductor":
        p = params["eta_conductor"]
        return Param(**{**p.__dict__, "name": "eta"})
    return params[name]


#: The Fresnel term's parameters, by option.
_FRESNEL_PARAMS = {"dielectric": ("eta",), "schlick": ("f0",), "conductor": ("eta", "k")}


# -- the shared lobe ------------------------------------------------------------------------


class _MicrofacetLobe(AbstractBRDF):
    """``kd/pi + ks F D G / (4 ci co)`` from the options ``distribution``, ``shadowing``,
    ``fresnel`` and ``g1`` (fields or class constants of the subclass).

    A subclass without ``kd`` has no diffuse term; one without ``ks`` has scale 1.
    """

    channels_independent: ClassVar[bool] = True
    isotropic: ClassVar[bool] = True

    def __check_init__(self):
        api = type(self).__name__
        _choice(api, "distribution", self.distribution, DISTRIBUTIONS)
        _choice(api, "shadowing", self.shadowing, SHADOWING)
        _choice(api, "fresnel", self.fresnel, FRESNELS)
        _choice(api, "g1", self.g1, G1_FORMS)

    def _specular(self, g: Geometry) -> Array:
        """``D G / (4 ci co)``, shared by the channels."""
        alpha = jnp.maximum(self.alpha, ALPHA_MIN)  # Mitsuba's clamp: D stays finite
        if self.distribution == "ggx":
            d = ggx_d(g.hz, alpha)
        elif self.distribution == "beckmann":
            d = beckmann_d(g.hz, alpha)
        else:  # the Phong cosine at the Beckmann-equivalent shininess (Walter et al. 2007)
            d = phong_d(g.hz, jnp.maximum(2.0 / (alpha * alpha) - 2.0, 0.0))
        if self.shadowing == "vcavity":  # V-cavity shadowing/masking
            gv = vcavity_g(g.hz, g.ci, g.co, g.hd)
        else:  # Smith, with the distribution's own masking function G1
            kind = "ggx" if self.distribution == "ggx" else "beckmann"
            if kind == "beckmann" and self.g1 == "walter":
                kind = "beckmann-walter"
            smith = (
                smith_g_separable
                if self.shadowing == "smith-separable"
                else smith_g_height_correlated
            )
            gv = smith(g.ci, g.co, g.hd, alpha, distribution=kind)
        return d * gv / (4.0 * g.ci_safe * g.co_safe)

    def _fresnel_term(self, cos_d: Array, *p: Array) -> Array:
        if self.fresnel == "dielectric":
            return fresnel_dielectric(cos_d, p[0])
        if self.fresnel == "schlick":
            return fresnel_schlick(cos_d, p[0])
        return fresnel_conductor(cos_d, p[0], p[1])

    def _weights(self) -> tuple[Array | None, Array | None]:
        """``(kd, ks)``, each ``None`` where the model has no such term."""
        return getattr(self, "kd", None), getattr(self, "ks", None)

    def evaluate(self, g: Geometry) -> Array:
        kd, ks = self._weights()
        fresnel_params = tuple(getattr(self, n) for n in _FRESNEL_PARAMS[self.fresnel])
        has_kd, has_ks = kd is not None, ks is not None
        params = tuple(p for p in (kd, ks) if p is not None) + fresnel_params

        def channel(shared, *p):
            spec, cos_d = shared
            at = 0
            out = 0.0
            if has_kd:
                out = p[0] * _INV_PI  # Lambertian diffuse
                at = 1
            scale = 1.0
            if has_ks:
                scale = p[at]
                at += 1
            return out + scale * self._fresnel_term(cos_d, *p[at:]) * spec  # F per channel

        # a conductor's Fresnel term is the heavy part: mapped, not unrolled, over channels
        unroll = self.fresnel != "conductor"
        return _per_channel(channel, (self._specular(g), g.hd), *params, unroll=unroll)


# -- the general model ----------------------------------------------------------------------


@register_model
class Microfacet(_MicrofacetLobe):
    r"""Lambert plus a microfacet lobe with any D x G x F, chosen by static options.

    .. math::
        f = \frac{k_d}{\pi} + k_s \frac{F\, D\, G}{4 \cos\theta_i \cos\theta_o}

    Args:
        kd: diffuse albedo, scalar or ``(C,)``, ``>= 0`` (fits: ``[0, 1]``); only with
            ``diffuse=True``.
        ks: specular weight, scalar or ``(C,)``, ``>= 0`` (fits: ``[0, 4/pi]``).
        alpha: roughness, scalar, ``> 0`` (fits: ``[1e-3, 2]``; evaluated at least ``1e-4``).
        eta: with ``fresnel="dielectric"``, the relative index ``> 0``, shared (or ``(C,)``),
            fitted above 1 through ``F0``; with ``"conductor"``, the real part ``n >= 0`` of
            the complex index, per channel.
        k: with ``fresnel="conductor"`` only: the extinction coefficient ``>= 0``, per channel.
        f0: with ``fresnel="schlick"`` only: the normal-incidence reflectance in ``[0, 1]``,
            per channel.
        distribution: ``"beckmann"``, ``"ggx"`` (default) or ``"phong"``.
        shadowing: ``"vcavity"``, ``"smith-separable"`` or ``"smith-height-correlated"``
            (default).
        fresnel: ``"dielectric"`` (default), ``"schlick"`` or ``"conductor"``.
        diffuse: whether the model has the Lambert term ``kd`` (default ``True``).
        g1: the Beckmann and Phong Smith G1: ``"exact"`` (default) or ``"walter"`` (Walter et
            al.'s rational fit, Mitsuba 3's); GGX's G1 is exact either way.

    Every option is static. The parameters are those the options use (:meth:`parameters`);
    giving one the options do not use raises ``ValueError``. With ``"beckmann"``,
    ``"vcavity"``, ``"dielectric"`` and the diffuse term it is :class:`CookTorrance`.
    """

    kd: Array | None = _kd()
    ks: Array = _ks()
    alpha: Array = _alpha()
    eta: Array | None = _eta_dielectric(domain=NonNegative())
    k: Array | None = _k()
    f0: Array | None = _f0()
    distribution: str = eqx.field(static=True, default="ggx")
    shadowing: str = eqx.field(static=True, default="smith-height-correlated")
    fresnel: str = eqx.field(static=True, default="dielectric")
    diffuse: bool = eqx.field(static=True, default=True)
    g1: str = eqx.field(static=True, default="exact")
    name: ClassVar[str] = "microfacet"

    def __init__(
        self,
        kd=None,
        ks=None,
        alpha=None,
        eta=None,
        k=None,
        f0=None,
        *,
        distribution: str = "ggx",
        shadowing: str = "smith-height-correlated",
        fresnel: str = "dielectric",
        diffuse: bool = True,
        g1: str = "exact",
    ):
        self.distribution = distribution
        self.shadowing = shadowing
        self.fresnel = fresnel
        self.diffuse = bool(diffuse)
        self.g1 = g1
        given = {"kd": kd, "ks": ks, "alpha": alpha, "eta": eta, "k": k, "f0": f0}
        active = _active(fresnel, self.diffuse)
        for name, value in given.items():
            if name in active:
                value = _declaration(name, fresnel).default if value is None else value
            elif value is not None:
                raise ValueError(
                    f"`Microfacet({name})` is not a parameter with fresnel={fresnel!r}, "
                    f"diffuse={self.diffuse}; its parameters are {', '.join(active)}."
                )
            setattr(self, name, value)

    def __check_init__(self):
        if self.fresnel in FRESNELS:
            for name in _active(self.fresnel, self.diffuse):
                p = _declaration(name, self.fresnel)
                value = getattr(self, name)
                if isinstance(value, jax.core.Tracer):  # values inside transformations
                    continue
                if not np.all(p.admits(np.asarray(value, np.float64))):
                    raise ValueError(
                        f"`Microfacet({name})` with fresnel={self.fresnel!r} must be "
                        f"{p.describe_domain()}, got {show(value)}."
                    )

    def parameters(self) -> dict[str, Param]:
        return {n: _declaration(n, self.fresnel) for n in _active(self.fresnel, self.diffuse)}

    def get(self, name: str):
        if name not in _active(self.fresnel, self.diffuse):
            raise KeyError(f"Microfacet with fresnel={self.fresnel!r} has no parameter {name!r}")
        return getattr(self, name)

    def values(self) -> dict[str, np.ndarray]:
        active = _active(self.fresnel, self.diffuse)
        return {n: np.asarray(getattr(self, n), np.float64) for n in active}


@functools.cache
def _active(fresnel: str, diffuse: bool) -> tuple[str, ...]:
    """The parameters :class:`Microfacet` uses with these options, in order."""
    if fresnel not in _FRESNEL_PARAMS:
        allowed = " or ".join(repr(a) for a in FRESNELS)
        raise ValueError(f"`Microfacet(fresnel=...)` must be {allowed}, got {fresnel!r}.")
    return (("kd",) if diffuse else ()) + ("ks", "alpha") + _FRESNEL_PARAMS[fresnel]


# -- the named models -----------------------------------------------------------------------


@register_model
class GGX(_MicrofacetLobe):
    r"""Lambert plus a GGX lobe with height-correlated Smith G and dielectric Fresnel.

    .. math::
        f = \frac{k_d}{\pi}
          + k_s \frac{F(\omega_o\cdot h; \eta)\, D_{GGX}(h; \alpha)\, G_2(\omega_i, \omega_o)}
                     {4 \cos\theta_i \cos\theta_o},
        \qquad G_2 = \frac{1}{1 + \Lambda(\omega_i) + \Lambda(\omega_o)}

    Args:
        kd: diffuse albedo, scalar or ``(C,)``, ``>= 0`` (fits: ``[0, 1]``).
        ks: specular weight, scalar or ``(C,)``, ``>= 0`` (fits: ``[0, 4/pi]``).
        alpha: GGX roughness, scalar, ``> 0`` (fits: ``[1e-3, 2]``; evaluated at least 1e-4).
        eta: relative index of refraction, scalar (or ``(C,)``), ``> 0``; fits keep it above
            1 and move it through ``F0``.

    ``Microfacet(distribution="ggx", shadowing="smith-height-correlated",
    fresnel="dielectric")`` with the options fixed; its specular lobe is pbrt-v4's and
    glTF's GGX with the dielectric Fresnel term.
    """

    kd: Array = _kd()
    ks: Array = _ks()
    alpha: Array = _alpha()
    eta: Array = _eta_dielectric()
    distribution: ClassVar[str] = "ggx"
    shadowing: ClassVar[str] = "smith-height-correlated"
    fresnel: ClassVar[str] = "dielectric"
    g1: ClassVar[str] = "exact"
    name: ClassVar[str] = "ggx"


@register_model
class GGXConductor(_MicrofacetLobe):
    r"""Mitsuba 3's ``roughconductor`` with ``distribution="ggx"``: alpha, per-channel eta and k.

    .. math::
        f = \frac{F_c(\omega_o\cdot h; \eta, k)\, D_{GGX}(h; \alpha)\,
                  G_1(\omega_i) G_1(\omega_o)}{4 \cos\theta_i \cos\theta_o}

    with the exact unpolarised conductor Fresnel term :func:`~brdffit.fresnel_conductor` and
    the separable Smith G of GGX's exact ``G1`` (REFERENCE §7.3, §7.4, §8.1); Mitsuba's
    ``specular_reflectance`` is 1 and ``alpha`` is clamped at ``1e-4``.

    Args:
        alpha: GGX roughness, scalar, ``> 0`` (fits: ``[1e-3, 2]``).
        eta: real part ``n >= 0`` of the complex index, per channel (fits: ``n > 0``).
        k: extinction coefficient ``k >= 0``, per channel.

    ``brdffit.material(name).n`` and ``.k`` give a named metal's index.
    """

    alpha: Array = _alpha()
    eta: Array = _eta_conductor()
    k: Array = _k()
    distribution: ClassVar[str] = "ggx"
    shadowing: ClassVar[str] = "smith-separable"
    fresnel: ClassVar[str] = "conductor"
    g1: ClassVar[str] = "exact"
    name: ClassVar[str] = "ggx-conductor"


__all__ = ["ALPHA_MIN", "GGX", "GGXConductor", "Microfacet"]
