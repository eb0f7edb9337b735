r"""The Cook-Torrance terms: microfacet distributions D, shadowing G, Fresnel F.

All functions are elementwise and broadcast their arguments; cosines are
measured in the local frame (normal ``+z``). Below-horizon arguments return the
physically meaningful limit (0 for D and G) with finite gradients.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from ._safe import cos_floor, eps, float_dtype, safe_div, safe_pow, safe_sqrt


def _asfloat(*xs):
    dtype = float_dtype(*xs)
    return [jnp.asarray(x, dtype) for x in xs]


def beckmann_d(cos_theta_h: ArrayLike, m: ArrayLike) -> Array:
    r"""Normalised Beckmann microfacet distribution (Beckmann 1963; Cook & Torrance 1982).

    .. math::
        D(\theta_h; m) = \frac{\exp(-\tan^2\theta_h / m^2)}{\pi m^2 \cos^4\theta_h},
        \qquad \int_{H^2} D(h)\cos\theta_h\,d\omega_h = 1.

    Args:
        cos_theta_h: ``cos`` of the half-vector's polar angle, local frame.
        m: RMS microfacet slope, ``m > 0`` (Mitsuba's ``alpha``). The lecture calls
            0.2 nearly smooth and 0.6 very rough; measured materials reach 0.007.

    Returns:
        ``D`` in sr^-1, the broadcast shape of the inputs. 0 for ``cos_theta_h <= 0``.

    Evaluated as ``exp(-tan^2/m^2 - log(pi m^2) - 4 log cos)`` so that a tiny ``m``
    or a grazing half vector underflows to 0 instead of producing ``0 * inf``.
    """
    c, m = _asfloat(cos_theta_h, m)
    ok = c > cos_floor(c.dtype)
    c_safe = jnp.where(ok, c, 1.0)
    c2 = c_safe * c_safe
    tan2 = (1.0 - c2) / c2
    m2 = m * m
    log_d = -tan2 / m2 - jnp.log(jnp.pi * m2) - 2.0 * jnp.log(c2)
    return jnp.where(ok, jnp.exp(log_d), 0.0)


def phong_d(cos_theta_h: ArrayLike, shininess: ArrayLike) -> Array:
    r"""Normalised Phong-cosine microfacet distribution.

    .. math::
        D(\theta_h; n) = \frac{n + 2}{2\pi} \cos^n\theta_h,
        \qquad \int_{H^2} D(h)\cos\theta_h\,d\omega_h = 1.

    Args:
        cos_theta_h: ``cos`` of the half-vector's polar angle, local frame.
        shininess: the exponent ``n >= 0``.

    Returns:
        ``D`` in sr^-1; 0 for ``cos_theta_h <= 0``. The gradient with respect to
        ``n`` is ``D (1/(n+2) + log cos)``.
    """
    c, n = _asfloat(cos_theta_h, shininess)
    return (n + 2.0) / (2.0 * jnp.pi) * safe_pow(c, n)


def vcavity_g(
    cos_theta_h: ArrayLike,
    cos_theta_i: ArrayLike,
    cos_theta_o: ArrayLike,
    cos_theta_d: ArrayLike,
) -> Array:
    r"""V-cavity geometric attenuation (Torrance & Sparrow 1967; Cook & Torrance 1982).

    .. math::
        G = \min\left(1, \frac{2 (n\cdot h)(n\cdot\omega_o)}{\omega_o\cdot h},
                         \frac{2 (n\cdot h)(n\cdot\omega_i)}{\omega_o\cdot h}\right)

    The three cases are no interference, masking of the outgoing light and
    shadowing of the incoming light. ``cos_theta_d = wo.h`` (= ``wi.h``).

    Returns:
        ``G`` in ``[0, 1]``; 0 where any cosine is at or below 0. The gradient is
        not smooth where the minimum switches branch.
    """
    ch, ci, co, cd = _asfloat(cos_theta_h, cos_theta_i, cos_theta_o, cos_theta_d)
    floor = cos_floor(ch.dtype)
    ok = (ch > 0) & (ci > 0) & (co > 0) & (cd > floor)
    cd_safe = jnp.where(ok, cd, 1.0)
    masking = 2.0 * ch * co / cd_safe
    shadowing = 2.0 * ch * ci / cd_safe
    g = jnp.minimum(1.0, jnp.minimum(masking, shadowing))
    return jnp.where(ok, g, 0.0)


def fresnel_dielectric(cos_theta: ArrayLike, eta: ArrayLike) -> Array:
    r"""Unpolarised Fresnel reflectance of a dielectric interface (Cook & Torrance 1982).

    With ``c = cos theta`` (the angle of incidence on the microfacet, ``wo.h``):

    .. math::
        g^2 = \eta^2 + c^2 - 1, \qquad
        F = \frac{1}{2}\frac{(g-c)^2}{(g+c)^2}
            \left(1 + \left(\frac{c(g+c) - 1}{c(g-c) + 1}\right)^2\right).

    The lecture's slide prints ``+ 1`` in ``g^2``; that is a typo (REFERENCE §2):
    only ``- 1`` gives ``F(c=1) = ((eta-1)/(eta+1))^2``. Where ``g^2 < 0`` (total
    internal reflection, possible only for ``eta < 1``) ``F = 1``.

    ``g^2`` is formed as ``(eta-1)(eta+1) + c^2`` and ``g - c`` as
    ``(eta^2-1)/(g+c)``, which keeps ``F`` accurate as ``eta -> 1`` in float32.

    Args:
        cos_theta: ``c`` in ``[0, 1]``.
        eta: relative index of refraction, ``eta > 0``.

    Returns:
        ``F`` in ``[0, 1]``, broadcast shape.
    """
    c, eta = _asfloat(cos_theta, eta)
    c = jnp.clip(c, 0.0, 1.0)
    e2m1 = (eta - 1.0) * (eta + 1.0)
    g2 = e2m1 + c * c
    tir = g2 <= 0
    g = safe_sqrt(g2)
    g_plus_c = g + c
    g_minus_c = safe_div(e2m1, g_plus_c)  # = g - c, without cancellation
    a = safe_div(g_minus_c, g_plus_c, 1.0)
    b = safe_div(c * g_plus_c - 1.0, c * g_minus_c + 1.0, 1.0)
    f = 0.5 * a * a * (1.0 + b * b)
    return jnp.where(tir, 1.0, f)


def fresnel_schlick(cos_theta: ArrayLike, f0: ArrayLike) -> Array:
    r"""Schlick's approximation ``F = F0 + (1 - F0)(1 - c)^5`` (Schlick 1994).

    Cheaper than :func:`fresnel_dielectric`. For a dielectric it overestimates
    near grazing: for ``eta = 1.5`` (``F0 = 0.04``) the absolute error peaks at
    0.036 at ``c = 0.088`` (85 degrees) and is below 0.01 for ``c > 0.68``.
    """
    c, f0 = _asfloat(cos_theta, f0)
    t = 1.0 - jnp.clip(c, 0.0, 1.0)
    t2 = t * t
    return f0 + (1.0 - f0) * (t2 * t2 * t)


def f0_from_eta(eta: ArrayLike) -> Array:
    r"""Normal-incidence reflectance ``F0 = ((eta - 1)/(eta + 1))^2``."""
    (eta,) = _asfloat(eta)
    r = (eta - 1.0) / (eta + 1.0)
    return r * r


def eta_from_f0(f0: ArrayLike) -> Array:
    r"""Index of refraction from tabulated normal-incidence reflectance.

    .. math:: \eta = \frac{1 + \sqrt{F_0}}{1 - \sqrt{F_0}}

    Valid for ``0 <= F0 < 1``; ``F0 -> 1`` maps to ``1/eps`` (about 8e6 in float32)
    rather than Inf. The gradient at ``F0 = 0`` (truly infinite) is reported as 0.
    """
    (f0,) = _asfloat(f0)
    s = safe_sqrt(f0)
    den = jnp.maximum(1.0 - s, eps(f0.dtype))
    return (1.0 + s) / den
