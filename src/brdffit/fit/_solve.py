"""The compiled solve: every start of one fit, through ``optimistix.least_squares``.

One jitted program per :class:`SolveConfig` and input shape:

1. **Explore.** With several starts (from the guess's grid search,
   :mod:`~brdffit.fit._guess`), each takes up to ``explore_steps`` accepted steps, one
   after another, and the one with the lowest cost is kept.
2. **Finish.** The kept start runs to convergence. Explore and finish are one loop over
   one ``optx.least_squares`` whose step budget is an input
   (:func:`~brdffit.fit._program._explore_and_finish`); optimistix's Dogleg, which has
   no budget, explores with its starts vmapped and finishes in a second solve.
3. **Summary.** At the solution: the pieces of the covariances (per-channel Gram
   matrices of one linearisation, :func:`~brdffit.fit._normal.channel_normal`), the RMSE per
   channel in sr^-1 and in the metric's units, the costs and optimistix's result.

The programs are compiled ahead of time (``jit(...).lower(...).compile()``) and kept
per shape, so a fit reports its compile time apart from its solve time. The traced
program is :mod:`~brdffit.fit._program`'s, imported only when a program is traced: a
process whose programs all come from the disk cache does not import optimistix.
"""

from __future__ import annotations

import functools
import threading
import time
from dataclasses import dataclass

import jax
import numpy as np

from .._aot import cached_compile, fingerprint, prefetch
from ._guess import grid_search
from ._layout import Layout
from ._residual import with_scale

#: Solver names (``fit(solver=...)``, ``--solver``) and what each is built from.
SOLVERS = ("levenberg-marquardt", "dogleg")


def check_solver(solver: str) -> str:
    if solver not in SOLVERS:
        options = ", ".join(repr(s) for s in SOLVERS)
        raise ValueError(f"`fit(solver=...)` must be one of {options}, got {solver!r}.")
    return solver


@dataclass(frozen=True)
class SolveConfig:
    """Everything static about a solve (hashable: with the input shapes it keys the program).

    ``metric`` is static: each metric compiles its own program, in which the residual
    fuses with the model.
    """

    layout: Layout
    metric: str
    solver: str
    max_steps: int
    rtol: float
    atol: float
    explore_steps: int = 8
    energy: str = "free"


@functools.lru_cache(maxsize=64)
def solve_fn(config: SolveConfig):
    """``f(y0s, template, data) -> outputs`` (jittable; ``data["scale"]`` added inside)."""
    return with_scale(config.metric, functools.partial(_traced_solve, config))


def _traced_solve(config: SolveConfig, y0s, template, data) -> dict:
    from ._program import solve  # optimistix only where a program is traced

    return solve(config, y0s, template, data)


def result_message(code: int) -> str:
    """optimistix's message for a :func:`~brdffit.fit._program.result_code`."""
    import optimistix as optx

    from ._program import RESULT_NAMES

    code = int(code)
    if code < 0:
        return "failed"
    return optx.RESULTS[getattr(optx.RESULTS, RESULT_NAMES[code])] or RESULT_NAMES[code]


def guess_fn(metric: str, gridded: tuple[str, ...], linear: tuple[str, ...]):
    """``f(template, data) -> (grid, scores, solved)`` (jittable), see :mod:`._guess`."""

    def fn(template, data):
        return grid_search(template, data, metric, gridded, linear)

    return fn


class Compiled:
    """Programs compiled ahead of time, by name and the abstract shapes of their arguments.

    ``call(key, fn, *args)`` compiles ``jax.jit(fn)`` for these argument shapes on first
    use (``key`` names the static configuration that ``fn`` closes over) and returns
    ``(outputs, compile_seconds)``; the compile time is 0 when it was compiled before.
    Compilation goes through :func:`brdffit._aot.cached_compile`: a fresh process loads
    the compiled program from disk instead of tracing and compiling it again (where the
    CLI has turned the cache on).
    """

    def __init__(self):
        self._programs: dict = {}
        self._locks: dict = {}  # one per program being compiled
        self._lock = threading.Lock()  # guards the two dicts

    @staticmethod
    def _full_key(key, args) -> tuple:
        leaves, treedef = jax.tree_util.tree_flatten(args)
        shapes = tuple((np.shape(a), getattr(a, "dtype", type(a))) for a in leaves)
        return key, treedef, shapes

    def call(self, key, fn, *args, full=None):
        """``(outputs, compile_seconds)``; ``full``: the key :meth:`prefetch` returned for
        arguments of the same shapes, if any."""
        full = self._full_key(key, args) if full is None else full
        seconds = 0.0
        with self._lock:
            program = self._programs.get(full)
            compiling = self._locks.setdefault(full, threading.Lock())
        if program is None:
            # one thread compiles a program; others wanting it wait, then reuse it, while
            # threads wanting other programs compile those at the same time
            with compiling:
                program = self._programs.get(full)
                if program is None:
                    t0 = time.perf_counter()
                    program = cached_compile("fit", (repr(key), *_FINGERPRINTS), fn, *args)
                    seconds = time.perf_counter() - t0
                    with self._lock:
                        self._programs[full] = program
        return program(*args), seconds

    def prefetch(self, key, fn, *args) -> tuple:
        """Start loading, in a thread, the stored program that ``call(key, fn, *args)``
        will need, if it is not compiled here yet (:func:`brdffit._aot.prefetch`).

        Returns the program's key in this cache, for :meth:`call`.
        """
        full = self._full_key(key, args)
        if full not in self._programs:
            prefetch("fit", (repr(key), *_FINGERPRINTS), fn, *args)
        return full

    def __len__(self) -> int:
        return len(self._programs)


#: The code a fit program is traced from, besides brdffit's own (which _aot hashes).
_FINGERPRINTS = tuple(fingerprint(p) for p in ("optimistix", "lineax", "equinox"))

#: The process-wide cache of compiled fit programs.
PROGRAMS = Compiled()


def to_host(tree):
    """``tree`` with its JAX arrays as numpy arrays (one transfer per leaf)."""
    if isinstance(tree, dict):  # a solve's outputs: a flat dict
        return {k: np.asarray(v) for k, v in tree.items()}
    return jax.tree_util.tree_map(np.asarray, tree)
