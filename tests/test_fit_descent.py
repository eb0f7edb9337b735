"""brdffit's Levenberg-Marquardt descent (fit/_solver.py): an internal invariant.

Its steps are checked against numpy's least-squares solution of the augmented system
that optimistix's DampedNewtonDescent solves, and its two stop rules (the zero steps)
against the Gauss-Newton reduction and the step size computed by numpy.
"""

import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx
import pytest

import brdffit
import data_synth
from brdffit.fit._solver import (
    DAMPING_FLOOR,
    FTOL,
    MAX_STEP,
    XTOL,
    NormalDescent,
    cholesky_solve,
)


def _queried(jac, residual, y=None, rtol=1e-8, atol=1e-10):
    descent = NormalDescent(rtol, atol)
    y = jnp.zeros(jac.shape[1]) if y is None else jnp.asarray(y)
    info = optx.FunctionInfo.ResidualJac(jnp.asarray(residual), lx.MatrixLinearOperator(jac))
    state = descent.init(y, None)
    return descent, descent.query(y, info, state)


def _augmented(jac, r, step_size):
    # [J; sqrt(lambda) D] delta = [r; 0], lambda = 1 / step_size, D^2 the diagonal of J^T J
    # floored at DAMPING_FLOOR of its largest entry (Marquardt); the step is -delta, shrunk
    # so that no coordinate moves by more than MAX_STEP
    p = jac.shape[1]
    d2 = np.sum(jac * jac, axis=0)
    d2 = np.maximum(d2, DAMPING_FLOOR * d2.max())
    a = np.vstack([jac, np.sqrt(1.0 / step_size) * np.diag(np.sqrt(d2))])
    delta = np.linalg.lstsq(a, np.concatenate([r, np.zeros(p)]), rcond=None)[0]
    return delta * min(1.0, MAX_STEP / np.abs(delta).max())


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("p", [1, 2, 7, 14])
def test_cholesky_solve_against_numpy(p, dtype):
    """The written-out p x p solve (no LAPACK in the program) against numpy's LU solve."""
    rng = np.random.default_rng(p)
    a = rng.normal(size=(p + 4, p))
    matrix, vector = a.T @ a, rng.normal(size=p)
    want = np.linalg.solve(matrix, vector)
    got = cholesky_solve(jnp.asarray(matrix, dtype), jnp.asarray(vector, dtype))
    assert got.dtype == dtype
    tol = 1e-12 if dtype == np.float64 else 2e-4
    np.testing.assert_allclose(
        got, want, rtol=0, atol=tol * np.abs(want).max() * np.linalg.cond(matrix) ** 0.5
    )


def test_cholesky_solve_of_an_indefinite_matrix_is_nan():
    """As LAPACK's factor: NaN, which the descent turns into a zero step."""
    got = cholesky_solve(jnp.asarray([[1.0, 2.0], [2.0, 1.0]]), jnp.ones(2))
    assert np.all(np.isnan(got))


@pytest.mark.parametrize("step_size", [1e-3, 0.37, 1.0, 1e6])
def test_step_solves_the_augmented_least_squares_problem(step_size):
    rng = np.random.default_rng(3)
    # uneven columns, one of them below the damping floor
    jac = rng.normal(size=(40, 5)) * np.array([1e-3, 1.0, 10.0, 0.3, 3.0])
    r = rng.normal(size=40)
    descent, state = _queried(jnp.asarray(jac), r, y=np.full(5, 3.0))
    step, result = descent.step(jnp.asarray(step_size), state)
    assert result == optx.RESULTS.successful
    delta = _augmented(jac, r, step_size)
    atol = 1e-12 * np.abs(delta).max()
    np.testing.assert_allclose(np.asarray(step), -delta, rtol=1e-9, atol=atol)


def test_a_vanishing_step_size_gives_a_zero_step():
    rng = np.random.default_rng(4)
    descent, state = _queried(jnp.asarray(rng.normal(size=(20, 3))), rng.normal(size=20))
    step, result = descent.step(jnp.asarray(1e-300), state)
    assert result == optx.RESULTS.successful
    assert np.all(np.asarray(step) == 0.0)


def test_a_step_below_the_tolerance_is_not_taken():
    # MINPACK's xtol: where the step moves no coordinate by more than XTOL (atol + rtol |y|)
    rng = np.random.default_rng(7)
    jac = rng.normal(size=(30, 3))
    r = 1e-9 * rng.normal(size=30)  # nearly at the minimum: a tiny step
    y = np.array([1.0, 2.0, -3.0])
    delta = _augmented(jac, r, 1.0)
    ratio = np.max(np.abs(delta) / np.abs(y))  # the step's largest relative move
    rtol = 2.0 * ratio / XTOL  # numpy: the step is below XTOL times this tolerance
    descent, state = _queried(jnp.asarray(jac), r, y=y, rtol=rtol, atol=0.0)
    step, _ = descent.step(jnp.asarray(1.0), state)
    assert np.all(np.asarray(step) == 0.0)
    # with a tolerance below the step's move the same step is taken
    descent, state = _queried(jnp.asarray(jac), r, y=y, rtol=0.5 * ratio / XTOL, atol=0.0)
    step, _ = descent.step(jnp.asarray(1.0), state)
    np.testing.assert_allclose(np.asarray(step), -delta, rtol=1e-9)


def _reduction(jac, r):
    g = jac.T @ r
    return 0.5 * g @ np.linalg.solve(jac.T @ jac, g)


def test_exhausted_compares_the_gauss_newton_reduction_with_the_cost():
    rng = np.random.default_rng(5)
    jac = rng.normal(size=(50, 4))
    r = rng.normal(size=50)
    descent, state = _queried(jnp.asarray(jac), r)
    assert _reduction(jac, r) > FTOL * 0.5 * (r @ r)
    assert not bool(descent.exhausted(state))
    # at the linear least-squares solution the residual is orthogonal to J: nothing left
    r_min = r - jac @ np.linalg.lstsq(jac, r, rcond=None)[0]
    descent, state = _queried(jnp.asarray(jac), r_min, y=np.ones(4))
    assert _reduction(jac, r_min) <= FTOL * 0.5 * (r_min @ r_min)
    assert bool(descent.exhausted(state))
    step, result = descent.step(jnp.asarray(1.0), state)
    assert result == optx.RESULTS.successful and np.all(np.asarray(step) == 0.0)


@pytest.mark.parametrize("factor, exhausted", [(0.5, True), (2.0, False)])
def test_near_the_threshold_the_reduction_is_exact(factor, exhausted):
    # where the cheap bound falls below FTOL * cost, R itself decides: R = factor FTOL cost
    rng = np.random.default_rng(6)
    jac = rng.normal(size=(50, 4))
    r = rng.normal(size=50)
    r -= jac @ np.linalg.lstsq(jac, r, rcond=None)[0]  # orthogonal to J: R = 0 ...
    u = jac @ np.ones(4)
    cost0 = 0.5 * (r @ r)
    r += (
        np.sqrt(2 * factor * FTOL * cost0)
        * u
        / np.linalg.norm(u)
        / np.sqrt(_reduction(jac, u / np.linalg.norm(u)) * 2)
    )  # ... plus a component along J with R = factor FTOL cost
    g, cost = jac.T @ r, 0.5 * (r @ r)
    assert 0.5 * (g @ g) / np.trace(jac.T @ jac) <= FTOL * cost
    np.testing.assert_allclose(_reduction(jac, r) / (FTOL * cost), factor, rtol=1e-3)
    descent, state = _queried(jnp.asarray(jac), r, y=np.ones(4))
    assert bool(descent.exhausted(state)) is exhausted


def test_a_singular_normal_matrix_never_counts_as_exhausted():
    jac = np.zeros((10, 2))
    jac[:, 0] = 1.0  # second column zero: J^T J singular
    descent, state = _queried(jnp.asarray(jac), np.ones(10), y=np.ones(2))
    assert not bool(descent.exhausted(state))
    step, result = descent.step(jnp.asarray(1.0), state)
    assert result == optx.RESULTS.successful
    assert np.all(np.isfinite(np.asarray(step))) and np.asarray(step)[1] == 0.0


def test_levenberg_marquardt_agrees_with_optimistix_dogleg():
    # A noisy 1e3-sample fit from a fixed start: brdffit's Levenberg-Marquardt and
    # optimistix's own Dogleg (on QR, with none of the tuning) reach one minimum.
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
    assert fast.iterations <= 16
    dogleg = brdffit.fit(table, init=start, multistart=1, model_options=opts, solver="dogleg")
    assert dogleg.converged
    assert abs(fast.cost - dogleg.cost) <= 1e-10 * dogleg.cost
    for k in fast.params:
        np.testing.assert_allclose(fast.params[k], dogleg.params[k], rtol=1e-5)
