r"""Analytic BRDF models as ``equinox.Module`` pytrees of their declared parameters.

Every model is called as ``model(wi, wo)`` with local-frame unit vectors of
shape ``(..., 3)`` (normal ``+z``; ``wi`` toward the light, ``wo`` toward the
viewer) and returns ``f`` in sr^-1, shape ``(..., C)``, **without** the cosine
factor. ``f = 0`` wherever ``cos theta_i <= 0`` or ``cos theta_o <= 0``; cosines
below ``cos_floor(dtype)`` (machine epsilon) count as on the horizon, which keeps
``1/(cos theta_i cos theta_o)`` and its gradient finite in float32 and float64
(``cos(pi/2)`` evaluates to about 6e-17, not 0, in float64).

A model class declares its parameters once, as fields made by
:func:`~brdffit._parameters.parameter` (name, per channel or shared, constraint,
default, linearity, guess grid), and its static options as ``eqx.field(static=True)``.
Everything else (the fitter, the JSON, the CLI, the renderer, ``data_synth``) reads
those declarations; no other module knows a model by name. A new model is one class:
subclass :class:`AbstractBRDF`, declare the fields, implement :meth:`AbstractBRDF.evaluate`
and register it with :func:`brdffit.register_model`.

Per-channel parameters are scalars or ``(C,)`` arrays; ``C`` is the broadcast of
their shapes (1 when all are scalar). The computation runs in the floating dtype of
the directions, so float32 inputs give float32 results even with JAX's x64 mode on.
"""

from __future__ import annotations

import abc
import dataclasses
import functools
import math
from typing import ClassVar, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike
from jaxtyping import Float

from ._frame import check_directions
from ._jit import filter_jit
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


def directions(wi: ArrayLike, wo: ArrayLike) -> tuple[Array, Array]:
    """Check that ``wi`` and ``wo`` are ``(..., 3)`` and cast both to their common float dtype.

    The one entry check of every BRDF call (analytic models and measured tables).
    """
    check_directions("wi", wi)
    check_directions("wo", wo)
    dtype = float_dtype(wi, wo)
    return jnp.asarray(wi, dtype), jnp.asarray(wo, dtype)


class Geometry(NamedTuple):
    """Cosines of a direction pair, computed once per call, component-wise.

    What :meth:`AbstractBRDF.evaluate` receives. ``ci_safe`` and ``co_safe`` are the
    cosines where the pair is above the horizon and 1 elsewhere, for divisions whose
    result the horizon mask then discards (the double-where pattern, STYLE §9).
    """

    wi: Array  # (..., 3) toward the light
    wo: Array  # (..., 3) toward the viewer
    ci: Array  # cos theta_i = wi.z
    co: Array  # cos theta_o = wo.z
    above: Array  # both cosines above cos_floor (the horizon mask)
    ci_safe: Array
    co_safe: Array
    wi_dot_wo: Array
    hz: Array  # cos theta_h (0 when wi = -wo or below the horizon)
    hd: Array  # wo.h = cos theta_d

    @staticmethod
    def of(wi: Array, wo: Array) -> Geometry:
        ix, iy, iz = wi[..., 0], wi[..., 1], wi[..., 2]
        ox, oy, oz = wo[..., 0], wo[..., 1], wo[..., 2]
        wi_dot_wo = ix * ox + iy * oy + iz * oz
        floor = cos_floor(wi.dtype)
        above = (iz > floor) & (oz > floor)
        # |wi + wo| from the summed components, not from 2 + 2 wi.wo: that form cancels
        # catastrophically near wi = -wo, the grazing mirror configuration (relative
        # error 2e-3 of f in float32 there). Zero only when wi = -wo.
        sx, sy, sz = ix + ox, iy + oy, iz + oz
        norm = safe_sqrt(sx * sx + sy * sy + sz * sz)
        ok = above & (norm > 0)
        inv = jnp.where(ok, 1.0 / jnp.where(ok, norm, 1.0), 0.0)
        return Geometry(
            wi=wi,
            wo=wo,
            ci=iz,
            co=oz,
            above=above,
            ci_safe=jnp.where(above, iz, 1.0),
            co_safe=jnp.where(above, oz, 1.0),
            wi_dot_wo=wi_dot_wo,
            hz=sz * inv,
            hd=0.5 * norm,  # wo.h = (1 + wi.wo)/|wi + wo| = |wi + wo|/2 for unit vectors
        )


class AbstractBRDF(eqx.Module):
    """Base class of analytic models: declared parameters, validation, the horizon mask.

    Subclasses declare their parameters as :func:`~brdffit._parameters.parameter`
    fields and implement :meth:`evaluate`. Class attributes:

    - ``name``: the registry name (``fit(model=...)``, ``--model``, the JSON);
    - ``channels_independent``: channel ``c`` of ``f`` depends on a per-channel
      parameter only through its entry ``c`` (true of every model here). The fitter
      then forms the Jacobian from one forward product per parameter instead of one
      per coordinate; a model that does not declare it gets plain ``jax.jacfwd``.
    - ``isotropic``: ``f`` is unchanged when ``wi`` and ``wo`` are mirrored together in
      a plane through the normal (true of every model here). :func:`brdffit.albedo`
      then sums half of its nodes, twice; a model that does not declare it gets them all.
    """

    name: ClassVar[str] = "brdf"
    channels_independent: ClassVar[bool] = False
    isotropic: ClassVar[bool] = False

    def __check_init__(self):
        # module functions, not methods: each method looked up on an equinox Module
        # builds a bound-method Module, which made host-side fits several times slower
        for p in _by_name(type(self)).values():
            _check_value(type(self).__name__, p, getattr(self, p.name))

    def __call__(
        self, wi: Float[ArrayLike, "*#batch 3"], wo: Float[ArrayLike, "*#batch 3"]
    ) -> Float[Array, "*#batch C"]:
        """``f(wi, wo)`` in sr^-1, shape ``(..., C)``, without the cosine factor.

        Called outside a JAX transformation, the evaluation runs as one compiled program
        per model structure and input shape (:func:`_compiled_call`), not op by op.
        """
        if _traced((self, wi, wo)):
            return _call(self, wi, wo)
        return _compiled_call(self, *directions(wi, wo))  # arrays: no value is static

    def __add__(self, other):
        """``a + b``: the sum of two models, a :class:`brdffit.Sum` of lobes."""
        if not isinstance(other, AbstractBRDF):
            return NotImplemented
        from ._sum import Sum  # the sum of lobes sits on this module

        return Sum(self, other)

    @abc.abstractmethod
    def evaluate(self, g: Geometry) -> Array:
        """``f`` of shape ``(..., C)`` at the pair ``g``, with the parameters already cast to
        the directions' dtype. Values below the horizon are discarded by the caller, but
        must stay finite there, gradients included (use ``g.ci_safe``, ``g.co_safe``)."""

    # -- declarations -----------------------------------------------------------------
    @classmethod
    def declared(cls) -> tuple[Param, ...]:
        """The class's parameter declarations, in field order."""
        return declared(cls)

    def parameters(self) -> dict[str, Param]:
        """Every parameter of this model by name (a sum of lobes prefixes its lobes')."""
        return dict(_by_name(type(self)))

    def get(self, name: str):
        """The value of parameter ``name`` (the leaf itself, for ``eqx.tree_at``)."""
        if name not in _by_name(type(self)):
            raise KeyError(f"{type(self).__name__} has no parameter {name!r}")
        return getattr(self, name)

    def rebuild(self, **values) -> AbstractBRDF:
        """A new model of this class and options with every parameter from ``values``.

        On the host, through the constructor (values checked); :meth:`replace` is the
        jittable form, for some parameters.
        """
        return type(self)(**values, **type(self).options(self))

    def replace(self, **values) -> AbstractBRDF:
        """A copy with some parameters replaced (jittable: ``eqx.tree_at``, no checks)."""
        names = list(values)
        return eqx.tree_at(lambda m: [m.get(n) for n in names], self, [values[n] for n in names])

    def values(self) -> dict[str, np.ndarray]:
        """The parameter values as float64 numpy arrays, by name."""
        return {n: np.asarray(getattr(self, n), np.float64) for n in _by_name(type(self))}

    def options(self) -> dict:
        """The static options (``eqx.field(static=True)``) by name."""
        return {name: getattr(self, name) for name in _static_names(type(self))}

    @property
    def n_channels(self) -> int:
        """``C``: the broadcast channel count of the per-channel parameters."""
        shapes = [np.shape(v) for v in type(self).values(self).values()]
        return int(np.broadcast_shapes((1,), *[s for s in shapes if s])[0])

    def guess_grid(self, data) -> dict[str, Array]:
        """Candidate values of nonlinear parameters for the fit's initial guess (jittable).

        ``data`` holds the fit's ``wi``, ``wo``, ``values`` and ``weight`` arrays. The
        default is each parameter's declared ``grid``; a model whose good start depends
        on the data (a highlight width, say) overrides this.
        """
        del data
        return {n: jnp.asarray(p.grid) for n, p in self.parameters().items() if p.grid}

    # -- serialisation --------------------------------------------------------------------
    def to_dict(self) -> dict:
        """``{"model": name, "params": {...}, "options": {...}}`` (JSON-ready)."""
        return {
            "model": self.name,
            "params": {n: _json_value(v) for n, v in self.values().items()},
            "options": {k: _json_value(v) for k, v in self.options().items()},
        }

    @classmethod
    def from_dict(cls, d: dict) -> AbstractBRDF:
        """The model of a :meth:`to_dict` dict (its ``"model"`` key is not checked here)."""
        params = {k: np.asarray(v, np.float64) for k, v in d.get("params", {}).items()}
        return cls(**params, **d.get("options", {}))


def _call(model: AbstractBRDF, wi, wo) -> Array:
    wi, wo = directions(wi, wo)
    g = Geometry.of(wi, wo)
    f = _cast(model, wi.dtype).evaluate(g)
    return jnp.where(g.above[..., None], f, 0.0)


def _traced(tree) -> bool:
    return any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(tree))


#: ``model(wi, wo)`` called eagerly: op by op, each primitive compiled for each new shape,
#: it cost tens of small compilations per model and shape (select's cross-validation).
_compiled_call = filter_jit(_call)


def with_values(model: AbstractBRDF, values: dict) -> AbstractBRDF:
    """Host side: ``model`` with some parameters set from ``values``, unchecked.

    For values a fit produced (inside their constraints by construction). Where every
    array field of the class is a declared parameter the model is rebuilt from its pytree
    structure, without the constructor (equinox's construction is a large part of a small
    fit's host time); otherwise through the constructor.
    """
    cls = type(model)
    names = _dynamic_names(cls)
    if set(names) == set(_by_name(cls)):
        treedef = jax.tree_util.tree_structure(model)
        if treedef.num_leaves == len(names):
            leaves = [values[n] if n in values else getattr(model, n) for n in names]
            return jax.tree_util.tree_unflatten(treedef, leaves)
    # anything else (a sum of lobes, a model with fields of its own) through its rebuild
    return cls.rebuild(model, **{**cls.values(model), **values})


@functools.cache
def _dynamic_names(cls) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls) if not f.metadata.get("static", False))


@functools.cache
def _static_names(cls) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls) if f.metadata.get("static", False))


@functools.cache
def _by_name(cls) -> dict[str, Param]:
    return {p.name: p for p in declared(cls)}


def _json_value(x):
    if isinstance(x, str | bool | int) and not isinstance(x, np.ndarray):
        return x
    arr = np.asarray(x, np.float64)
    return float(arr) if arr.ndim == 0 else [float(v) for v in arr.ravel()]


def _cast(model: AbstractBRDF, dtype) -> AbstractBRDF:
    """The model with every floating leaf in ``dtype``."""

    def cast(x):
        if isinstance(x, jax.Array | np.ndarray) and jnp.issubdtype(x.dtype, jnp.floating):
            return jnp.asarray(x, dtype)
        return x

    return jax.tree_util.tree_map(cast, model)


def _check_value(api: str, p: Param, value) -> None:
    """Shape and range of a concrete parameter value (tracers are not checked)."""
    if value is None or isinstance(value, jax.core.Tracer | jax.ShapeDtypeStruct):
        return
    if not hasattr(value, "shape") or type(value) is object:
        return
    if value.ndim > 1:
        raise ValueError(
            f"`{api}({p.name})` must be a scalar or a per-channel vector (C,), "
            f"got shape {value.shape}."
        )
    if value.ndim == 1 and not p.may_be_per_channel:
        raise ValueError(
            f"`{api}({p.name})` is shared by the channels: a scalar, got {show(value)}."
        )
    try:
        host = np.asarray(value, np.float64)
    except Exception:  # abstract values inside transformations are not checked
        return
    if not np.all(np.isfinite(host)):
        raise ValueError(f"`{api}({p.name})` must be finite, got {show(host)}.")
    if not np.all(p.admits(host)):
        raise ValueError(f"`{api}({p.name})` must be {p.describe_domain()}, got {show(host)}.")


def _choice(api: str, name: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        options = " or ".join(repr(a) for a in allowed)
        raise ValueError(f"`{api}({name}=...)` must be {options}, got {value!r}.")
    return value


def _channels(x: Array) -> Array:
    """Parameters as a trailing channel axis: scalar -> (1,), (C,) unchanged."""
    return jnp.atleast_1d(x)


#: Up to this many channels, :func:`_per_channel` unrolls the channel loop.
_UNROLL_MAX_CHANNELS = 8


def _per_channel(fn, shared: tuple[Array, ...], *params: Array, unroll: bool = True) -> Array:
    """``f`` of shape ``(..., C)``: ``fn(shared, *params)`` per channel.

    ``shared`` holds channel-independent arrays of the geometry's shape (computed
    once); ``params`` are the per-channel parameters, scalar or ``(C,)``. For
    ``C <= 8`` (RGB) each channel is evaluated on ``(...)``-shaped arrays with scalar
    parameters and the results are stacked last, so that XLA runs every channel as a
    contiguous loop, which broadcasting ``(N, 1)`` against ``(C,)`` does not
    (benchmarks/results/eval_throughput.md). More channels (spectral data) use
    that broadcast form to keep the program small. ``unroll=False`` maps ``fn`` over
    the channels with ``jax.vmap`` instead: one copy of ``fn`` in the program, for a
    heavy ``fn`` such as a conductor's Fresnel term (docs/design/decisions.md).
    """
    params = [_channels(p) for p in params]
    n_channels = int(np.broadcast_shapes(*(p.shape for p in params))[0])
    if n_channels <= _UNROLL_MAX_CHANNELS:
        params = [jnp.broadcast_to(p, (n_channels,)) for p in params]
        if not unroll:
            return jax.vmap(lambda *p: fn(shared, *p), out_axes=-1)(*params)
        cols = [fn(shared, *(p[c] for p in params)) for c in range(n_channels)]
        return jnp.stack(cols, axis=-1)
    batch = max((x.ndim for x in shared), default=0)
    # explicit ranks (batch..., C), as strict rank promotion requires
    params = [jnp.reshape(p, (1,) * batch + p.shape) for p in params]
    return fn(tuple(x[..., None] for x in shared), *params)


# -- shared declarations ------------------------------------------------------------------

#: Roughness floor of the microfacet models: pbrt-v4 renders ``alpha < 1e-3`` as a mirror,
#: so a fitted lobe narrower than that means nothing in a renderer.
M_FLOOR = 1e-3
#: The largest specular weight ``ks``: Ngan et al.'s specular albedo at most 1 is
#: ``ks <= 4/pi`` in this package's form (REFERENCE §2; it admits all 86 published fits).
KS_MAX = 4.0 / np.pi
#: Normal-incidence reflectance grid of the guess (eta = eta_from_f0 of each).
_F0_GRID = (0.002, 0.005, 0.01, 0.02, 0.035, 0.05, 0.08, 0.13, 0.2, 0.35, 0.55, 0.75, 0.9, 0.97)


def _eta_grid() -> tuple[float, ...]:
    return tuple((1.0 + math.sqrt(f)) / (1.0 - math.sqrt(f)) for f in _F0_GRID)


def _kd():
    return parameter(
        per_channel=True,
        constraint=Interval(0.0, 1.0),
        domain=NonNegative(),
        default=0.5,
        linear=True,
        doc="diffuse albedo",
    )


def _ks(hi: float, default: float, doc: str):
    return parameter(
        per_channel=True,
        constraint=Interval(0.0, hi),
        domain=NonNegative(),
        default=default,
        linear=True,
        doc=doc,
    )


def _shininess():
    return parameter(
        per_channel=False,
        constraint=Interval(0.0, 1e6),
        domain=NonNegative(),
        default=50.0,
        grid=tuple(float(x) for x in np.geomspace(1.0, 3e4, 16)),
        doc="lobe exponent n",
    )


@register_model
class Lambert(AbstractBRDF):
    r"""Ideal diffuse reflector, ``f = kd / pi``.

    Args:
        kd: diffuse albedo in ``[0, 1]``, scalar or per channel ``(C,)``.
    """

    kd: Array = _kd()
    name: ClassVar[str] = "lambert"
    channels_independent: ClassVar[bool] = True
    isotropic: ClassVar[bool] = True

    def evaluate(self, g: Geometry) -> Array:
        return _per_channel(lambda shared, kd: shared[0] + kd * _INV_PI, (g.ci * 0.0,), self.kd)


def _diffuse_plus_lobe(shared, kd, ks):
    """``kd/pi + ks * lobe`` for one channel (the Phong family)."""
    (lobe,) = shared
    return kd * _INV_PI + ks * lobe


@register_model
class Phong(AbstractBRDF):
    r"""Normalised (energy-conserving) Phong, Lafortune & Willems 1994.

    .. math::
        f = \frac{k_d}{\pi} + k_s \frac{n + 2}{2\pi} \max(0, r\cdot\omega_o)^n,
        \qquad r = 2 (z\cdot\omega_i) z - \omega_i.

    Args:
        kd, ks: diffuse and specular albedo, scalar or ``(C,)``, ``>= 0`` (fits: ``[0, 1]``).
        shininess: the lecture's exponent ``n >= 0``, scalar.

    The gradient is not smooth where ``r.wo = 0``.
    """

    kd: Array = _kd()
    ks: Array = _ks(1.0, 0.1, "specular albedo")
    shininess: Array = _shininess()
    name: ClassVar[str] = "phong"
    channels_independent: ClassVar[bool] = True
    isotropic: ClassVar[bool] = True

    def evaluate(self, g: Geometry) -> Array:
        r_dot_wo = 2.0 * g.ci * g.co - g.wi_dot_wo  # mirror of wi about z, dotted with wo
        n = self.shininess
        lobe = (n + 2.0) / (2.0 * jnp.pi) * safe_pow(r_dot_wo, n)
        return _per_channel(_diffuse_plus_lobe, (lobe,), self.kd, self.ks)


@register_model
class BlinnPhong(AbstractBRDF):
    r"""Normalised Blinn-Phong (Blinn 1977; normalisation after Akenine-Möller et al.).

    .. math::
        f = \frac{k_d}{\pi} + k_s \frac{n + 8}{8\pi} \max(0, \cos\theta_h)^n

    Args:
        kd, ks: diffuse and specular albedo, scalar or ``(C,)``, ``>= 0`` (fits: ``[0, 1]``).
        shininess: exponent ``n >= 0``, scalar.

    The factor ``(n+8)/(8 pi)`` is an approximate normalisation: the lobe's
    directional albedo at normal view peaks at 1.075 near ``n = 8`` (1.02 at
    ``n = 100``), so ``ks <= 0.93`` keeps the albedo at or below 1.
    """

    kd: Array = _kd()
    ks: Array = _ks(1.0, 0.1, "specular albedo")
    shininess: Array = _shininess()
    name: ClassVar[str] = "blinn-phong"
    channels_independent: ClassVar[bool] = True
    isotropic: ClassVar[bool] = True

    def evaluate(self, g: Geometry) -> Array:
        n = self.shininess
        lobe = (n + 8.0) / (8.0 * jnp.pi) * safe_pow(g.hz, n)
        return _per_channel(_diffuse_plus_lobe, (lobe,), self.kd, self.ks)


class _CookTorranceLobe(AbstractBRDF):
    """What both Cook-Torrance forms share: D, G, F and their static options."""

    # subclasses declare m, distribution and fresnel (declared here, they would come
    # first in the dataclass field order and change the positional signature)
    channels_independent: ClassVar[bool] = True
    isotropic: ClassVar[bool] = True

    def __check_init__(self):
        _choice(type(self).__name__, "distribution", self.distribution, ("beckmann", "phong"))
        _choice(type(self).__name__, "fresnel", self.fresnel, ("dielectric", "schlick"))

    def _distribution(self, cos_h: Array) -> Array:
        if self.distribution == "beckmann":
            return beckmann_d(cos_h, self.m)
        shininess = jnp.maximum(2.0 / (self.m * self.m) - 2.0, 0.0)
        return phong_d(cos_h, shininess)

    def _fresnel(self, cos_d: Array, eta: Array) -> Array:
        if self.fresnel == "dielectric":
            return fresnel_dielectric(cos_d, eta)
        return fresnel_schlick(cos_d, f0_from_eta(eta))

    def _specular(self, g: Geometry) -> Array:
        """``D G / (4 cos_i cos_o)``, shared by the channels."""
        d = self._distribution(g.hz)  # microfacet distribution
        gv = vcavity_g(g.hz, g.ci, g.co, g.hd)  # V-cavity shadowing/masking
        return d * gv / (4.0 * g.ci_safe * g.co_safe)


def _m():
    return parameter(
        per_channel=False,
        constraint=Interval(M_FLOOR, 2.0),
        domain=Positive(),
        default=0.2,
        grid=tuple(float(x) for x in np.geomspace(0.002, 1.0, 14)),
        doc="RMS microfacet slope (Beckmann roughness)",
    )


def _eta():
    return parameter(
        per_channel=False,
        constraint=IorFromF0(1e-4, 0.995),
        domain=Positive(),
        default=1.5,
        grid=_eta_grid(),
        may_be_per_channel=True,
        doc="relative index of refraction (fitted through F0)",
    )


@register_model
class CookTorrance(_CookTorranceLobe):
    r"""Cook-Torrance microfacet BRDF (Cook & Torrance 1982), physical form.

    .. math::
        f = \frac{k_d}{\pi}
          + k_s \frac{F(\omega_o\cdot h; \eta)\, D(\cos\theta_h; m)\, G}
                     {4 \cos\theta_i \cos\theta_o}

    Args:
        kd: diffuse albedo, scalar or ``(C,)``, ``>= 0`` (fits: ``[0, 1]``).
        ks: specular weight, scalar or ``(C,)``, ``>= 0`` (fits: ``[0, 4/pi]``,
            :data:`KS_MAX`).
        m: RMS microfacet slope, scalar, ``> 0`` (fits: ``[1e-3, 2]``, :data:`M_FLOOR`).
        eta: relative index of refraction, scalar (or ``(C,)``), ``> 0``; fits keep it
            above 1 and move it through ``F0 = f0_from_eta(eta)`` in ``[1e-4, 0.995]``
            (use :func:`eta_from_f0` to recover it from tabulated F0).
        distribution: ``"beckmann"`` (default) or ``"phong"``. With ``"phong"``
            ``m`` is the Beckmann-equivalent roughness and the shininess is
            ``max(2/m^2 - 2, 0)`` (Walter et al. 2007).
        fresnel: ``"dielectric"`` (default, the full unpolarised formula) or
            ``"schlick"`` (with ``F0 = f0_from_eta(eta)``).

    ``distribution`` and ``fresnel`` are static: the branch not chosen is not traced.
    The V-cavity form diverges as ``1/(cos_i cos_o)`` at grazing angles; fitting
    excludes samples beyond 80° by default.
    """

    kd: Array = _kd()
    ks: Array = _ks(KS_MAX, 1.0, "specular weight")
    m: Array = _m()
    eta: Array = _eta()
    distribution: str = eqx.field(static=True, default="beckmann")
    fresnel: str = eqx.field(static=True, default="dielectric")
    name: ClassVar[str] = "cook-torrance"

    @classmethod
    def coupled(cls, ks: ArrayLike, m: ArrayLike, eta: ArrayLike, **options) -> CookTorrance:
        r"""The lecture's form as a plain Cook-Torrance: ``kd = (1 - ks) F0`` per channel."""
        ks = jnp.asarray(ks)
        kd = (1.0 - ks) * f0_from_eta(jnp.asarray(eta))
        return cls(kd, ks, m, eta, **options)

    @property
    def f0(self) -> Array:
        """Normal-incidence reflectance per channel, ``f0_from_eta(eta)``."""
        return f0_from_eta(self.eta)

    def evaluate(self, g: Geometry) -> Array:
        def channel(shared, kd, ks, eta):
            spec, cos_d = shared
            return kd * _INV_PI + ks * self._fresnel(cos_d, eta) * spec  # Fresnel per channel

        return _per_channel(channel, (self._specular(g), g.hd), self.kd, self.ks, self.eta)


@register_model
class CoupledCookTorrance(_CookTorranceLobe):
    r"""Cook-Torrance in the lecture's form: the diffuse part is ``kd = (1 - ks) F0``.

    .. math::
        f = \frac{(1 - k_s) F_0}{\pi}
          + k_s \frac{F(\omega_o\cdot h; \eta)\, D\, G}{4 \cos\theta_i \cos\theta_o},
        \qquad F_0 = \left(\frac{\eta - 1}{\eta + 1}\right)^2,

    so that the weights ``kd + ks`` add to one (REFERENCE §2). Parameters as
    :class:`CookTorrance`, with ``ks`` in ``[0, 1]`` and no ``kd`` of its own.
    """

    ks: Array = _ks(1.0, 0.5, "specular weight; the diffuse weight is 1 - ks")
    m: Array = _m()
    eta: Array = _eta()
    distribution: str = eqx.field(static=True, default="beckmann")
    fresnel: str = eqx.field(static=True, default="dielectric")
    name: ClassVar[str] = "coupled-cook-torrance"

    @property
    def kd(self) -> Array:
        """The derived diffuse albedo ``(1 - ks) F0`` per channel."""
        return (1.0 - self.ks) * f0_from_eta(self.eta)

    def evaluate(self, g: Geometry) -> Array:
        def channel(shared, ks, eta):
            spec, cos_d = shared
            kd = (1.0 - ks) * f0_from_eta(eta)
            return kd * _INV_PI + ks * self._fresnel(cos_d, eta) * spec

        return _per_channel(channel, (self._specular(g), g.hd), self.ks, self.eta)


__all__ = [
    "AbstractBRDF",
    "BlinnPhong",
    "CookTorrance",
    "CoupledCookTorrance",
    "Geometry",
    "KS_MAX",
    "Lambert",
    "M_FLOOR",
    "Phong",
    "with_values",
]
