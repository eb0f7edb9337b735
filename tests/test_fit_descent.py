"""The Levenberg-Marquardt descent on cached normal equations (fit/_descent.py).

Its steps are checked against numpy's least-squares solution of the augmented system
that optimistix's DampedNewtonDescent solves, and its stop rule against the
Gauss-Newton reduction computed by numpy.
"""

import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx
import pytest

import brdffit
import data_synth
from brdffit.fit._descent import FTOL, NormalDampedNewtonDescent


def _queried(jac, residual):
    descent = NormalDampedNewtonDescent()
    y = jnp.zeros(jac.shape[1])
    info = optx.FunctionInfo.ResidualJac(jnp.asarray(residual), lx.MatrixLinearOperator(jac))
    state = descent.init(y, None)
    return descent, descent.query(y, info, state)


@pytest.mark.parametrize("step_size", [1e-3, 0.37, 1.0, 1e6])
def test_step_solves_the_augmented_least_squares_problem(step_size):
    rng = np.random.default_rng(3)
    jac = rng.normal(size=(40, 5)) * np.array([1e-2, 1.0, 10.0, 0.3, 3.0])  # uneven columns
    r = rng.normal(size=40)
    descent, state = _queried(jnp.asarray(jac), r)
    step, result = descent.step(jnp.asarray(step_size), state)
    assert result == optx.RESULTS.successful
    # [J; sqrt(lambda) I] delta = [r; 0], lambda = 1 / step_size; the step is -delta
    lam = 1.0 / step_size
    a = np.vstack([jac, np.sqrt(lam) * np.eye(5)])
    b = np.concatenate([r, np.zeros(5)])
    delta = np.linalg.lstsq(a, b, rcond=None)[0]
    atol = 1e-12 * np.abs(delta).max()
    np.testing.assert_allclose(np.asarray(step), -delta, rtol=1e-9, atol=atol)


def test_a_vanishing_step_size_gives_a_zero_step():
    rng = np.random.default_rng(4)
    descent, state = _queried(jnp.asarray(rng.normal(size=(20, 3))), rng.normal(size=20))
    step, result = descent.step(jnp.asarray(1e-300), state)
    assert np.all(np.isfinite(np.asarray(step)))
    assert np.max(np.abs(np.asarray(step))) < 1e-250


def _reduction(jac, r):
    g = jac.T @ r
    return 0.5 * g @ np.linalg.solve(jac.T @ jac, g)


def test_exhausted_compares_the_gauss_newton_reduction_with_the_cost():
    rng = np.random.default_rng(5)
    jac = rng.normal(size=(50, 4))
    r = rng.normal(size=50)
    descent, state = _queried(jnp.asarray(jac), r)
    # far from the minimum only a lower bound is kept: 0.5 |g|^2 / trace(J^T J)
    g = jac.T @ r
    bound = 0.5 * (g @ g) / np.trace(jac.T @ jac)
    np.testing.assert_allclose(float(state.reduction), bound, rtol=1e-12)
    assert bound <= _reduction(jac, r) and bound > FTOL * 0.5 * (r @ r)
    assert not bool(descent.exhausted(state))
    # at the linear least-squares solution the residual is orthogonal to J: nothing left
    x = np.linalg.lstsq(jac, r, rcond=None)[0]
    r_min = r - jac @ x
    descent, state = _queried(jnp.asarray(jac), r_min)
    assert float(state.reduction) <= FTOL * 0.5 * (r_min @ r_min)
    assert bool(descent.exhausted(state))


def test_near_the_threshold_the_reduction_is_exact():
    # where the bound falls below FTOL * cost but R is above it, R is solved for exactly
    rng = np.random.default_rng(6)
    jac = rng.normal(size=(50, 4))
    r = rng.normal(size=50)
    r -= jac @ np.linalg.lstsq(jac, r, rcond=None)[0]  # orthogonal to J: R = 0 ...
    u = jac @ np.ones(4)
    r += np.sqrt(4 * FTOL * 0.5 * (r @ r)) * u / np.linalg.norm(u)  # ... plus R = 2 FTOL cost
    g, cost = jac.T @ r, 0.5 * (r @ r)
    assert 0.5 * (g @ g) / np.trace(jac.T @ jac) <= FTOL * cost < _reduction(jac, r)
    descent, state = _queried(jnp.asarray(jac), r)
    np.testing.assert_allclose(float(state.reduction), _reduction(jac, r), rtol=1e-6)
    assert not bool(descent.exhausted(state))


def test_a_singular_normal_matrix_never_counts_as_exhausted():
    jac = np.zeros((10, 2))
    jac[:, 0] = 1.0  # second column zero: J^T J singular
    descent, state = _queried(jnp.asarray(jac), np.ones(10))
    assert not bool(descent.exhausted(state))


def test_levenberg_marquardt_stops_at_the_last_accepted_point():
    # A noisy 1e3-sample fit: once the undamped step promises less than FTOL of the
    # cost, the fit stops there (9 steps). Without the rule it went on for 2 more steps,
    # which lowered the cost by 2.4e-14 of it (with the damping cut only 10x after a good
    # step, it had rejected 5 steps in a row instead, leaving y unchanged).
    truth = brdffit.ngan2005(fresnel="schlick")["blue-acrylic"]
    table = data_synth.synthesize(truth, data_synth.half_vector_dense(1000, seed=1), noise=0.01)
    start = {
        "kd": np.asarray(truth.kd) * 1.2,
        "ks": np.asarray(truth.ks) * 0.8,
        "m": float(truth.m) * 1.3,
        "eta": 1.0 + (float(truth.eta) - 1.0) * 0.7,
    }
    opts = {"fresnel": "schlick"}
    fast = brdffit.fit(table, init=start, multistart=1, model_options=opts)
    assert fast.converged, fast.message
    assert fast.iterations <= 10
    # the same minimum as Dogleg, which stops by optimistix's own criterion
    dogleg = brdffit.fit(table, init=start, multistart=1, model_options=opts, solver="dogleg")
    assert dogleg.converged
    assert abs(fast.cost - dogleg.cost) <= 1e-11 * dogleg.cost
    for k in fast.params:
        np.testing.assert_allclose(fast.params[k], dogleg.params[k], rtol=1e-5)
