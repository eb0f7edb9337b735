"""``fit_many``: many tables with the same settings, on a loop path or a batched path.

- **Loop** (the default on a CPU): each table is solved by :func:`brdffit.fit`'s own
  program, one table per worker thread, one worker per core. Tables are padded with
  zero-weight rows to the call's largest, so one compiled program serves them all.
- **Batched** (the default on an accelerator, or ``batched=True``): chunks of tables are
  solved by one program vmapped over the tables. On a CPU this ran slower than the loop
  (86 tables of 20k samples: 9.3-9.5 s vmapped in pairs against 8.6 s on the loop,
  benchmarks/results/fit_acceptance.md): a vmapped while-loop runs every table until
  the slowest one stops, and a batch's Jacobians leave the cache.
"""

from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import replace

import jax
import numpy as np
from tqdm.auto import tqdm

from ._fit import guess, make_result, precision, prepare, solve_problem, start_points
from ._result import FitResult
from ._solve import PROGRAMS, solve_fn, to_host


def _pad(data: dict, n: int) -> dict:
    k = n - data["weight"].shape[0]
    if k == 0:
        return data
    dtype = data["weight"].dtype
    z = np.zeros((k, 3), dtype)
    z[:, 2] = 1.0  # a harmless direction (normal incidence) for the padding rows
    return {
        "wi": np.concatenate([data["wi"], z]),
        "wo": np.concatenate([data["wo"], z]),
        "values": np.concatenate(
            [data["values"], np.zeros((data["values"].shape[0], k), dtype)], 1
        ),
        "weight": np.concatenate([data["weight"], np.zeros(k, dtype)]),
    }


def fit_many(
    samples_list,
    model="cook-torrance",
    *,
    batched: bool | None = None,
    chunk_size: int = 16,
    workers: int | None = None,
    progress: bool | None = None,
    **kwargs,
) -> list[FitResult]:
    """Fit every table of ``samples_list`` with the same settings.

    Args:
        samples_list: a sequence of :class:`brdffit.Samples` with the same channels.
        model, **kwargs: as for :func:`brdffit.fit` (``init`` may be a list, one per table).
        batched: solve chunks of tables in one vmapped program (default: on an
            accelerator only; see the module docstring).
        chunk_size: tables per vmapped program on the batched path.
        workers: tables (loop path) or chunks (batched path) solved at the same time,
            each from its own thread (default: the CPU count on a CPU, 1 otherwise).
        progress: show a progress bar over tables (default: with more than one table).

    Returns:
        A list of :class:`FitResult`, in the order of ``samples_list``.
    """
    samples_list = list(samples_list)
    if not samples_list:
        return []
    throw = kwargs.pop("throw", False)
    inits = kwargs.pop("init", None)
    if not isinstance(inits, list | tuple):
        inits = [inits] * len(samples_list)
    if len(inits) != len(samples_list):
        raise ValueError(
            f"`fit_many(init=...)`: {len(inits)} inits for {len(samples_list)} tables."
        )
    problems = []
    for k, (s, init) in enumerate(zip(samples_list, inits, strict=True)):
        try:
            problems.append(prepare(s, model, init=init, **kwargs))
        except ValueError as err:
            raise ValueError(f"`fit_many`: table {k}: {err}") from None
    if len({(p.config, p.dtype) for p in problems}) != 1:
        raise ValueError("`fit_many`: the tables need one setting (channels, dtype, model).")
    n_max = max(p.data["weight"].shape[0] for p in problems)
    problems = [replace(p, data=_pad(p.data, n_max)) for p in problems]
    backend = jax.default_backend()
    if batched is None:
        batched = backend != "cpu"
    if workers is None:
        workers = (os.cpu_count() or 1) if backend == "cpu" else 1
    if int(workers) < 1:
        raise ValueError(f"`fit_many(workers=...)` must be >= 1, got {workers}.")
    if int(chunk_size) < 1:
        raise ValueError(f"`fit_many(chunk_size=...)` must be >= 1, got {chunk_size}.")
    groups = (
        [problems[i : i + chunk_size] for i in range(0, len(problems), chunk_size)]
        if batched
        else [[p] for p in problems]
    )
    if progress is None:
        progress = len(problems) > 1

    def solve(group):
        t0 = time.perf_counter()
        if batched:
            outs, compile_s = _solve_batch(group)
        else:
            out, compile_s = solve_problem(group[0])
            outs = [out]
        seconds = (time.perf_counter() - t0 - compile_s) / len(group)
        return [make_result(p, o, seconds, compile_s) for p, o in zip(group, outs, strict=True)]

    by_group = {}
    bar = tqdm(total=len(problems), disable=not progress, file=sys.stderr, desc="fit_many")
    with ThreadPoolExecutor(max_workers=min(int(workers), len(groups))) as pool:
        futures = {pool.submit(solve, g): i for i, g in enumerate(groups)}
        for future in as_completed(futures):
            by_group[futures[future]] = future.result()
            bar.update(len(by_group[futures[future]]))
    bar.close()
    results = [r for i in range(len(groups)) for r in by_group[i]]
    if throw:
        bad = [k for k, r in enumerate(results) if not r.converged]
        if bad:
            raise RuntimeError(
                f"`fit_many`: tables {bad} did not converge: {results[bad[0]].message}"
            )
    return results


def _stack(trees):
    return jax.tree_util.tree_map(lambda *a: np.stack([np.asarray(x) for x in a]), *trees)


def _solve_batch(group) -> tuple[list[dict], float]:
    """One vmapped program over the tables of ``group`` (all starts of each)."""
    first = group[0]
    with precision(first.dtype):
        seconds = 0.0
        y0s = []
        for p in group:
            guessed, s = guess(p)
            seconds += s
            y0s.append(start_points(p, guessed))
        n_starts = min(len(y) for y in y0s)  # the same count for every table
        y0s = np.stack([y[:n_starts] for y in y0s])
        templates = _stack([p.template for p in group])
        data = _stack([p.data for p in group])
        fn = jax.vmap(solve_fn(first.config))
        out, more = PROGRAMS.call(("batch", first.config), fn, y0s, templates, data)
        out = to_host(out)
    # np.asarray keeps 0-d arrays (not numpy scalars), which optimistix RESULTS can name
    return [
        jax.tree_util.tree_map(lambda a, i=i: np.asarray(a[i]), out) for i in range(len(group))
    ], (seconds + more)
