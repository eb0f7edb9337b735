r"""Parameter declarations: what a model's fields mean, and how a fitter moves them.

A model class declares each parameter once, as a field made by :func:`parameter`:

.. code-block:: python

    class Lambert(AbstractBRDF):
        kd: Array = parameter(per_channel=True, constraint=NonNegative(), default=0.5,
                              linear=True, doc="diffuse albedo")

The declaration (:class:`Param`) says

- whether the value is **per channel** (shape ``(C,)``) or **shared** (a scalar), and
  whether a shared one may be made per channel on request (``fit(per_channel=...)``);
- its **constraint**, from which its unconstrained coordinate follows (the fitter works
  in that coordinate, so a constraint is never enforced by clipping; STYLE §11):

  ======================  ===================================  =======================
  constraint              physical range                       ``x(u)``
  ======================  ===================================  =======================
  :class:`NonNegative`    ``x >= 0`` (0 only in the limit)     ``exp(u)``
  :class:`Positive`       ``x > 0``                            ``exp(u)``
  :class:`Above` ``lo``   ``x > lo``                           ``lo + exp(u)``
  :class:`Interval`       ``lo < x < hi``                      ``lo + (hi-lo) sigmoid(u)``
  :class:`IorFromF0`      ``eta(f0_lo) < eta < eta(f0_hi)``    ``eta_from_f0`` of an
                                                               :class:`Interval` in F0
  ======================  ===================================  =======================

- a **default** value, which builds a model with no arguments and starts a fit;
- whether the model is **linear** (affine) in it, jointly with the other linear ones
  (``f = b_0 + sum_j x_j b_j`` per channel, the ``b`` depending only on the nonlinear
  parameters): the fitter's initial guess then solves for it by least squares;
- a **grid** of candidate values for the initial guess of a nonlinear parameter.

The log map makes a step in ``u`` a relative step in ``x``, which suits parameters
that span orders of magnitude. An :class:`Interval` reaches its ends only as
``u -> +-inf``; a fitted value there is reported by the fit's ``at-bound`` check.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

#: The key of a parameter's :class:`Param` in its dataclass field's metadata.
_KEY = "brdffit.param"


class Constraint:
    """The range of a parameter and the smooth bijection ``x(u)`` from the reals onto it.

    Subclasses are frozen dataclasses (hashable: they key compiled fits).
    """

    #: Closed range accepted when a model is built (a fit stays inside the open one).
    lo: float = -math.inf
    hi: float = math.inf

    def to_physical(self, u: ArrayLike) -> Array:
        raise NotImplementedError

    def to_unconstrained(self, x: np.ndarray) -> np.ndarray:
        """The inverse on the host (float64 numpy); ``x`` must lie inside the open range."""
        raise NotImplementedError

    def contains(self, x: np.ndarray) -> np.ndarray:
        """Whether ``x`` lies strictly inside the range the transform reaches."""
        return (x > self.lo) & (x < self.hi) & np.isfinite(x)

    def admits(self, x: np.ndarray) -> np.ndarray:
        """Whether ``x`` is an acceptable value for a model (the closed range)."""
        return (x >= self.lo) & (x <= self.hi) & np.isfinite(x)

    def describe(self) -> str:
        raise NotImplementedError

    def bounded(self, lo: float | None, hi: float | None) -> Constraint:
        """This constraint with user bounds (``fit(bounds=...)``); ``None`` keeps an end."""
        lo = self.lo if lo is None else max(float(lo), self.lo)
        hi = self.hi if hi is None else min(float(hi), self.hi)
        if not lo < hi:
            raise ValueError(
                f"bounds ({lo}, {hi}) are empty or outside the range {self.describe()}"
            )
        if math.isinf(hi):
            return Above(lo) if lo > 0 or not isinstance(self, NonNegative) else self
        if math.isinf(lo):
            raise ValueError(f"a lower bound is needed with an upper bound {hi}")
        return Interval(lo, hi)


@dataclass(frozen=True)
class NonNegative(Constraint):
    """``x >= 0``; fitted as ``exp(u)``, so 0 is reached only in the limit."""

    lo: float = 0.0

    def to_physical(self, u):
        return jnp.exp(u)

    def to_unconstrained(self, x):
        return np.log(x)

    def contains(self, x):
        return (x > 0) & np.isfinite(x)

    def describe(self):
        return ">= 0"


@dataclass(frozen=True)
class Positive(NonNegative):
    """``x > 0``; fitted as ``exp(u)``."""

    def admits(self, x):
        return (x > 0) & np.isfinite(x)

    def describe(self):
        return "> 0"


@dataclass(frozen=True)
class Above(Constraint):
    """``x > lo``; fitted as ``lo + exp(u)``."""

    lo: float = 0.0

    def to_physical(self, u):
        return self.lo + jnp.exp(u)

    def to_unconstrained(self, x):
        return np.log(x - self.lo)

    def admits(self, x):
        return (x > self.lo) & np.isfinite(x)

    def describe(self):
        return f"> {self.lo:g}"


@dataclass(frozen=True)
class Interval(Constraint):
    """``lo < x < hi``; fitted as ``lo + (hi - lo) sigmoid(u)``."""

    lo: float = 0.0
    hi: float = 1.0

    def to_physical(self, u):
        return self.lo + (self.hi - self.lo) * _sigmoid(u)

    def to_unconstrained(self, x):
        t = (x - self.lo) / (self.hi - self.lo)
        return np.log(t) - np.log1p(-t)

    def describe(self):
        return f"in [{self.lo:g}, {self.hi:g}]"


@dataclass(frozen=True)
class IorFromF0(Constraint):
    r"""A relative index ``eta > 1`` fitted through its normal-incidence reflectance.

    ``F0 = ((eta - 1)/(eta + 1))^2`` is fitted in ``(f0_lo, f0_hi)`` by a sigmoid and
    ``eta = (1 + sqrt F0)/(1 - sqrt F0)`` derived from it. ``F0`` is what the data pin
    (the specular level at normal incidence); in ``eta - 1`` the optimum of a specular
    lobe with a free scale can run off to ``eta -> 1`` with the scale to infinity
    (``ks F`` stays finite), and a floor ``f0_lo > 0`` closes that direction.
    """

    f0_lo: float = 1e-4
    f0_hi: float = 0.995

    @property
    def lo(self) -> float:  # type: ignore[override]
        return float(_eta_from_f0(self.f0_lo))

    @property
    def hi(self) -> float:  # type: ignore[override]
        return float(_eta_from_f0(self.f0_hi))

    def to_physical(self, u):
        f0 = self.f0_lo + (self.f0_hi - self.f0_lo) * _sigmoid(u)
        s = jnp.sqrt(f0)
        return (1.0 + s) / (1.0 - s)

    def to_unconstrained(self, x):
        f0 = ((x - 1.0) / (x + 1.0)) ** 2
        t = (f0 - self.f0_lo) / (self.f0_hi - self.f0_lo)
        return np.log(t) - np.log1p(-t)

    def admits(self, x):
        return (x > 0) & np.isfinite(x)  # any index builds a model; fits keep eta > 1

    def describe(self):
        return f"> 1 (fitted as F0 in [{self.f0_lo:g}, {self.f0_hi:g}])"

    def bounded(self, lo, hi):
        f0 = [None if v is None else float(((v - 1.0) / (v + 1.0)) ** 2) for v in (lo, hi)]
        f0_lo = self.f0_lo if f0[0] is None else max(f0[0], self.f0_lo)
        f0_hi = self.f0_hi if f0[1] is None else min(f0[1], self.f0_hi)
        if not f0_lo < f0_hi:
            raise ValueError(
                f"bounds ({lo}, {hi}) are empty or outside the range {self.describe()}"
            )
        return IorFromF0(f0_lo, f0_hi)


def _sigmoid(u):
    # jax.nn.sigmoid: finite value and derivative for any u (1/(1 + exp(-u)) is not)
    return jax.nn.sigmoid(u)


def _eta_from_f0(f0: float) -> float:
    s = math.sqrt(f0)
    return (1.0 + s) / (1.0 - s)


@dataclass(frozen=True)
class Param:
    """The declaration of one model parameter (see the module docstring).

    Attributes:
        name: the field name (set by the model class).
        per_channel: the default layout: ``(C,)`` when true, a scalar otherwise.
        constraint: the range a fit moves in, and its transform.
        domain: the values a model may be built with (default: the constraint's closed
            range); wider than the fit range where a value evaluates but a fit should
            not go there (a roughness below the fit's floor, say).
        default: the value of a model built without it, and a fit's fallback start.
        linear: the model is affine in it, jointly with the other linear parameters.
        grid: candidate values for the initial guess of a nonlinear parameter.
        may_be_per_channel: a shared parameter that ``fit(per_channel=...)`` may split.
        doc: one line for ``--help`` and the docs.
    """

    name: str
    per_channel: bool
    constraint: Constraint
    default: float
    domain: Constraint | None = None
    linear: bool = False
    grid: tuple[float, ...] = ()
    may_be_per_channel: bool = False
    doc: str = ""

    def admits(self, x: np.ndarray) -> np.ndarray:
        """Whether a model may be built with ``x`` (the domain, or the constraint)."""
        return (self.domain or self.constraint).admits(x)

    def describe_domain(self) -> str:
        return (self.domain or self.constraint).describe()

    def shape(self, n_channels: int, per_channel: bool | None = None) -> tuple[int, ...]:
        split = self.per_channel if per_channel is None else per_channel
        return (n_channels,) if split else ()


def parameter(
    *,
    per_channel: bool,
    constraint: Constraint,
    default: float,
    domain: Constraint | None = None,
    linear: bool = False,
    grid: tuple[float, ...] = (),
    may_be_per_channel: bool = False,
    doc: str = "",
):
    """A model field that holds a declared parameter (a float array).

    The value is converted to a float64 numpy array when the model is built; concrete
    values are checked against the constraint's closed range by the model.
    """
    if not constraint.contains(np.asarray(default, np.float64)):
        raise ValueError(f"default {default} is outside {constraint.describe()}")
    param = Param(
        "",
        per_channel,
        constraint,
        float(default),
        domain,
        linear,
        tuple(float(g) for g in grid),
        may_be_per_channel or per_channel,
        doc,
    )
    return eqx.field(default=default, converter=_to_array, metadata={_KEY: param})


def _to_array(value):
    """Python numbers and lists become numpy arrays; arrays, tracers and sentinels pass.

    numpy, not JAX: building a model (as the fitter does for every result) then costs no
    device transfer, and JAX converts the leaves where it computes with them.
    """
    if isinstance(value, int | float | np.number | list | tuple):
        return np.asarray(value, np.float64)
    return value


def show(x) -> str:
    """A value for a message, without numpy reprs: ``0.1``, ``nan`` or ``[0.1, 0, 0.2]``."""
    x = np.asarray(x, np.float64)
    if x.ndim == 0:
        return f"{float(x):g}"
    return "[" + ", ".join(f"{v:g}" for v in x.ravel()) + "]"


@functools.cache
def declared(cls) -> tuple[Param, ...]:
    """The :class:`Param` of each declared field of a model class, in field order."""
    out = []
    for f in dataclasses.fields(cls):
        p = f.metadata.get(_KEY)
        if p is not None:
            out.append(Param(**{**p.__dict__, "name": f.name}))
    return tuple(out)


__all__ = [
    "Above",
    "Constraint",
    "Interval",
    "IorFromF0",
    "NonNegative",
    "Param",
    "Positive",
    "declared",
    "parameter",
    "show",
]
