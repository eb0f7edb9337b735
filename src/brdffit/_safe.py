"""NaN-free elementary operations and dtype-dependent thresholds.

Every partial function in the kernels goes through this module. Each helper
uses the double-``where`` pattern (JAX FAQ, "Gradients contain NaN where using
``where``"): the unsafe branch is fed a harmless value, so neither the value nor
the gradient of the discarded branch can be NaN or Inf.

Shapes are jaxtyping annotations, checked in the tests: ``*#batch`` arguments
broadcast against each other and the result has their broadcast shape ``*batch``.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike
from jaxtyping import Float


def float_dtype(*xs: ArrayLike) -> np.dtype:
    """The floating dtype the arguments promote to (JAX's default float otherwise)."""
    dtype = jnp.result_type(*xs)
    if not jnp.issubdtype(dtype, jnp.floating):
        dtype = jnp.result_type(float)
    return np.dtype(dtype)


def eps(dtype) -> float:
    """Machine epsilon of ``dtype``; the one threshold the kernels scale from."""
    return float(jnp.finfo(dtype).eps)


def cos_floor(dtype) -> float:
    """Smallest cosine treated as above the horizon or as a valid divisor.

    Equal to machine epsilon: ``1/cos_floor**2`` stays finite in both float32
    (about 7e13) and float64 (about 2e31).
    """
    return eps(dtype)


def safe_sqrt(x: Float[ArrayLike, "*batch"]) -> Float[Array, "*batch"]:
    """``sqrt(max(x, 0))`` with a finite gradient (zero) at and below 0."""
    x = jnp.asarray(x)
    ok = x > 0
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, x, 1.0)), 0.0)


def safe_div(
    num: Float[ArrayLike, "*#batch"],
    den: Float[ArrayLike, "*#batch"],
    fallback: Float[ArrayLike, "*#batch"] = 0.0,
) -> Float[Array, "*batch"]:
    """``num / den`` where ``|den| > eps``, else ``fallback``; gradients stay finite."""
    den = jnp.asarray(den)
    ok = jnp.abs(den) > eps(float_dtype(num, den))
    return jnp.where(ok, num / jnp.where(ok, den, 1.0), fallback)


def safe_norm(v: Float[ArrayLike, "*batch 3"]) -> Float[Array, "*batch"]:
    """Euclidean norm over the last axis (size 3), finite gradient at the zero vector."""
    v = jnp.asarray(v)
    sq = v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1] + v[..., 2] * v[..., 2]
    return safe_sqrt(sq)


def safe_normalize(v: Float[ArrayLike, "*batch 3"]) -> Float[Array, "*batch 3"]:
    """``v / |v|`` over the last axis; the zero vector maps to zero (e.g. ``wi = -wo``)."""
    v = jnp.asarray(v)
    n = safe_norm(v)
    ok = n > eps(float_dtype(v))
    inv = jnp.where(ok, 1.0 / jnp.where(ok, n, 1.0), 0.0)
    return v * inv[..., None]


def safe_pow(
    base: Float[ArrayLike, "*#batch"], exponent: Float[ArrayLike, "*#batch"]
) -> Float[Array, "*batch"]:
    """``max(base, 0) ** exponent`` for ``exponent >= 0``, written as ``exp(e log b)``.

    Zero where ``base <= 0``; both gradients stay finite there. The gradient with
    respect to the exponent, ``b**e log b``, is the reason for the log form.
    """
    base = jnp.asarray(base)
    ok = base > 0
    b = jnp.where(ok, base, 1.0)
    return jnp.where(ok, jnp.exp(exponent * jnp.log(b)), 0.0)
