"""``filter_jit``: equinox's filter semantics on plain ``jax.jit``.

Array leaves of the arguments are traced; every other leaf (ints, strings, dtypes, static
options) is part of the compiled program's key, as with ``eqx.filter_jit``. The
difference: ``eqx.filter_jit`` returns a marker array beside the function's outputs, and
on the CPU that extra output changes XLA's layout assignment. A ``(N, 3)`` result was then
computed channel-major and copied to row-major afterwards, and a conductor's
``model(wi, wo)`` took twice as long as under ``jax.jit`` (benchmarks/results/notes.md).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import equinox as eqx
import jax


def filter_jit(fn: Callable) -> Callable:
    """``fn`` compiled once per structure and static leaves of its positional arguments."""

    @functools.partial(jax.jit, static_argnums=0)
    def run(static, dynamic):
        treedef, traced, fixed = static
        arrays, others = iter(dynamic), iter(fixed)
        leaves = [next(arrays) if t else next(others) for t in traced]
        return fn(*jax.tree_util.tree_unflatten(treedef, leaves))

    @functools.wraps(fn)
    def call(*args):
        leaves, treedef = jax.tree_util.tree_flatten(args)
        traced = tuple(eqx.is_array(x) for x in leaves)
        fixed = tuple(x for x, t in zip(leaves, traced, strict=True) if not t)
        dynamic = [x for x, t in zip(leaves, traced, strict=True) if t]
        return run((treedef, traced, fixed), dynamic)

    return call


__all__ = ["filter_jit"]
