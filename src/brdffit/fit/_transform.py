r"""Unconstrained coordinates for fitted parameters.

The solver works on unconstrained reals ``u``; each parameter is mapped to its
physical range by a smooth bijection, so no constraint is ever enforced by
clipping (clipping kills the gradient):

=================  ======================  ==========================
physical range     map ``x(u)``            used for
=================  ======================  ==========================
``x > 0``          ``exp(u)``              ``kd``, ``ks``, ``m``, ``shininess``
``x > 1``          ``1 + exp(u)``          ``eta``
``0 < x < 1``      ``1 / (1 + exp(-u))``   ``ks`` of the coupled Cook-Torrance
=================  ======================  ==========================

The log map makes a step in ``u`` a *relative* step in ``x``, which suits
parameters that span orders of magnitude (``m`` from 0.005 to 0.9, ``kd`` from
2e-4 to 0.4). The bounds are reached only in the limit ``u -> -inf`` (or
``+inf``): a parameter whose best value is exactly 0 keeps drifting and the fit
may report ``converged=False``.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

#: The transform kinds of the table above.
_KINDS = ("positive", "above_one", "unit")


class ParamSpec(NamedTuple):
    """One fitted parameter: its name, whether it has a channel axis, its range."""

    name: str
    per_channel: bool
    kind: str  # one of _KINDS

    @property
    def constraint(self) -> str:
        return {"positive": "> 0", "above_one": "> 1", "unit": "in (0, 1)"}[self.kind]


def to_physical(kind: str, u: ArrayLike) -> Array:
    """Map unconstrained ``u`` to the physical value (differentiable everywhere)."""
    u = jnp.asarray(u)
    if kind == "positive":
        return jnp.exp(u)
    if kind == "above_one":
        return 1.0 + jnp.exp(u)
    if kind == "unit":
        return 1.0 / (1.0 + jnp.exp(-u))
    raise ValueError(f"unknown transform kind {kind!r}; expected one of {_KINDS}")


class OutOfRange(ValueError):
    """A value outside its open range; ``column`` is the first offending column."""

    def __init__(self, column: int):
        super().__init__(f"column {column} is outside its open range")
        self.column = column


def to_unconstrained_columns(kinds: tuple[str, ...], x: ArrayLike) -> np.ndarray:
    """The inverse of :func:`to_physical` on the host, for every column of ``x``.

    ``x`` is ``(..., p)``, column ``j`` of kind ``kinds[j]``, and must lie strictly inside
    its range. The map is ``log(x - lo) - [unit] log(1 - x)``, with ``lo = 1`` for
    ``"above_one"`` and 0 otherwise, in one pass over every column: a fit converts all its
    starting values in one call (a call per parameter took 8 us each). Raises
    :class:`OutOfRange` naming the first column outside its range.
    """
    unknown = set(kinds) - set(_KINDS)
    if unknown:
        raise ValueError(f"unknown transform kind {unknown.pop()!r}; expected one of {_KINDS}")
    x = np.asarray(x, np.float64)
    lo = np.array([1.0 if k == "above_one" else 0.0 for k in kinds])
    unit = np.array([k == "unit" for k in kinds])
    ok = (x > lo) & ~(unit & (x >= 1.0)) & np.isfinite(x)
    if not ok.all():
        raise OutOfRange(int(np.argwhere(~ok)[0, -1]))
    if unit.any():
        return np.log(x - lo) - np.where(unit, np.log1p(-np.where(unit, x, 0.0)), 0.0)
    return np.log(x - lo)
