"""The compiled solve: every multistart of one (or many) fits in one jitted call.

``optimistix.least_squares`` runs under ``jax.vmap`` over the starting points
(and, for :func:`brdffit.fit_many`, over materials as well); the start with the
lowest final cost is kept, and its Jacobian gives the covariance. The compiled
function is cached per :class:`SolveConfig` and input shape, so repeated fits
of tables of one size compile once.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import optimistix as optx
from jax.flatten_util import ravel_pytree

from ._init import guess
from ._metrics import residual_switch, transform_data
from ._parameters import ModelSpec
from ._uncertainty import covariances

SOLVERS = {
    "levenberg-marquardt": optx.LevenbergMarquardt,
    "gauss-newton": optx.GaussNewton,
    "dogleg": optx.Dogleg,
}


def check_solver(solver: str) -> str:
    if solver not in SOLVERS:
        options = ", ".join(repr(s) for s in SOLVERS)
        raise ValueError(f"`fit(solver=...)` must be one of {options}, got {solver!r}.")
    return solver


@dataclass(frozen=True)
class SolveConfig:
    """Everything static about a solve (hashable: it keys the compile cache)."""

    spec: ModelSpec
    free: tuple[str, ...]
    solver: str
    max_steps: int
    rtol: float
    atol: float
    explore_steps: int = 8


def _residual_fn(config: SolveConfig):
    spec = config.spec

    def fn(y, args):
        fixed, data = args
        model = spec.build(spec.physical(y, fixed))
        f = model(data["wi"], data["wo"])
        r = residual_switch(data["metric"], f, data["values"], data["wi"][:, 2], data["weight"])
        return r / data["scale"]

    return fn


def _solve_one(config: SolveConfig, y0s: dict, fixed: dict, data: dict) -> dict:
    """Solve one table from the starts ``y0s`` (leading axis S); keep the best.

    Two phases in one compiled program: all S starts take up to
    ``config.explore_steps`` solver steps together (vmapped); the start with the
    lowest cost then runs to convergence (up to ``max_steps`` more steps). This
    keeps the batched work at ``S * explore_steps`` steps instead of
    ``S * max_steps`` while still letting every start compete.
    """
    fn = _residual_fn(config)
    solver = SOLVERS[config.solver](rtol=config.rtol, atol=config.atol)

    def run(y0, steps):
        sol = optx.least_squares(fn, solver, y0, args=(fixed, data), max_steps=steps, throw=False)
        r = fn(sol.value, (fixed, data))
        return sol.value, sol.result, sol.stats["num_steps"], 0.5 * jnp.sum(r * r)

    n_starts = jax.tree_util.tree_leaves(y0s)[0].shape[0]
    explore = min(config.explore_steps, config.max_steps)
    if n_starts > 1 and explore > 0:
        ys, _, steps0, costs = jax.vmap(lambda y0: run(y0, explore))(y0s)
        ranked = jnp.where(jnp.isfinite(costs), costs, jnp.inf)
        best = jnp.argmin(ranked)
        y_best = jax.tree_util.tree_map(lambda a: a[best], ys)
        steps0 = steps0[best]
    else:
        best = jnp.asarray(0)
        y_best = jax.tree_util.tree_map(lambda a: a[0], y0s)
        steps0 = jnp.asarray(0)
        costs = None
    y, result, steps1, cost = run(y_best, config.max_steps)
    if costs is None:
        costs = cost[None]

    # covariance in unconstrained coordinates, mapped to physical units
    y_flat, unravel = ravel_pytree(y)

    def r_flat(v):
        return fn(unravel(v), (fixed, data)).reshape(-1)

    def phys_flat(v):
        return ravel_pytree(config.spec.physical(unravel(v), fixed))[0]

    phys = config.spec.physical(y, fixed)
    _, unravel_phys = ravel_pytree(phys)
    n_res = jnp.sum(data["weight"] > 0) * data["values"].shape[1]
    cov_s, cov_c = covariances(
        jax.jacfwd(r_flat)(y_flat), r_flat(y_flat), jax.jacfwd(phys_flat)(y_flat), n_res
    )

    # fit quality, per channel, over samples with non-zero weight
    model = config.spec.build(phys)
    f = model(data["wi"], data["wo"])
    used = (data["weight"] > 0)[:, None]
    count = jnp.maximum(jnp.sum(used), 1)
    rmse = jnp.sqrt(jnp.sum(jnp.where(used, (f - data["values"]) ** 2, 0.0), 0) / count)
    r = residual_switch(data["metric"], f, data["values"], data["wi"][:, 2], data["weight"])
    rmse_metric = jnp.sqrt(jnp.sum(jnp.where(used, r * r, 0.0), 0) / count)
    return {
        "phys": phys,
        "stderr_sandwich": unravel_phys(jnp.sqrt(jnp.abs(jnp.diag(cov_s)))),
        "stderr_classic": unravel_phys(jnp.sqrt(jnp.abs(jnp.diag(cov_c)))),
        "result": result,
        "steps": steps0 + steps1,
        "cost": cost * data["scale"] ** 2,
        "costs": costs * data["scale"] ** 2,
        "best": best,
        "rmse": rmse,
        "rmse_metric": rmse_metric,
    }


#: Batch axes of the data dict in batched solves: the metric is shared by all tables
#: (unbatched, so that only its branch of the metric switch runs).
DATA_AXES = {"wi": 0, "wo": 0, "values": 0, "weight": 0, "scale": 0, "metric": None}


@functools.cache
def compiled_solve(config: SolveConfig, batched: bool):
    """The jitted solve for ``config``; ``batched`` adds a leading material axis."""
    fn = functools.partial(_solve_one, config)
    return jax.jit(jax.vmap(fn, in_axes=(0, 0, DATA_AXES)) if batched else fn)


@functools.cache
def compiled_guess(spec: ModelSpec, batched: bool):
    """The jitted initial guess for ``spec``; ``batched`` adds a leading material axis."""

    def fn(data):
        return guess(spec, data["wi"], data["wo"], data["values"], data["weight"] > 0)

    return jax.jit(jax.vmap(fn, in_axes=(DATA_AXES,)) if batched else fn)


def data_scale(metric: str, values, cos_i, weight):
    """RMS of the metric's image of the data: residuals are divided by it (jittable).

    The solution and both covariance forms are invariant to this scale; it only
    makes the absolute tolerance ``atol`` relative to the data.
    """
    img = transform_data(metric, values, cos_i) * weight[:, None]
    used = (weight > 0)[:, None]
    ms = jnp.sum(jnp.where(used, img * img, 0.0)) / jnp.maximum(jnp.sum(used), 1)
    return jnp.where(ms > 0, jnp.sqrt(ms), 1.0)
