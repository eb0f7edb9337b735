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

#: Transform name -> (forward u -> x, inverse x -> u, human-readable range).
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


def to_unconstrained(kind: str, x: ArrayLike) -> np.ndarray:
    """Inverse of :func:`to_physical`, on the host; ``x`` must lie strictly inside its range."""
    x = np.asarray(x, np.float64)
    if kind == "positive":
        bad = ~(x > 0)
        out = np.log(np.where(bad, 1.0, x))
    elif kind == "above_one":
        bad = ~(x > 1)
        out = np.log(np.where(bad, 2.0, x) - 1.0)
    elif kind == "unit":
        bad = ~((x > 0) & (x < 1))
        xs = np.where(bad, 0.5, x)
        out = np.log(xs) - np.log1p(-xs)
    else:
        raise ValueError(f"unknown transform kind {kind!r}; expected one of {_KINDS}")
    if np.any(bad) or not np.all(np.isfinite(x)):
        raise ValueError(
            f"initial value {x} is outside the open range {ParamSpec('', False, kind).constraint}"
        )
    return out
