"""The compiled solve: every multistart of one (or many) fits in one jitted call.

An optimistix solver iterates under ``jax.vmap`` over the starting points (and,
for :func:`brdffit.fit_many`, over materials as well); the start with the lowest
final cost is kept, and its Jacobian gives the covariance. The iteration is
optimistix's own (``solver.init`` / ``step`` / ``terminate``, as in
``optimistix.least_squares``, with the same termination and result codes, plus two
stops at a minimum resolved to rounding: :func:`_stalled` and :func:`_exhausted`), driven
by a ``lax.while_loop`` whose step limit is a run-time value, so that one traced
program serves the exploration, the final run and the segments of ``fit_many``.
The compiled function is cached per :class:`SolveConfig` and input shape, so
repeated fits of tables of one size compile once.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx

from ._descent import NormalDampedNewtonDescent, channel_normal, indicators
from ._init import guess
from ._metrics import residual, transform_data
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
    """Everything static about a solve (hashable: it keys the compile cache).

    ``metric`` is static: each metric compiles its own program, in which the residual
    fuses with the model (a run-time switch between metrics cost 17 % of a solve at 1e5
    samples). ``normal_equations`` selects the linear solve of each step: the normal
    equations ``J^T J x = J^T r`` when true (for Levenberg-Marquardt
    :class:`~brdffit.fit._descent.NormalDampedNewtonDescent`; for Dogleg and Gauss-Newton
    ``lineax.Normal(lineax.SVD())``, whose pseudo-inverse of the ``p x p`` matrix leaves a
    coordinate that the data do not determine, such as ``log kd`` of a kd at its bound 0
    or of a dark channel, where it is, while a Cholesky factor there returned NaN),
    ``lineax.QR()`` of ``J`` otherwise. The normal equations square the condition number
    of ``J``; in float64 that leaves ample digits for a step of an iterative solve and
    costs a Cholesky of a ``p x p`` matrix instead of a QR of an ``n x p`` one, so
    float64 fits use them and float32 fits keep QR.
    """

    spec: ModelSpec
    free: tuple[str, ...]
    solver: str
    max_steps: int
    rtol: float
    atol: float
    metric: str = "cosine-weighted"
    normal_equations: bool = False
    explore_steps: int = 8


#: Levenberg-Marquardt's trust-region update: optimistix's ``ClassicalTrustRegion`` with
#: the damping cut 100x (not 3.5x) after a step whose actual reduction is at least half
#: (not 99 %) of the predicted one, and raised 10x (not 4x) after a rejected step.
#: optimistix damps with ``lambda I``, and the columns of ``J`` differ by 100x (``kd``
#: against ``m``), so with the stock constants the weak directions crept for many steps:
#: on 29 Ngan materials at 1e4 samples this took 414 steps in all instead of 605, to the
#: same costs. Cutting the damping 10x, the steps near a minimum still shrank the cost
#: reduction only 10x each, the rate at which the damping fell; cut 100x, the same 29
#: noisy tables took 236 steps instead of 354, and 86 noisy 2e4-sample tables 711
#: instead of 870, with every final cost within 1.2e-12 of the other's (relative).
LM_TRUST_REGION = {"high_cutoff": 0.5, "high_constant": 100.0, "low_constant": 0.1}


class _DenseNormal(lx.Normal):
    """``lineax.Normal`` on the materialised operator.

    ``lineax.Normal`` materialises the operator first only for a Cholesky inner solver;
    for another (here SVD) it multiplies by the operator and its transpose ``p`` times
    to form ``J^T J``, which made Dogleg fits 1.5x slower (measured at 1e5 samples: 155
    against 105 ms).
    """

    def init(self, operator, options):
        return super().init(lx.MatrixLinearOperator(operator.as_matrix()), options)


def make_solver(config: SolveConfig):
    """The optimistix solver of ``config``.

    Levenberg-Marquardt on normal equations takes its steps from
    :class:`~brdffit.fit._descent.NormalDampedNewtonDescent`, which forms ``J^T J`` once
    per accepted point instead of once per step.
    """
    linear = _DenseNormal(lx.SVD()) if config.normal_equations else lx.QR()
    solver = SOLVERS[config.solver](rtol=config.rtol, atol=config.atol, linear_solver=linear)
    if config.solver == "levenberg-marquardt":
        search = optx.ClassicalTrustRegion(**LM_TRUST_REGION)
        solver = eqx.tree_at(lambda s: s.search, solver, search)
        if config.normal_equations:
            descent = NormalDampedNewtonDescent(channels=channel_index(config))
            solver = eqx.tree_at(lambda s: s.descent, solver, descent)
    return solver


def _sizes(config: SolveConfig) -> tuple[int, ...]:
    return tuple(math.prod(config.spec.shape(n)) for n in config.free)


def unravel(config: SolveConfig, v) -> dict:
    """The free parameters (a dict by name) from the solver's flat vector ``v``.

    The solver iterates on one flat vector of the free coordinates (in
    ``config.free`` order) rather than on a dict: its Jacobian is then one
    ``(n C) x p`` matrix, which lineax multiplies and factors directly, where a
    dict's Jacobian is a pytree of blocks that it first transposes and
    concatenates (measured at 1e5 samples: 15 against 27 ms per linearised
    normal-equation solve).
    """
    out, at = {}, 0
    for name, size in zip(config.free, _sizes(config), strict=True):
        out[name] = v[..., at : at + size].reshape(v.shape[:-1] + config.spec.shape(name))
        at += size
    return out


def channel_index(config: SolveConfig) -> tuple[tuple[int, ...], ...]:
    """``index[a][c]``: the flat coordinate of free parameter ``a`` that channel ``c`` uses.

    A per-channel parameter (``kd``, ``ks``, a per-channel ``eta``) has one coordinate
    per channel; a shared one (``m``, ``eta``, ``shininess``) the same in every channel.
    """
    n_ch = config.spec.n_channels
    index, at = [], 0
    for size in _sizes(config):
        index.append(tuple(at + c for c in range(n_ch)) if size > 1 else (at,) * n_ch)
        at += size
    return tuple(index)


def _residual_fn(config: SolveConfig):
    """``fn(v, (fixed, data))``: the flat scaled residuals at the flat coordinates ``v``.

    Its JVP is ``J t`` with ``J`` formed once per linearisation from ``A`` forward
    products, one per free parameter, not one per coordinate. Every model here treats
    its channels alike: channel ``c`` of the residual depends on a per-channel
    parameter only through its entry ``c`` (see :func:`channel_index`). So the JVP
    along the indicator of parameter ``a`` (ones on all its coordinates) is exactly
    the non-zero column of each channel, ``q_a``, of shape ``(C, n)``, and
    ``J t = sum_a q_a t[index[a]]``. For Cook-Torrance with three channels that is 4
    tangents instead of 8, and the linearisation holds ``q`` (``n C A`` numbers, half
    of ``J``). :class:`~brdffit.fit._descent.NormalDampedNewtonDescent` forms the
    normal equations from ``q`` in the same way. The tests check ``J`` against
    central finite differences of the residual for every model.

    The residuals are channel-major (row ``c n + k``): with the channels innermost,
    XLA's CPU reductions over them (the trust region's ``||J d + r||^2``) ran 7x
    slower. The model is evaluated in that layout
    (:meth:`~brdffit.AbstractBRDF.channels_first`), so that neither the residuals nor
    their ``A`` tangents are transposed on every step. The JVP is with respect to ``v``
    only: ``args`` (the data and the fixed parameters) are never differentiated.
    """
    spec = config.spec
    index = channel_index(config)  # (A, C)
    indicator = indicators(index, sum(_sizes(config)))

    def channels(v, args):
        fixed, data = args
        model = spec.build(spec.physical(unravel(config, v), fixed))
        f = model.channels_first(data["wi"], data["wo"])  # (C, n)
        values = data["values"].T  # loop-invariant: XLA transposes it once per solve
        cos_i, weight = data["wi"][:, 2], data["weight"]
        return residual(config.metric, f, values, cos_i, weight, channel_axis=0) / data["scale"]

    @jax.custom_jvp
    def fn(v, args):
        return channels(v, args).reshape(-1)

    @fn.defjvp
    def _fn_jvp(primals, tangents):
        v, args = primals
        (t, _) = tangents
        ones = jnp.asarray(indicator, v.dtype)
        r, q = jax.vmap(
            lambda e: jax.jvp(lambda v_: channels(v_, args), (v,), (e,)), out_axes=(None, 0)
        )(ones)  # r (C, n), q (A, C, n)
        # sum_a q_a t[index[a]], written out: as a contraction over a, XLA's CPU backend
        # emits a reduction that took longer than the model (50 us at 1e3 samples)
        # (a per-channel parameter's coordinates are consecutive, a shared one's repeated)
        out = sum(q[a] * t[c[0] : c[-1] + 1, None] for a, c in enumerate(index))
        return r.reshape(-1), out.reshape(-1)

    return fn


@functools.partial(jax.jit, static_argnums=0)
def _solve_from(config: SolveConfig, y0, fixed: dict, data: dict, limit):
    """Up to ``limit`` (a run-time number) solver steps from ``y0``.

    Returns ``(y, result, steps, cost, (r, J^T J, J^T diag(r^2) J))`` as
    ``optimistix.least_squares`` with ``max_steps=limit`` would, plus the residuals and
    the covariance's pieces at ``y`` (see :func:`_final_info`). It is jitted on its own
    so that the multistart exploration (vmapped, ``limit = explore_steps``) and the
    final run (``limit = max_steps``) share one trace: JAX batches the traced program
    for the former instead of tracing the solver again, which halves the tracing time.
    """
    carry = _steps(config, _start(config, y0, fixed, data), fixed, data, limit)
    info = _final_info(config, carry, fixed, data)
    r = info[0]
    return carry["y"], _final_result(carry), carry["steps"], 0.5 * jnp.sum(r * r), info


def _final_info(config: SolveConfig, carry: dict, fixed: dict, data: dict):
    """``(r, J^T J, J^T diag(r^2) J)`` of the scaled residuals ``r`` at ``carry["y"]``.

    They come from the solver's own linearisation: optimistix keeps the one at the last
    accepted point, which is ``y``, so nothing is evaluated again, and ``J`` is never
    formed (see :func:`~brdffit.fit._descent.channel_normal`). If no step ran (a
    non-finite start) there is none, and all three are NaN.
    """
    solver, fn, args, init = _stepper(config, carry["y"], fixed, data)
    static = eqx.partition(init(carry["y"]), eqx.is_array)[1]
    info = eqx.combine(static, carry["state"]).f_info
    p = carry["y"].shape[-1]
    jtj, _, meat = channel_normal(channel_index(config), info.jac, info.residual, p, sandwich=True)
    ran = carry["steps"] > 0
    return tuple(jnp.where(ran, a, jnp.nan) for a in (info.residual, jtj, meat))


def _explore(config: SolveConfig, y0s, fixed: dict, data: dict):
    """Phase 1 of :func:`_solve_one`: ``(y_best, steps0, costs or None)``.

    ``y0s`` holds the ``(S, p)`` flat starts; ``y_best`` is one of them, after its steps.
    """
    n_starts = y0s.shape[0]
    explore = min(config.explore_steps, config.max_steps)
    if n_starts > 1 and explore > 0:
        ys, _, steps0, costs, _ = jax.vmap(
            lambda y0: _solve_from(config, y0, fixed, data, explore)
        )(y0s)
        ranked = jnp.where(jnp.isfinite(costs), costs, jnp.inf)
        best = jnp.argmin(ranked)
        return ys[best], steps0[best], costs
    return y0s[0], jnp.asarray(0), None


def _solve_one(config: SolveConfig, y0s, fixed: dict, data: dict) -> dict:
    """Solve one table from the ``(S, p)`` flat starts ``y0s``; keep the best.

    Two phases in one compiled program: all S starts take up to
    ``config.explore_steps`` solver steps together (vmapped); the start with the
    lowest cost then runs to convergence (up to ``max_steps`` more steps). This
    keeps the batched work at ``S * explore_steps`` steps instead of
    ``S * max_steps`` while still letting every start compete.
    """
    y_best, steps0, costs = _explore(config, y0s, fixed, data)
    y, result, steps1, cost, info = _solve_from(config, y_best, fixed, data, config.max_steps)
    if costs is None:
        costs = cost[None]
    return _summary(config, y, info, fixed, data, result, steps0 + steps1, cost, costs)


def flat_reported(spec: ModelSpec, params: dict):
    """The reported parameters (``spec.reported_names``, in that order) as one flat vector."""
    return jnp.concatenate([jnp.ravel(params[n]) for n in spec.reported_names])


def _summary(config, y, info, fixed, data, result, steps, cost, costs) -> dict:
    """The outputs of a solve that ended at ``y``, with ``info = (r, J^T J,
    J^T diag(r^2) J)`` there (see :func:`_final_info`): covariances, fit quality, costs.

    They are packed into five arrays, not one per quantity: each output buffer costs a
    call about 2-3 us to create and read back (measured at 1e3 samples: 20 outputs took
    0.04-0.05 ms longer than one). ``"values"`` holds the reported parameters, their
    sandwich and their classic standard errors as rows (``flat_reported`` order);
    ``"rmse"`` the RMSE in sr^-1 and in the metric's units; ``"costs"`` the final cost,
    then the cost of each start after the exploration; ``"status"`` whether the solve
    converged and its steps; ``"result"`` the optimistix result.
    """
    spec = config.spec

    def phys_flat(v):
        return flat_reported(spec, spec.physical(unravel(config, v), fixed))

    phys = spec.physical(unravel(config, y), fixed)
    n_res = jnp.sum(data["weight"] > 0) * data["values"].shape[1]
    cov_s, cov_c = covariances(*info, jax.jacfwd(phys_flat)(y), n_res)
    values = jnp.stack(
        [
            flat_reported(spec, phys),
            jnp.sqrt(jnp.abs(jnp.diag(cov_s))),
            jnp.sqrt(jnp.abs(jnp.diag(cov_c))),
        ]
    )

    # fit quality, per channel, over samples with non-zero weight; in the metric's units
    # from the solver's residuals at y (scaled, weighted, zero where the weight is)
    f = spec.build(phys).channels_first(data["wi"], data["wo"])  # (C, n)
    used = data["weight"] > 0
    count = jnp.maximum(jnp.sum(used), 1)
    rmse = jnp.sqrt(jnp.sum(jnp.where(used, (f - data["values"].T) ** 2, 0.0), 1) / count)
    r = info[0].reshape(f.shape)
    rmse_metric = jnp.sqrt(jnp.sum(r * r, 1) / count) * data["scale"]
    # compared here, in the compiled program: on the host each comparison with an
    # optimistix RESULTS item is an eager JAX operation (0.3 ms)
    converged = result == optx.RESULTS.successful
    return {
        "values": values,
        "rmse": jnp.stack([rmse, rmse_metric]),
        "costs": jnp.concatenate([cost[None], costs]) * data["scale"] ** 2,
        "status": jnp.stack([converged.astype(jnp.int32), steps]).astype(jnp.int32),
        "result": result,
    }


def to_host(tree):
    """``tree`` with its JAX arrays as numpy arrays (read-only, as ``jax.device_get``'s).

    Leaf by leaf with ``np.asarray``: ``jax.device_get`` costs about 7 us per leaf on
    the CPU, against 2 us, and a solve returns 20 leaves (measured: 156 against 39 us).
    """
    return jax.tree_util.tree_map(np.asarray, tree)


#: Batch axes of the data dict in batched solves.
DATA_AXES = {"wi": 0, "wo": 0, "values": 0, "weight": 0}


@functools.cache
def compiled_solve(config: SolveConfig):
    """The jitted solve of one table for ``config`` (``fit_many`` batches with
    :func:`compiled_segments`)."""
    return jax.jit(_scaled(config.metric, functools.partial(_solve_one, config)))


# The iteration: optimistix's own (``optimistix._iterate``: solver.init / step /
# terminate, the same termination and result codes) with the solver state in a carry,
# so a solve takes the steps that ``optx.least_squares`` would take (checked when it was
# written: bit-identical parameters and iteration counts), except that it also stops
# where the trust region has stalled at the minimum (_stalled), where optimistix would
# run on to max_steps, and, for Levenberg-Marquardt in float64, where no step can lower
# the cost by more than 1e-14 of it (_exhausted). _solve_from runs it in one go; for
# fit_many, phase 2 is cut into segments of a few steps, so that a batch can drop its
# finished tables between segments.


def _stepper(config: SolveConfig, y, fixed, data):
    """``(solver, fn, args, init)``: the pieces of one least-squares iteration at ``y``."""
    solver = make_solver(config)
    residual = _residual_fn(config)
    args = (fixed, data)
    # as optx.least_squares wraps it: (out, aux) with aux None, closure-converted
    fn = eqx.filter_closure_convert(lambda y_, a: (residual(y_, a), None), y, args)
    f_struct, aux_struct = fn.out_struct

    def init(y_):
        return solver.init(fn, y_, args, {}, f_struct, aux_struct, frozenset())

    return solver, fn, args, init


def _check(solver, fn, y, args, state):
    terminate, result = solver.terminate(fn, y, args, {}, state, frozenset())
    finite = jnp.all(jnp.isfinite(y))
    return terminate, optx.RESULTS.where(finite, result, optx.RESULTS.nonfinite)


def _stalled(solver, y, state):
    """Whether a trust-region solve has stopped moving at ``y``: converged, in effect.

    optimistix checks its Cauchy criterion (every change in ``y`` below
    ``atol + rtol |y|``, and likewise in the residuals) only after an accepted step. At
    a minimum resolved to rounding, a step can fail to lower the cost by even 1 % of
    the predicted reduction, so it is rejected, the trust region shrinks, and so on
    without end: the solve ran to ``max_steps`` with ``y`` and the cost unchanged,
    while the same fit in another evaluation order (batched by ``fit_many``) met the
    criterion by luck (seen on 11 of 86 noisy 20k-sample tables). So, as MINPACK's
    ``xtol`` test does, a solve whose last step was rejected and whose next proposed
    step already passes the ``y`` part of the criterion (the solver's own ``rtol``,
    ``atol`` and ``norm``) stops: no step it can still take would change ``y`` by more
    than the tolerance. ``y_eval`` and
    ``num_steps_since_acceptance`` are fields of optimistix's Gauss-Newton-family
    state; Gauss-Newton itself never rejects, so it never stalls.
    """
    rejected = state.num_steps_since_acceptance > 0
    scale = solver.atol + solver.rtol * jnp.abs(y)
    return rejected & (solver.norm(jnp.abs(state.y_eval - y) / scale) < 1)


def _exhausted(solver, state):
    """Whether no step can lower the cost by more than ``FTOL`` of it: converged, in effect.

    Only for :class:`~brdffit.fit._descent.NormalDampedNewtonDescent`, which knows the
    reduction of the undamped step at the last accepted point (see
    :meth:`~brdffit.fit._descent.NormalDampedNewtonDescent.exhausted`); other solvers
    keep optimistix's criterion and :func:`_stalled`.
    """
    if not isinstance(solver.descent, NormalDampedNewtonDescent):
        return jnp.asarray(False)
    return solver.descent.exhausted(state.descent_state)


def _done(config: SolveConfig, carry: dict):
    running = jnp.invert(carry["terminate"]) & (carry["result"] == optx.RESULTS.successful)
    return jnp.invert(running & (carry["steps"] < config.max_steps))


def _start(config: SolveConfig, y, fixed: dict, data: dict) -> dict:
    """The iteration state before the first step from ``y``: solver state and checks."""
    y = jnp.asarray(y)
    solver, fn, args, init = _stepper(config, y, fixed, data)
    state = init(y)
    terminate, result = _check(solver, fn, y, args, state)
    dynamic = eqx.partition(state, eqx.is_array)[0]
    return {"y": y, "state": dynamic, "terminate": terminate, "result": result, "steps": 0}


def _steps(config: SolveConfig, carry: dict, fixed: dict, data: dict, stop) -> dict:
    """Solver steps from ``carry`` until it terminates or has taken ``stop`` steps in all."""
    solver, fn, args, init = _stepper(config, carry["y"], fixed, data)
    # the static part of the state (structure, jaxprs) is that of any init; its arrays
    # are unused and dropped by the compiler
    static = eqx.partition(init(carry["y"]), eqx.is_array)[1]

    def cond(c):
        y, steps, dynamic, terminate, result = c
        return jnp.invert(terminate) & (result == optx.RESULTS.successful) & (steps < stop)

    def body(c):
        y, steps, dynamic, _, _ = c
        state = eqx.combine(static, dynamic)
        new_y, new_state, _ = solver.step(fn, y, args, {}, state, frozenset())
        terminate, result = _check(solver, fn, new_y, args, new_state)
        terminate = terminate | _stalled(solver, new_y, new_state) | _exhausted(solver, new_state)
        return new_y, steps + 1, eqx.partition(new_state, eqx.is_array)[0], terminate, result

    init_c = (carry["y"], carry["steps"], carry["state"], carry["terminate"], carry["result"])
    y, steps, dynamic, terminate, result = jax.lax.while_loop(cond, body, init_c)
    new = {"y": y, "steps": steps, "state": dynamic, "terminate": terminate, "result": result}
    return {**carry, **new}


def _final_result(carry: dict):
    """The optimistix result of a finished iteration: max-steps if it did not terminate."""
    return optx.RESULTS.where(
        (carry["result"] == optx.RESULTS.successful) & jnp.invert(carry["terminate"]),
        optx.RESULTS.nonlinear_max_steps_reached,
        carry["result"],
    )


def _begin_one(config: SolveConfig, y0s, fixed: dict, data: dict) -> dict:
    """Phase 1 (all starts explore) and the solver state of phase 2 at the best start."""
    y_best, steps0, costs = _explore(config, y0s, fixed, data)
    carry = {
        **_start(config, y_best, fixed, data),
        "steps": jnp.asarray(0),
        "steps0": steps0,
        # (1,) marks "no exploration": the final cost stands in, as in _solve_one
        "costs": jnp.zeros(1, data["values"].dtype) if costs is None else costs,
    }
    return {**carry, "done": _done(config, carry)}


def _advance_one(config: SolveConfig, segment: int, carry: dict, fixed: dict, data: dict):
    """Up to ``segment`` more phase-2 steps from ``carry`` (stopping at ``max_steps``)."""
    stop = jnp.minimum(carry["steps"] + segment, config.max_steps)
    new = _steps(config, carry, fixed, data, stop)
    return {**new, "done": _done(config, new)}


def _finish_one(config: SolveConfig, carry: dict, fixed: dict, data: dict) -> dict:
    """The outputs of :func:`_solve_one` from a finished segmented solve."""
    y = carry["y"]
    info = _final_info(config, carry, fixed, data)
    cost = 0.5 * jnp.sum(info[0] * info[0])
    costs = carry["costs"] if carry["costs"].shape[0] > 1 else cost[None]
    steps = carry["steps0"] + carry["steps"]
    result = _final_result(carry)
    return _summary(config, y, info, fixed, data, result, steps, cost, costs)


@functools.cache
def compiled_segments(config: SolveConfig, segment: int):
    """Jitted, batched ``(begin, advance, finish)`` of a segmented solve.

    ``begin(y0s, fixed, data)`` explores and returns a carry (its ``"done"`` marks the
    tables that stopped); ``advance(carry, fixed, data)`` runs up to ``segment`` more
    steps; ``finish(carry, fixed, data)`` gives what ``compiled_solve`` gives. Every
    argument has a leading table axis, which may differ between calls.
    """
    axes = (0, 0, DATA_AXES)
    parts = (
        functools.partial(_begin_one, config),
        functools.partial(_advance_one, config, segment),
        functools.partial(_finish_one, config),
    )
    return tuple(jax.jit(jax.vmap(_scaled(config.metric, f), in_axes=axes)) for f in parts)


@functools.cache
def compiled_guess(spec: ModelSpec, batched: bool):
    """The jitted initial guess for ``spec``; ``batched`` adds a leading material axis."""

    def fn(data):
        return guess(spec, data["wi"], data["wo"], data["values"], data["weight"] > 0)

    return jax.jit(jax.vmap(fn, in_axes=(DATA_AXES,)) if batched else fn)


def data_scale(metric: str, data: dict):
    """RMS of the metric's image of the data: residuals are divided by it (jittable).

    The solution and both covariance forms are invariant to this scale; it only
    makes the absolute tolerance ``atol`` relative to the data.
    """
    img = transform_data(metric, data["values"], data["wi"][:, 2])
    img = img * data["weight"][:, None]
    used = (data["weight"] > 0)[:, None]
    ms = jnp.sum(jnp.where(used, img * img, 0.0)) / jnp.maximum(jnp.sum(used), 1)
    return jnp.where(ms > 0, jnp.sqrt(ms), 1.0)


def _scaled(metric: str, fn):
    """``fn(..., data)`` with ``data["scale"]`` (see :func:`data_scale`) added first."""

    @functools.wraps(fn)
    def wrapped(*args):
        *rest, data = args
        return fn(*rest, {**data, "scale": data_scale(metric, data)})

    return wrapped
