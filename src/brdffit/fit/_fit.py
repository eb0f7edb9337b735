r"""``fit``: recover analytic BRDF parameters from a table of samples.

The problem solved is

.. math:: \min_u \sum_{k \in \mathcal{D}} \sum_c \big(w_k\, \rho(f_c(\omega_{i,k}, \omega_{o,k};
          x(u)), f_{ref,k,c}, \cos\theta_{i,k})\big)^2

over the fit domain :math:`\mathcal{D}` (samples with ``theta_i`` and ``theta_o`` at
or below ``max_theta``, default 80°), where ``rho`` is the metric residual
(:mod:`~brdffit.fit._metrics`), ``w`` the optional weights and ``x(u)`` the
transform to physical parameters (:mod:`~brdffit.fit._transform`).

Why 80°: real rigs barely measure beyond, and the V-cavity Cook-Torrance diverges
there (``G`` stays near 1 while ``1/(cos_i cos_o)`` explodes), so a few grazing
cells would otherwise carry most of the squared error and distort the fit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .._models import AbstractBRDF
from .._samples import Samples
from ._init import starts
from ._metrics import check_metric
from ._parameters import ModelSpec, model_options, model_values
from ._result import FitResult
from ._solve import SolveConfig, check_solver, compiled_guess, compiled_solve, to_host
from ._transform import OutOfRange, to_unconstrained_columns

_COVARIANCES = ("sandwich", "classic")


@dataclass
class Problem:
    """One validated fit problem, ready for the compiled solve (host arrays)."""

    config: SolveConfig
    metric: str
    init: dict  # user-supplied physical starting values (may be partial)
    fixed: tuple[str, ...]
    multistart: int
    data: dict  # wi, wo, values, weight (fit domain only)
    n_samples: int
    max_theta: float
    covariance: str
    channels: tuple
    dtype: np.dtype


def precision(dtype):
    """A context in which the solve traces: x64 off for float32 fits.

    optimistix creates its internal scalars (step sizes, damping) in JAX's default
    float; with x64 on they would be float64 and clash with float32 parameters.
    """
    return jax.enable_x64(np.dtype(dtype) == np.float64)


def _tolerances(dtype) -> tuple[float, float]:
    """``(rtol, atol)`` of the Cauchy termination; residuals are scaled to RMS 1."""
    if np.dtype(dtype) == np.float64:
        return 1e-8, 1e-10
    return 1e-5, 1e-6


def _resolve_dtype(dtype, values) -> np.dtype:
    if dtype is None:
        dtype = values.dtype if np.issubdtype(values.dtype, np.floating) else jnp.result_type(float)
    dtype = np.dtype(dtype)
    if not np.issubdtype(dtype, np.floating):
        raise ValueError(f"`fit(dtype=...)` must be a floating dtype, got {dtype}.")
    if dtype == np.float64 and not jax.config.jax_enable_x64:
        raise ValueError(
            "`fit(dtype=float64)` needs JAX's x64 mode: "
            "call jax.config.update('jax_enable_x64', True) first."
        )
    return dtype


def prepare(
    samples,
    model="cook-torrance",
    *,
    metric="cosine-weighted",
    solver="levenberg-marquardt",
    init=None,
    fixed=(),
    coupled=False,
    eta_per_channel=False,
    multistart=8,
    dtype=None,
    max_steps=256,
    max_theta=80.0,
    covariance="sandwich",
    model_options_=None,
) -> Problem:
    """Validate the arguments of :func:`fit` and cut the table to the fit domain."""
    check_metric(metric)
    check_solver(solver)
    if covariance not in _COVARIANCES:
        raise ValueError(
            f"`fit(covariance=...)` must be 'sandwich' or 'classic', got {covariance!r}."
        )
    if not isinstance(samples, Samples):
        raise ValueError(f"`fit(samples)` must be a brdffit.Samples, got {type(samples).__name__}.")
    if int(multistart) < 1:
        raise ValueError(f"`fit(multistart=...)` must be >= 1, got {multistart!r}.")
    if int(max_steps) < 1:
        raise ValueError(f"`fit(max_steps=...)` must be >= 1, got {max_steps!r}.")
    if not 0.0 < float(max_theta) <= 90.0:
        raise ValueError(f"`fit(max_theta=...)` must be in (0, 90] degrees, got {max_theta!r}.")

    # the model: a name, or an object whose options and values are used
    options = dict(model_options_ or {})
    start = {}
    if isinstance(model, AbstractBRDF):
        options = {**model_options(model), **options}
        start = model_values(model)
        name = model.name
    elif isinstance(model, str):
        name = model
    else:
        raise ValueError(f"`fit(model=...)` must be a model name or object, got {model!r}.")
    if isinstance(init, AbstractBRDF):
        init = model_values(init)
    if init is not None and not isinstance(init, dict):
        raise ValueError(f"`fit(init=...)` must be a dict or a model object, got {init!r}.")
    start.update({k: np.asarray(v, np.float64) for k, v in (init or {}).items()})

    values = np.asarray(samples.values)
    n_ch = values.shape[1]
    spec = ModelSpec.make(
        name, options, coupled=coupled, eta_per_channel=eta_per_channel, n_channels=n_ch
    )
    if spec.coupled:
        start.pop("kd", None)  # derived from ks and eta in the coupled form
    unknown = sorted(set(start) - set(spec.fitted_names))
    if unknown:
        raise ValueError(
            f"`fit(init=...)`: {name!r} fits {list(spec.fitted_names)}, got unknown {unknown}."
        )
    for k, v in start.items():
        if v.size > 1 and (v.ndim != 1 or v.size != n_ch):
            raise ValueError(
                f"`fit`: the samples have {n_ch} channel(s) {samples.channels!r} but the "
                f"model/init gives {k!r} with {v.size} values; pass a {n_ch}-channel model."
            )
        if v.size > 1 and not spec.shape(k):
            raise ValueError(f"`fit(init=...)`: {k!r} is shared by the channels, got {v}.")
    fixed = tuple(fixed)
    for k in fixed:
        if k not in spec.fitted_names:
            raise ValueError(
                f"`fit(fixed=...)`: {name!r}{' (coupled)' if coupled else ''} fits "
                f"{list(spec.fitted_names)}, got {k!r}."
            )
        if k not in start:
            raise ValueError(
                f"`fit(fixed=...)`: {k!r} is held at its init value, but `init` gives none."
            )
    free = tuple(n for n in spec.fitted_names if n not in fixed)
    if not free:
        raise ValueError("`fit(fixed=...)` holds every parameter; nothing is left to fit.")

    # bad values (one pass when there are none)
    if not np.isfinite(values).all():
        nan = np.isnan(values)
        if nan.any():
            row = int(np.argwhere(nan)[0, 0])
            raise ValueError(
                f"`fit(samples)`: values hold {int(nan.sum())} NaN (first at sample {row}); "
                "mask invalid cells with Samples.select before fitting."
            )
        row = int(np.argwhere(~np.isfinite(values))[0, 0])
        raise ValueError(f"`fit(samples)`: values hold Inf (first at sample {row}).")
    weight = None if samples.weight is None else np.asarray(samples.weight, np.float64)
    if weight is not None and not (np.all(np.isfinite(weight)) and np.all(weight >= 0)):
        raise ValueError("`fit(samples)`: weights must be finite and >= 0.")

    # the fit domain: theta <= max_theta as a cosine bound (the 1e-9° slack keeps a table
    # on an exact 80° grid line in)
    wi, wo = np.asarray(samples.wi, np.float64), np.asarray(samples.wo, np.float64)
    cos_max = max(math.cos(math.radians(float(max_theta) + 1e-9)), 0.0)
    lowest = np.minimum(wi[:, 2], wo[:, 2])
    keep = (lowest >= cos_max) & (lowest > 0) if cos_max == 0.0 else lowest >= cos_max
    if not keep.all():
        # np.compress: a boolean row index copies (N, 3) arrays 4x slower (3 ms at 1e5)
        wi, wo, values = (np.compress(keep, a, axis=0) for a in (wi, wo, values))
        weight = None if weight is None else np.compress(keep, weight)
    if weight is None:  # every sample counts
        n_used = len(values)
        weight = np.ones(n_used)
        zero = n_used > 0 and not values.any()
    else:
        used = weight > 0
        n_used = int(np.count_nonzero(used))
        zero = n_used > 0 and not np.any(values[used] != 0)
    n_free = sum(math.prod(spec.shape(n)) for n in free)
    if n_used < n_free:
        raise ValueError(
            f"`fit(samples)`: {n_used} valid samples with theta_i, theta_o <= {max_theta:g}° "
            f"(of {len(samples)}), fewer than the {n_free} free parameters."
        )
    if zero:
        raise ValueError(
            "`fit(samples)`: every value in the fit domain is zero; there is nothing to fit."
        )
    if metric == "log" and np.any(values * wi[:, 2:3] * (weight > 0)[:, None] <= -1):
        raise ValueError("`fit(metric='log')` needs f cos theta_i > -1 for every sample.")

    dtype = _resolve_dtype(dtype, values)
    rtol, atol = _tolerances(dtype)
    normal = np.dtype(dtype) == np.float64
    config = SolveConfig(
        spec, free, solver, int(max_steps), rtol, atol, metric=metric, normal_equations=normal
    )
    data = {
        "wi": wi.astype(dtype, copy=False),
        "wo": wo.astype(dtype, copy=False),
        "values": values.astype(dtype, copy=False),
        "weight": weight.astype(dtype, copy=False),
    }
    return Problem(
        config=config,
        metric=metric,
        init=start,
        fixed=fixed,
        multistart=int(multistart),
        data=data,
        n_samples=n_used,
        max_theta=float(max_theta),
        covariance=covariance,
        channels=tuple(samples.channels),
        dtype=dtype,
    )


def _unconstrained(spec, names: list, x, phys: dict) -> np.ndarray:
    """``to_unconstrained_columns`` of ``x`` (columns named ``names``), with an error that
    names the parameter and the value given."""
    try:
        return to_unconstrained_columns(tuple(spec.param(n).kind for n in names), x)
    except OutOfRange as err:
        name = names[err.column]
        raise ValueError(
            f"`fit(init=...)`: {name!r}: initial value {phys[name]} is outside the open "
            f"range {spec.param(name).constraint}"
        ) from None


def start_points(problem: Problem, guessed: dict) -> tuple[np.ndarray, dict]:
    """Unconstrained ``(y0s, fixed)``: the ``(S, p)`` multistarts of the free coordinates,
    flat in ``config.free`` order (the solver iterates on one flat vector), and the
    fixed values (in physical units: they are held exactly)."""
    spec, free = problem.config.spec, problem.config.free
    phys = {}
    for name in spec.fitted_names:
        value = problem.init.get(name, guessed.get(name))
        phys[name] = np.broadcast_to(np.asarray(value, np.float64), spec.shape(name))
    # the starting values themselves first (fixed ones too), so that a range error names
    # the value given; then the perturbed starts, all in one call
    names = [n for n in spec.fitted_names for _ in range(phys[n].size)]
    x = np.concatenate([phys[n].ravel() for n in spec.fitted_names])
    u = _unconstrained(spec, names, x, phys)
    if problem.multistart == 1:
        y0s = u[[n in free for n in names]][None]
    else:
        points = starts(spec, phys, problem.multistart)
        columns = [np.stack([p[n] for p in points]).reshape(len(points), -1) for n in free]
        y0s = _unconstrained(spec, [n for n in names if n in free], np.hstack(columns), phys)
    fixed = {n: phys[n].astype(problem.dtype) for n in problem.fixed}
    return y0s.astype(problem.dtype), fixed


def _message(result, converged) -> str:
    if converged:  # optimistix's text for success is empty (and looking it up costs 25 us)
        return "successful"
    return optx.RESULTS[result] or "failed"


def make_result(problem: Problem, out: dict, seconds: float) -> FitResult:
    """A :class:`FitResult` from the (host) outputs of one compiled solve (see
    :func:`~brdffit.fit._solve._summary` for their layout)."""
    from .. import __version__

    spec = problem.config.spec
    values = np.asarray(out["values"], np.float64)  # (3, q): params, sandwich, classic
    rows = ({}, {}, {})
    at = 0
    for name in spec.reported_names:
        shape = spec.shape(name)
        size = math.prod(shape)
        for row, part in zip(rows, values[:, at : at + size], strict=True):
            row[name] = part.reshape(shape)
        at += size
    params, sandwich, classic = rows
    converged, steps = (int(v) for v in out["status"])
    costs = np.asarray(out["costs"], np.float64)
    rmse = np.asarray(out["rmse"], np.float64)
    options = {**spec.option_dict, "coupled": spec.coupled}
    return FitResult(
        model_name=spec.name,
        params=params,
        stderr=sandwich if problem.covariance == "sandwich" else classic,
        rmse=rmse[0],
        rmse_metric=rmse[1],
        metric=problem.metric,
        converged=bool(converged),
        message=_message(out["result"], converged),
        iterations=steps,
        n_samples=problem.n_samples,
        seconds=float(seconds),
        max_theta=problem.max_theta,
        options=options,
        solver=problem.config.solver,
        covariance=problem.covariance,
        stderr_sandwich=sandwich,
        stderr_classic=classic,
        cost=float(costs[0]),
        start_costs=costs[1:],
        channels=problem.channels,
        brdffit_version=__version__,
    )


def solve_problem(problem: Problem) -> dict:
    """The (host) outputs of the compiled solve of one problem: guess, starts, solve."""
    with precision(problem.dtype):
        if set(problem.config.spec.fitted_names) <= set(problem.init):
            # every start value given: no guess, and the host arrays go to the solve
            # directly (a separate device_put costs 0.1 ms more at 1e3 samples)
            data, guessed = problem.data, {}
        else:
            data = jax.device_put(problem.data)  # once, for the guess and the solve
            guessed = to_host(compiled_guess(problem.config.spec, False)(data))
        y0s, fixed_u = start_points(problem, guessed)
        return to_host(compiled_solve(problem.config)(y0s, fixed_u, data))


def fit(
    samples: Samples,
    model="cook-torrance",
    *,
    metric: str = "cosine-weighted",
    solver: str = "levenberg-marquardt",
    init=None,
    fixed=(),
    coupled: bool = False,
    eta_per_channel: bool = False,
    multistart: int = 8,
    dtype=None,
    max_steps: int = 256,
    max_theta: float = 80.0,
    covariance: str = "sandwich",
    throw: bool = False,
    model_options: dict | None = None,
) -> FitResult:
    """Fit an analytic BRDF to ``samples`` by nonlinear least squares (optimistix).

    Args:
        samples: a :class:`brdffit.Samples` table (``f`` in sr^-1, without the cosine).
        model: ``"lambert"``, ``"phong"``, ``"blinn-phong"``, ``"cook-torrance"``, or a
            model object whose static options (``distribution``, ``fresnel``) and
            parameter values (as ``init``) are used.
        metric: ``"l2"``, ``"cosine-weighted"`` (default), ``"log"`` or ``"cube-root"``.
        solver: ``"levenberg-marquardt"`` (default), ``"gauss-newton"`` or ``"dogleg"``.
        init: starting values, a dict by parameter name or a model object; missing
            ones come from the data-driven guess (see :mod:`brdffit.fit._init`).
        fixed: names of parameters held at their ``init`` values.
        coupled: Cook-Torrance in the lecture's form ``CookTorrance.coupled(ks, m, eta)``,
            ``kd = (1 - ks) F0`` with ``0 < ks < 1``.
        eta_per_channel: fit one ``eta`` per channel (Cook-Torrance).
        multistart: number of starting points, solved together in one batched solve.
        dtype: computation dtype (default: that of ``samples.values``).
        max_steps: optimistix step limit per start.
        max_theta: fit only samples with ``theta_i, theta_o <= max_theta`` degrees.
        covariance: ``"sandwich"`` (HC0, default) or ``"classic"`` for ``.stderr``.
        throw: raise ``RuntimeError`` when the fit does not converge.
        model_options: static options, e.g. ``{"fresnel": "schlick"}``.

    Returns:
        A :class:`FitResult`; ``.model`` is the fitted model object.

    Raises:
        ValueError: bad input (unknown names, NaN values, too few samples, ...).
    """
    problem = prepare(
        samples,
        model,
        metric=metric,
        solver=solver,
        init=init,
        fixed=fixed,
        coupled=coupled,
        eta_per_channel=eta_per_channel,
        multistart=multistart,
        dtype=dtype,
        max_steps=max_steps,
        max_theta=max_theta,
        covariance=covariance,
        model_options_=model_options,
    )
    t0 = time.perf_counter()
    out = solve_problem(problem)
    result = make_result(problem, out, time.perf_counter() - t0)
    if throw and not result.converged:
        raise RuntimeError(f"`fit` did not converge: {result.message}")
    return result
