"""``filter_jit``: equinox's filter semantics on plain ``jax.jit``, and its leaf rule.

Array leaves of the arguments are traced; every other leaf (ints, strings, dtypes, static
options) is part of the compiled program's key, as with ``eqx.filter_jit``. The
difference: ``eqx.filter_jit`` returns a marker array beside the function's outputs, and
on the CPU that extra output changes XLA's layout assignment. A ``(N, 3)`` result was then
computed channel-major and copied to row-major afterwards, and a conductor's
``model(wi, wo)`` took twice as long as under ``jax.jit`` (benchmarks/results/notes.md).
:mod:`brdffit._aot` splits and rebuilds the arguments of its stored programs with the
same :func:`is_array` and :func:`rebuild`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Sequence

import jax
import numpy as np


def is_array(x) -> bool:
    """Whether a pytree leaf is traced (a JAX or numpy array, or a numpy scalar)."""
    return isinstance(x, jax.Array | np.ndarray | np.generic)


def rebuild(treedef, traced: Sequence[bool], arrays: Iterable, fixed: Iterable):
    """The pytree of ``treedef`` from its traced leaves ``arrays`` and its other leaves
    ``fixed``, each in leaf order (``traced[k]``: whether leaf ``k`` is an array)."""
    arrays, fixed = iter(arrays), iter(fixed)
    leaves = [next(arrays) if t else next(fixed) for t in traced]
    return jax.tree_util.tree_unflatten(treedef, leaves)


def filter_jit(fn: Callable) -> Callable:
    """``fn`` compiled once per structure and static leaves of its positional arguments."""

    @functools.partial(jax.jit, static_argnums=0)
    def run(static, arrays):
        treedef, traced, fixed = static
        return fn(*rebuild(treedef, traced, arrays, fixed))

    @functools.wraps(fn)
    def call(*args):
        leaves, treedef = jax.tree_util.tree_flatten(args)
        traced = tuple(is_array(x) for x in leaves)
        fixed = tuple(x for x, t in zip(leaves, traced, strict=True) if not t)
        arrays = [x for x, t in zip(leaves, traced, strict=True) if t]
        return run((treedef, traced, fixed), arrays)

    return call


__all__ = ["filter_jit", "is_array", "rebuild"]
