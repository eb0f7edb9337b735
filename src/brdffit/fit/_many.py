"""``fit_many``: many tables in one vmapped solve, segment by segment.

On a CPU backend, by default, each table is solved by the program of :func:`brdffit.fit`
(its multistarts vmapped), one table per worker thread, with one worker per core: there
a vmapped batch of tables runs slower per table than one table (measured on 20k-sample
tables, 16 of them: 1.86-1.89 s in vmapped batches of 2 against 1.70-1.79 s for a loop
of ``fit``), while two threads each solving one table at a time took 1.45-1.49 s.
Passing ``chunk_size`` (or running on an accelerator) selects the batched path below.

Tables are cut to their fit domains, padded to one sample count with
zero-weight rows (which contribute nothing to the residual, the guess or the
statistics), stacked, and solved in chunks of equal shape, so one compilation
serves every chunk. The last chunk is filled up with copies whose results are
dropped. ``workers`` threads solve chunks at the same time (by default one per
core on a CPU backend, where chunks are kept small, and one on an accelerator,
where a chunk is as large as memory allows). A progress bar (tqdm, stderr) runs
over the tables when there is more than one chunk.

A vmapped while-loop runs every table until the slowest one stops, so phase 2
of the solve (the best start running to convergence) goes in segments of
``_SEGMENT_STEPS`` steps: after each, the tables that stopped (converged, or
failed for a reason other than the step limit) leave the batch, and the others
are re-packed, with their optimistix solver state, into a batch padded to a
power of two (so only a few shapes compile). Each table takes exactly the steps
of one uninterrupted solve; only the wasted lockstep steps are saved.
"""

from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import replace

import jax
import jax.numpy as jnp
import numpy as np
from tqdm.auto import tqdm

from ._fit import make_result, precision, prepare, solve_problem, start_points
from ._result import FitResult
from ._solve import compiled_guess, compiled_segments, to_host

#: Rough bytes per padded sample, residual channel, parameter and start that one solve holds.
_BYTES_PER_ENTRY = 8 * 4
#: Memory one chunk may hold: on an accelerator, as much as is useful; on a CPU, little,
#: since a batch whose Jacobians leave the cache runs slower per table than a small one
#: (measured: 8 tables x 16.5k samples took 1.7x the time per table of 1 table).
_CHUNK_BYTES_CPU = 64 * 2**20
_CHUNK_BYTES_ACCELERATOR = 512 * 2**20
#: Tables per chunk at most; a chunk's tables start together and are re-packed
#: between segments, so a table that needs max_steps holds up only its own batch.
_MAX_CHUNK = 32
#: Solver steps per segment: between segments the finished tables leave the batch.
_SEGMENT_STEPS = 32


def _pad(data: dict, n: int) -> dict:
    k = n - data["values"].shape[0]
    if k == 0:
        return data
    dtype = data["values"].dtype
    z = np.zeros((k, 3), dtype)
    z[:, 2] = 1.0  # a harmless direction (normal incidence) for the padding rows
    return {
        "wi": np.concatenate([data["wi"], z]),
        "wo": np.concatenate([data["wo"], z]),
        "values": np.concatenate(
            [data["values"], np.zeros((k,) + data["values"].shape[1:], dtype)]
        ),
        "weight": np.concatenate([data["weight"], np.zeros(k, dtype)]),
    }


def fit_many(
    samples_list,
    model="cook-torrance",
    *,
    chunk_size: int | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    **kwargs,
) -> list[FitResult]:
    """Fit every table of ``samples_list`` with the same settings, in batched solves.

    All tables of a chunk explore their multistarts together (vmapped); the best start
    of each then continues in segments of 32 steps, between which the finished tables
    leave the batch and the rest are re-packed (see the module docstring). Iterations
    add up over the segments; a table that used all ``max_steps`` reports
    ``converged=False`` with optimistix's max-steps message.

    Args:
        samples_list: a sequence of :class:`brdffit.Samples` with the same channels.
        model, **kwargs: as for :func:`brdffit.fit` (``init`` may be a list, one per table).
        chunk_size: tables solved together in one vmapped solve (default: on a CPU
            backend none, each table with ``fit``'s program, see the module docstring;
            on an accelerator at most 32, as many as fit in about 512 MiB). Given on a
            CPU, at most as many as fit in about 64 MiB.
        workers: chunks (or, by default on a CPU, tables) solved at the same time, each
            from its own thread (default: the CPU count on a CPU, 1 on an accelerator).
            float32 fits, whose steps use a QR solve, always run on one worker (see the
            code).
        progress: show a progress bar over tables (default: when there are several chunks).

    Returns:
        A list of :class:`FitResult`, in the order of ``samples_list``. ``seconds`` of
        each is the wall time of the whole call divided by the number of tables.
    """
    samples_list = list(samples_list)
    if not samples_list:
        return []
    throw = kwargs.pop("throw", False)
    model_options = kwargs.pop("model_options", None)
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
            problems.append(prepare(s, model, init=init, model_options_=model_options, **kwargs))
        except ValueError as err:
            raise ValueError(f"`fit_many`: table {k}: {err}") from None
    configs = {p.config for p in problems}
    if len(configs) != 1:
        raise ValueError(
            "`fit_many`: the tables need one setting (channels, dtype, model); got "
            f"{len(configs)} different ones."
        )
    config = problems[0].config
    n_max = max(p.data["values"].shape[0] for p in problems)
    n_ch = problems[0].data["values"].shape[1]
    backend = jax.default_backend()
    # on a CPU the default solves each table with fit()'s own program, one at a time
    # (see the module docstring); an explicit chunk_size, or an accelerator, batches
    one_by_one = chunk_size is None and backend == "cpu"
    if workers is None:
        workers = (os.cpu_count() or 1) if backend == "cpu" else 1
    workers = int(workers)
    if workers < 1:
        raise ValueError(f"`fit_many(workers=...)` must be >= 1, got {workers}.")
    if not config.normal_equations:
        # QR solves (float32) run on one worker: two threads each running a vmapped
        # optimistix solve with lineax.QR deadlocked in XLA (jax 0.10.2, CPU; seen with
        # fit() from two threads too), while the normal-equation solves of float64 ran
        # concurrently without trouble in every run
        workers = 1
    if one_by_one:
        chunk_size = 1
    if chunk_size is None:
        per_table = n_max * n_ch * max(config.spec.n_params, 1) * problems[0].multistart
        budget = _CHUNK_BYTES_CPU if backend == "cpu" else _CHUNK_BYTES_ACCELERATOR
        by_memory = budget // (per_table * _BYTES_PER_ENTRY)
        by_workers = -(-len(problems) // workers) if backend == "cpu" else len(problems)
        chunk_size = max(1, min(len(problems), _MAX_CHUNK, by_memory, by_workers))
    chunk_size = int(chunk_size)
    n_chunks = -(-len(problems) // chunk_size)
    if progress is None:
        progress = n_chunks > 1

    t0 = time.perf_counter()
    if one_by_one:

        def solve(c):
            # padded to the call's largest table, as in a batch: one program for all
            # (a loop of fit compiles once per fit-domain size)
            problem = problems[c]
            return [solve_problem(replace(problem, data=_pad(problem.data, n_max)))]

    else:
        guess_fn = compiled_guess(config.spec, True)
        solve_fns = compiled_segments(config, _SEGMENT_STEPS)

        def solve(c):
            with precision(problems[0].dtype):  # thread-local: entered in the worker
                return _solve_chunk(problems, c, chunk_size, n_max, guess_fn, solve_fns)

    by_chunk = {}
    bar = tqdm(total=len(problems), disable=not progress, file=sys.stderr, desc="fit_many")
    with ThreadPoolExecutor(max_workers=min(workers, n_chunks)) as pool:
        futures = {pool.submit(solve, c): c for c in range(n_chunks)}
        for future in as_completed(futures):
            by_chunk[futures[future]] = future.result()
            bar.update(len(by_chunk[futures[future]]))
    bar.close()
    outs = [o for c in range(n_chunks) for o in by_chunk[c]]
    seconds = (time.perf_counter() - t0) / len(problems)
    results = [make_result(p, o, seconds) for p, o in zip(problems, outs, strict=True)]
    if throw:
        bad = [k for k, r in enumerate(results) if not r.converged]
        if bad:
            raise RuntimeError(
                f"`fit_many`: tables {bad} did not converge: {results[bad[0]].message}"
            )
    return results


def _solve_chunk(problems, c, chunk_size, n_max, guess_fn, solve_fns) -> list[dict]:
    """Solve chunk ``c``; returns the host outputs of its real (not filler) tables."""
    chunk = problems[c * chunk_size : (c + 1) * chunk_size]
    filled = chunk + [chunk[-1]] * (chunk_size - len(chunk))  # one shape for every chunk
    datas = [_pad(p.data, n_max) for p in filled]
    # on the device once: the guess, every segment and the finish all read it
    data = jax.device_put({k: np.stack([d[k] for d in datas]) for k in datas[0]})
    names = set(filled[0].config.spec.fitted_names)
    complete = all(names <= set(p.init) for p in filled)  # every start given: no guess
    guessed = None if complete else to_host(guess_fn(data))
    y0s, fixed = [], []
    for i, p in enumerate(filled):
        g = {} if complete else jax.tree_util.tree_map(lambda a, i=i: a[i], guessed)
        y, f = start_points(p, g)
        y0s.append(y)
        fixed.append(f)
    out = _solve_segments(solve_fns, _stack(y0s), _stack(fixed), data, len(chunk))
    # np.asarray keeps 0-d arrays (not NumPy scalars), which optimistix's RESULTS can name
    return [jax.tree_util.tree_map(lambda a, i=i: np.asarray(a[i]), out) for i in range(len(chunk))]


def _solve_segments(solve_fns, y0s, fixed, data, n_real) -> dict:
    """Solve a chunk segment by segment, re-packing the unfinished tables each time.

    Returns the host outputs of every table of the chunk (filler copies included).
    """
    begin, advance, finish = solve_fns
    fixed = jax.tree_util.tree_map(jnp.asarray, fixed)
    carry = begin(y0s, fixed, data)
    done = np.asarray(carry["done"]).copy()
    done[n_real:] = True  # filler copies: their results are dropped
    size = len(done)
    while not done.all():
        active = np.flatnonzero(~done)
        n = 1 << (len(active) - 1).bit_length()  # a power of two, so shapes repeat
        n = min(n, size)
        idx = np.concatenate([active, np.full(n - len(active), active[-1])])
        sub_carry, sub_fixed, sub_data = _take((carry, fixed, data), idx)
        sub = advance(sub_carry, sub_fixed, sub_data)
        # the padding rows (repeats) are dropped: their index points past the end
        carry = _put(carry, np.where(np.arange(n) < len(active), idx, size), sub)
        done[active] = np.asarray(sub["done"])[: len(active)]
    return to_host(finish(carry, fixed, data))


@jax.jit
def _take(tree, idx):
    """Rows ``idx`` of every leaf (one compiled gather per batch size)."""
    return jax.tree_util.tree_map(lambda a: a[idx], tree)


@jax.jit
def _put(tree, idx, sub):
    """``tree`` with rows ``idx`` replaced by those of ``sub``; out-of-range rows are dropped."""
    return jax.tree_util.tree_map(lambda a, b: a.at[idx].set(b, mode="drop"), tree, sub)


def _stack(trees):
    return jax.tree_util.tree_map(lambda *a: np.stack(a), *trees)
