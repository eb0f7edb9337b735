r"""Analytic BRDF models as ``equinox.Module`` pytrees of their parameters.

Every model is called as ``model(wi, wo)`` with local-frame unit vectors of
shape ``(..., 3)`` (normal ``+z``; ``wi`` toward the light, ``wo`` toward the
viewer) and returns ``f`` in sr^-1, shape ``(..., C)``, **without** the cosine
factor. ``f = 0`` wherever ``cos theta_i <= 0`` or ``cos theta_o <= 0``; cosines
below ``cos_floor(dtype)`` (machine epsilon) count as on the horizon, which keeps
``1/(cos theta_i cos theta_o)`` and its gradient finite in float32 and float64
(``cos(pi/2)`` evaluates to about 6e-17, not 0, in float64).

Parameters ``kd``, ``ks`` and ``eta`` are scalars or per-channel arrays of shape
``(C,)``; ``C`` is the broadcast of their shapes (1 when all are scalar). The
computation runs in the floating dtype of the directions, so float32 inputs
give float32 results even when JAX's x64 mode is on.
"""

from __future__ import annotations

import abc
from typing import ClassVar, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

from ._frame import check_directions
from ._safe import cos_floor, float_dtype, safe_pow, safe_sqrt
from ._terms import (
    beckmann_d,
    f0_from_eta,
    fresnel_dielectric,
    fresnel_schlick,
    phong_d,
    vcavity_g,
)

_INV_PI = 1.0 / np.pi


def _param(
    name: str,
    value,
    *,
    positive: bool = False,
    nonneg: bool = False,
    above: float | None = None,
    scalar: bool = False,
):
    """Store a parameter as an array; check its range when it is concrete."""
    if value is None or isinstance(value, jax.core.Tracer) or type(value) is object:
        return value
    if isinstance(value, jax.ShapeDtypeStruct):
        return value
    arr = jnp.asarray(value)
    if scalar and arr.ndim != 0:
        raise ValueError(f"`{name}` must be a scalar, got shape {arr.shape}.")
    if arr.ndim > 1:
        raise ValueError(
            f"`{name}` must be a scalar or a per-channel vector (C,), got shape {arr.shape}."
        )
    try:
        host = np.asarray(arr)
    except Exception:  # abstract values inside transformations are not checked
        return arr
    if not np.all(np.isfinite(host)):
        raise ValueError(f"`{name}` must be finite, got {host}.")
    if positive and np.any(host <= 0):
        raise ValueError(f"`{name}` must be > 0, got {host}.")
    if nonneg and np.any(host < 0):
        raise ValueError(f"`{name}` must be >= 0, got {host}.")
    if above is not None and np.any(host <= above):
        raise ValueError(f"`{name}` must be > {above}, got {host}.")
    return arr


def _choice(api: str, name: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        options = " or ".join(repr(a) for a in allowed)
        raise ValueError(f"`{api}({name}=...)` must be {options}, got {value!r}.")
    return value


def directions(wi: ArrayLike, wo: ArrayLike) -> tuple[Array, Array]:
    """Check that ``wi`` and ``wo`` are ``(..., 3)`` and cast both to their common float dtype.

    The one entry check of every BRDF call (analytic models and measured tables).
    """
    check_directions("wi", wi)
    check_directions("wo", wo)
    dtype = float_dtype(wi, wo)
    return jnp.asarray(wi, dtype), jnp.asarray(wo, dtype)


class AbstractBRDF(eqx.Module):
    """Base class: validates directions, applies the horizon mask, fixes the dtype.

    Subclasses implement :meth:`_eval` on the per-component cosines (structure
    of arrays) and return the masked ``f`` of shape ``(..., C)``, built with
    :func:`_per_channel`.
    """

    name: ClassVar[str] = "brdf"

    def __call__(self, wi: ArrayLike, wo: ArrayLike) -> Array:
        """``f(wi, wo)`` in sr^-1, shape ``(..., C)``, without the cosine factor."""
        return self._evaluate(wi, wo, -1)

    def channels_first(self, wi: ArrayLike, wo: ArrayLike) -> Array:
        """``f(wi, wo)`` with the channel axis first, shape ``(C, ...)``.

        The values of ``moveaxis(self(wi, wo), -1, 0)``, computed in that layout: each
        channel is one contiguous row, with no transpose. This is the layout of the
        fitter's residuals (one channel after another), in which its forward
        derivatives ran 10 % faster (measured on the compiled solve of the speed
        benchmark, 1e3 and 1e4 samples).
        """
        return self._evaluate(wi, wo, 0)

    def _evaluate(self, wi: ArrayLike, wo: ArrayLike, channel_axis: int) -> Array:
        wi, wo = directions(wi, wo)
        params = jax.tree_util.tree_map(lambda p: jnp.asarray(p, wi.dtype), self)
        return params._eval(_Geometry.of(wi, wo, channel_axis))

    @abc.abstractmethod
    def _eval(self, g: _Geometry) -> Array:
        raise NotImplementedError


class _Geometry(NamedTuple):
    """Cosines of a direction pair, computed once per call, component-wise."""

    ci: Array  # cos theta_i = wi.z
    co: Array  # cos theta_o = wo.z
    above: Array  # both cosines above cos_floor (the horizon mask)
    ci_safe: Array  # ci where above the horizon, else 1
    co_safe: Array
    wi_dot_wo: Array
    hz: Array  # cos theta_h
    hd: Array  # wo.h = cos theta_d
    channel_axis: int  # where _per_channel puts the channels: -1 (last) or 0 (first)

    @staticmethod
    def of(wi: Array, wo: Array, channel_axis: int = -1) -> _Geometry:
        ix, iy, iz = wi[..., 0], wi[..., 1], wi[..., 2]
        ox, oy, oz = wo[..., 0], wo[..., 1], wo[..., 2]
        wi_dot_wo = ix * ox + iy * oy + iz * oz
        floor = cos_floor(wi.dtype)
        above = (iz > floor) & (oz > floor)
        # |wi + wo| from the summed components, not from 2 + 2 wi.wo: that form cancels
        # catastrophically near wi = -wo, which is the grazing mirror configuration
        # (relative error 2e-3 of f in float32 there). Zero only when wi = -wo.
        sx, sy, sz = ix + ox, iy + oy, iz + oz
        norm = safe_sqrt(sx * sx + sy * sy + sz * sz)
        ok = above & (norm > 0)
        inv = jnp.where(ok, 1.0 / jnp.where(ok, norm, 1.0), 0.0)
        hz = sz * inv
        hd = 0.5 * norm  # wo.h = (1 + wi.wo)/|wi + wo| = |wi + wo|/2 for unit vectors
        return _Geometry(
            ci=iz,
            co=oz,
            above=above,
            ci_safe=jnp.where(above, iz, 1.0),
            co_safe=jnp.where(above, oz, 1.0),
            wi_dot_wo=wi_dot_wo,
            hz=hz,
            hd=hd,
            channel_axis=channel_axis,
        )


def _channels(x: Array) -> Array:
    """Parameters as a trailing channel axis: scalar -> (1,), (C,) unchanged."""
    return jnp.atleast_1d(x)


#: Up to this many channels, :func:`_per_channel` unrolls the channel loop.
_UNROLL_MAX_CHANNELS = 8


def _per_channel(g: _Geometry, fn, shared: tuple[Array, ...], *params: Array) -> Array:
    """``f`` of shape ``(..., C)`` (``(C, ...)`` if ``g.channel_axis`` is 0):
    ``fn(shared, *params)`` per channel, masked at the horizon.

    ``shared`` holds channel-independent arrays of the geometry's shape (computed
    once); ``params`` are the per-channel parameters, scalar or ``(C,)``.

    For ``C <= 8`` (RGB) each channel is evaluated on ``(...)``-shaped arrays
    with scalar parameters and the results are stacked last. XLA then runs
    every channel as a contiguous, vectorised loop and writes the interleaved
    ``(N, C)`` output once; broadcasting ``(N, 1)`` against ``(C,)`` instead ran
    2-4x slower on CPU (benchmarks/eval_throughput.py). More channels (spectral
    data) use that broadcast form to keep the program small.
    """
    params = [_channels(p) for p in params]
    n_channels = int(np.broadcast_shapes(*(p.shape for p in params))[0])
    if n_channels <= _UNROLL_MAX_CHANNELS:
        params = [jnp.broadcast_to(p, (n_channels,)) for p in params]
        cols = [fn(shared, *(p[c] for p in params)) for c in range(n_channels)]
        return jnp.stack([jnp.where(g.above, col, 0.0) for col in cols], axis=g.channel_axis)
    f = jnp.where(g.above[..., None], fn(tuple(x[..., None] for x in shared), *params), 0.0)
    return f if g.channel_axis == -1 else jnp.moveaxis(f, -1, 0)


class Lambert(AbstractBRDF):
    r"""Ideal diffuse reflector, ``f = kd / pi``.

    Args:
        kd: diffuse albedo in ``[0, 1]``, scalar or per channel ``(C,)``.
    """

    kd: Array
    name: ClassVar[str] = "lambert"

    def __init__(self, kd: ArrayLike):
        self.kd = _param("Lambert(kd)", kd, nonneg=True)

    def _eval(self, g: _Geometry) -> Array:
        def channel(shared, kd):
            (zero,) = shared
            return zero + kd * _INV_PI

        return _per_channel(g, channel, (jnp.zeros_like(g.ci),), self.kd)


def _diffuse_plus_lobe(shared, kd, ks):
    """``kd/pi + ks * lobe`` for one channel (the Phong family)."""
    (lobe,) = shared
    return kd * _INV_PI + ks * lobe


class Phong(AbstractBRDF):
    r"""Normalised (energy-conserving) Phong, Lafortune & Willems 1994.

    .. math::
        f = \frac{k_d}{\pi} + k_s \frac{n + 2}{2\pi} \max(0, r\cdot\omega_o)^n,
        \qquad r = 2 (z\cdot\omega_i) z - \omega_i.

    Args:
        kd, ks: diffuse and specular albedo, scalar or ``(C,)``, ``>= 0``.
        shininess: the lecture's exponent ``n >= 0``, scalar.

    The gradient is not smooth where ``r.wo = 0``.
    """

    kd: Array
    ks: Array
    shininess: Array
    name: ClassVar[str] = "phong"

    def __init__(self, kd: ArrayLike, ks: ArrayLike, shininess: ArrayLike):
        self.kd = _param("Phong(kd)", kd, nonneg=True)
        self.ks = _param("Phong(ks)", ks, nonneg=True)
        self.shininess = _param("Phong(shininess)", shininess, nonneg=True, scalar=True)

    def _eval(self, g: _Geometry) -> Array:
        r_dot_wo = 2.0 * g.ci * g.co - g.wi_dot_wo  # mirror of wi about z, dotted with wo
        n = self.shininess
        lobe = (n + 2.0) / (2.0 * jnp.pi) * safe_pow(r_dot_wo, n)
        return _per_channel(g, _diffuse_plus_lobe, (lobe,), self.kd, self.ks)


class BlinnPhong(AbstractBRDF):
    r"""Normalised Blinn-Phong (Blinn 1977; normalisation after Akenine-Möller et al.).

    .. math::
        f = \frac{k_d}{\pi} + k_s \frac{n + 8}{8\pi} \max(0, \cos\theta_h)^n

    Args:
        kd, ks: diffuse and specular albedo, scalar or ``(C,)``, ``>= 0``.
        shininess: exponent ``n >= 0``, scalar.

    The factor ``(n+8)/(8 pi)`` is an approximate normalisation: the lobe's
    directional albedo at normal view, ``(n+8)/4 int cos^n(theta/2) cos sin dtheta``,
    peaks at 1.075 near ``n = 8`` (1.02 at ``n = 100``), so ``ks <= 0.93`` keeps
    the albedo at or below 1.
    """

    kd: Array
    ks: Array
    shininess: Array
    name: ClassVar[str] = "blinn-phong"

    def __init__(self, kd: ArrayLike, ks: ArrayLike, shininess: ArrayLike):
        self.kd = _param("BlinnPhong(kd)", kd, nonneg=True)
        self.ks = _param("BlinnPhong(ks)", ks, nonneg=True)
        self.shininess = _param("BlinnPhong(shininess)", shininess, nonneg=True, scalar=True)

    def _eval(self, g: _Geometry) -> Array:
        n = self.shininess
        lobe = (n + 8.0) / (8.0 * jnp.pi) * safe_pow(g.hz, n)
        return _per_channel(g, _diffuse_plus_lobe, (lobe,), self.kd, self.ks)


class CookTorrance(AbstractBRDF):
    r"""Cook-Torrance microfacet BRDF (Cook & Torrance 1982), physical form.

    .. math::
        f = \frac{k_d}{\pi}
          + k_s \frac{F(\omega_o\cdot h; \eta)\, D(\cos\theta_h; m)\, G}
                     {4 \cos\theta_i \cos\theta_o}

    Args:
        kd: diffuse albedo, scalar or ``(C,)``, ``>= 0``.
        ks: specular weight, scalar or ``(C,)``, ``>= 0``.
        m: RMS microfacet slope, scalar ``> 0``.
        eta: relative index of refraction, scalar or ``(C,)``, ``> 0`` (use
            :func:`eta_from_f0` to recover it from tabulated F0).
        distribution: ``"beckmann"`` (default) or ``"phong"``. With ``"phong"``
            ``m`` is the Beckmann-equivalent roughness and the shininess is
            ``max(2/m^2 - 2, 0)`` (Walter et al. 2007); the clamp applies only for
            ``m > sqrt(2)``.
        fresnel: ``"dielectric"`` (default, the full unpolarised formula) or
            ``"schlick"`` (with ``F0 = f0_from_eta(eta)``).

    ``distribution`` and ``fresnel`` are static: the branch not chosen is not
    traced or computed. The V-cavity form diverges as ``1/(cos_i cos_o)`` at
    grazing angles; fitting excludes samples beyond 80° by default.
    """

    kd: Array
    ks: Array
    m: Array
    eta: Array
    distribution: str = eqx.field(static=True)
    fresnel: str = eqx.field(static=True)
    name: ClassVar[str] = "cook-torrance"

    def __init__(
        self,
        kd: ArrayLike,
        ks: ArrayLike,
        m: ArrayLike,
        eta: ArrayLike,
        distribution: str = "beckmann",
        fresnel: str = "dielectric",
    ):
        self.distribution = _choice(
            "CookTorrance", "distribution", distribution, ("beckmann", "phong")
        )
        self.fresnel = _choice("CookTorrance", "fresnel", fresnel, ("dielectric", "schlick"))
        self.kd = _param("CookTorrance(kd)", kd, nonneg=True)
        self.ks = _param("CookTorrance(ks)", ks, nonneg=True)
        self.m = _param("CookTorrance(m)", m, positive=True, scalar=True)
        self.eta = _param("CookTorrance(eta)", eta, positive=True)

    @classmethod
    def coupled(cls, ks: ArrayLike, m: ArrayLike, eta: ArrayLike, **options) -> CookTorrance:
        r"""The lecture's form: ``kd = (1 - ks) F0`` per channel, so ``kd + ks = 1`` weights.

        The diffuse part is scaled by the Fresnel term at normal incidence,
        ``F0 = f0_from_eta(eta)``; ``ks`` in ``[0, 1]``.
        """
        ks = jnp.asarray(ks)
        kd = (1.0 - ks) * f0_from_eta(jnp.asarray(eta))
        return cls(kd, ks, m, eta, **options)

    @property
    def f0(self) -> Array:
        """Normal-incidence reflectance per channel, ``f0_from_eta(eta)``."""
        return f0_from_eta(self.eta)

    def _distribution(self, cos_h: Array) -> Array:
        if self.distribution == "beckmann":
            return beckmann_d(cos_h, self.m)
        shininess = jnp.maximum(2.0 / (self.m * self.m) - 2.0, 0.0)
        return phong_d(cos_h, shininess)

    def _fresnel(self, cos_d: Array, eta: Array) -> Array:
        if self.fresnel == "dielectric":
            return fresnel_dielectric(cos_d, eta)
        return fresnel_schlick(cos_d, f0_from_eta(eta))

    def _eval(self, g: _Geometry) -> Array:
        d = self._distribution(g.hz)  # microfacet distribution
        gv = vcavity_g(g.hz, g.ci, g.co, g.hd)  # V-cavity shadowing/masking
        spec = d * gv / (4.0 * g.ci_safe * g.co_safe)

        def channel(shared, kd, ks, eta):
            spec, cos_d = shared
            return kd * _INV_PI + ks * self._fresnel(cos_d, eta) * spec  # Fresnel per channel

        return _per_channel(g, channel, (spec, g.hd), self.kd, self.ks, self.eta)


MODELS: dict[str, type[AbstractBRDF]] = {
    cls.name: cls for cls in (Lambert, Phong, BlinnPhong, CookTorrance)
}

__all__ = ["AbstractBRDF", "Lambert", "Phong", "BlinnPhong", "CookTorrance", "MODELS"]
