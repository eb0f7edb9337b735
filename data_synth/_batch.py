"""Run a JAX function on ``numpy`` batches in float64, compiled once per size bucket.

Geometry and evaluation calls come with every sample count. Run eagerly, JAX
compiles each primitive for each new shape; jitted at the exact shape, it
compiles the whole function for each new count. Instead each batch is padded to
the next power of two (at least ``MIN_BUCKET``), so a handful of compilations
serve every count, and the padding is sliced off the results.
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import numpy as np

#: Smallest padded batch.
MIN_BUCKET = 1024


def bucket(n: int) -> int:
    """The padded size of a batch of ``n``: the next power of two, at least ``MIN_BUCKET``."""
    return max(MIN_BUCKET, 1 << max(n - 1, 0).bit_length())


@functools.cache
def _jitted(fn):
    return eqx.filter_jit(fn)


def call(fn, *arrays, pad_value=0.0, static=()):
    """``fn(*static, *arrays)`` in float64 with the leading axis padded to :func:`bucket`.

    Args:
        fn: a JAX function of arrays sharing a leading axis of length ``n``;
            it returns an array or a tuple of arrays with that leading axis.
        arrays: ``numpy`` arrays, each of leading length ``n``.
        pad_value: fill of the padding rows (e.g. a valid direction ``(0, 0, 1)``).
        static: leading arguments passed unchanged (e.g. the model, a pytree).

    Returns:
        ``numpy`` float64 array(s) of leading length ``n``.
    """
    n = arrays[0].shape[0]
    size = bucket(n)
    padded = []
    for a in arrays:
        a = np.asarray(a, np.float64)
        fill = np.broadcast_to(np.asarray(pad_value, np.float64), (size - n,) + a.shape[1:])
        padded.append(np.concatenate([a, fill]))
    with jax.enable_x64(True):
        out = _jitted(fn)(*static, *padded)
        if isinstance(out, tuple):
            return tuple(np.asarray(o, np.float64)[:n] for o in out)
        return np.asarray(out, np.float64)[:n]
