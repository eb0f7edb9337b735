"""``fit_many``: many tables in one vmapped solve.

Tables are cut to their fit domains, padded to one sample count with
zero-weight rows (which contribute nothing to the residual, the guess or the
statistics), stacked, and solved in chunks of equal shape, so one compilation
serves every chunk. The last chunk is filled up with copies whose results are
dropped. A progress bar (tqdm, stderr) runs over the chunks when there is more
than one.
"""

from __future__ import annotations

import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
from tqdm.auto import tqdm

from ._fit import make_result, precision, prepare, start_points, with_scale
from ._result import FitResult
from ._solve import compiled_guess, compiled_solve

#: Rough bytes per padded sample, residual channel, parameter and start that one solve holds.
_BYTES_PER_ENTRY = 8 * 4
_CHUNK_BYTES = 512 * 2**20
#: A vmapped solve runs until its slowest table stops, so one table that needs
#: max_steps holds up the whole chunk; small chunks bound that waste.
_MAX_CHUNK = 8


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
    progress: bool | None = None,
    **kwargs,
) -> list[FitResult]:
    """Fit every table of ``samples_list`` with the same settings, in one batched solve.

    Args:
        samples_list: a sequence of :class:`brdffit.Samples` with the same channels.
        model, **kwargs: as for :func:`brdffit.fit` (``init`` may be a list, one per table).
        chunk_size: tables per vmapped call (default: at most 8, and as many as fit in
            about 512 MiB). A chunk runs until its slowest table stops.
        progress: show a progress bar over chunks (default: when there are several).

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
    if chunk_size is None:
        per_table = n_max * n_ch * max(config.spec.n_params, 1) * problems[0].multistart
        by_memory = _CHUNK_BYTES // (per_table * _BYTES_PER_ENTRY)
        chunk_size = max(1, min(len(problems), _MAX_CHUNK, by_memory))
    chunk_size = int(chunk_size)
    n_chunks = -(-len(problems) // chunk_size)
    if progress is None:
        progress = n_chunks > 1

    t0 = time.perf_counter()
    guess_fn = compiled_guess(config.spec, True)
    solve_fn = compiled_solve(config, True)
    outs = []
    bar = tqdm(total=len(problems), disable=not progress, file=sys.stderr, desc="fit_many")
    for c in range(n_chunks):
        with precision(problems[0].dtype):
            outs += _solve_chunk(problems, c, chunk_size, n_max, guess_fn, solve_fn)
        bar.update(min(chunk_size, len(problems) - c * chunk_size))
    bar.close()
    seconds = (time.perf_counter() - t0) / len(problems)
    results = [make_result(p, o, seconds) for p, o in zip(problems, outs, strict=True)]
    if throw:
        bad = [k for k, r in enumerate(results) if not r.converged]
        if bad:
            raise RuntimeError(
                f"`fit_many`: tables {bad} did not converge: {results[bad[0]].message}"
            )
    return results


def _solve_chunk(problems, c, chunk_size, n_max, guess_fn, solve_fn) -> list[dict]:
    """Solve chunk ``c``; returns the host outputs of its real (not filler) tables."""
    chunk = problems[c * chunk_size : (c + 1) * chunk_size]
    filled = chunk + [chunk[-1]] * (chunk_size - len(chunk))  # one shape for every chunk
    datas = [
        with_scale(p, {k: jnp.asarray(v) for k, v in _pad(p.data, n_max).items()}) for p in filled
    ]
    data = {k: jnp.stack([d[k] for d in datas]) for k in datas[0] if k != "metric"}
    data["metric"] = datas[0]["metric"]  # one metric for all tables (unbatched)
    names = set(filled[0].config.spec.fitted_names)
    complete = all(names <= set(p.init) for p in filled)  # every start given: no guess
    guessed = None if complete else jax.device_get(guess_fn(data))
    y0s, fixed = [], []
    for i, p in enumerate(filled):
        g = {} if complete else jax.tree_util.tree_map(lambda a, i=i: a[i], guessed)
        y, f = start_points(p, g)
        y0s.append(y)
        fixed.append(f)
    out = jax.device_get(solve_fn(_stack(y0s), _stack(fixed), data))
    return [jax.tree_util.tree_map(lambda a, i=i: a[i], out) for i in range(len(chunk))]


def _stack(trees):
    return jax.tree_util.tree_map(lambda *a: np.stack(a), *trees)
