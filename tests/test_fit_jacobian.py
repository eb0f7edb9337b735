"""The solver's residual Jacobian, formed from one forward product per parameter (``_solve``).

The residual's JVP builds ``J`` from the JVPs along each parameter's indicator, which
holds only because a model's channels share no per-channel coordinate. It is checked
here against central finite differences of the residual (independent of any derivative
code) for every model and parametrisation, and the normal equations that the
Levenberg-Marquardt descent forms from it against numpy's on the dense matrix.
"""

import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx
import pytest
from _fit_cases import max_rel_error, ngan

import brdffit
import data_synth
from brdffit.fit._descent import NormalDampedNewtonDescent
from brdffit.fit._fit import prepare, start_points
from brdffit.fit._solve import (
    _residual_fn,
    channel_index,
    compiled_guess,
    data_scale,
)

N_LARGE = 4000  # ~3500 samples in the fit domain: ~10.5k residual rows
N_SMALL = 300


def _large(model, noise=None):
    return data_synth.synthesize(model, data_synth.half_vector_dense(N_LARGE, seed=3), noise=noise)


CASES = [
    ("cook-torrance", {}),
    ("cook-torrance", {"coupled": True}),
    ("cook-torrance", {"eta_per_channel": True}),
    ("cook-torrance", {"fixed": ("m",), "init": {"m": 0.3}}),
    ("blinn-phong", {}),
    ("phong", {}),
    ("lambert", {}),
]
IDS = ["ct", "ct-coupled", "ct-eta-per-channel", "ct-m-fixed", "blinn-phong", "phong", "lambert"]


def _linearised(model, kwargs, n=N_SMALL):
    table = data_synth.synthesize(
        ngan("blue-acrylic"), data_synth.half_vector_dense(n, seed=3), noise=0.01
    )
    problem = prepare(table, model, metric="cosine-weighted", multistart=1, **kwargs)
    config = problem.config
    data = {k: jnp.asarray(v) for k, v in problem.data.items()}
    data["scale"] = data_scale(config.metric, data)
    guessed = jax.device_get(compiled_guess(config.spec, False)(data))
    y0s, fixed = start_points(problem, guessed)
    v = jnp.asarray(y0s[0]) + 0.05  # away from the guess, nothing special
    return config, _residual_fn(config), v, (fixed, data)


@pytest.mark.parametrize("model, kwargs", CASES, ids=IDS)
def test_jacobian_matches_finite_differences(model, kwargs):
    config, fn, v, args = _linearised(model, kwargs)
    jac = np.asarray(jax.jit(jax.jacfwd(fn))(v, args))
    h = 1e-5  # roundoff, not truncation, limits smaller steps on the kd columns
    fd = np.stack(
        [
            (np.asarray(fn(v.at[k].add(h), args)) - np.asarray(fn(v.at[k].add(-h), args))) / (2 * h)
            for k in range(v.size)
        ],
        axis=1,
    )
    assert jac.shape == fd.shape == (args[1]["values"].size, v.size)
    # per column, relative to its largest entry (columns differ by orders of magnitude)
    scale = np.max(np.abs(fd), axis=0)
    assert np.all(scale > 0)
    assert np.max(np.abs(jac - fd) / scale) < 1e-6


@pytest.mark.parametrize("model, kwargs", CASES, ids=IDS)
def test_descent_normal_equations_match_the_dense_jacobian(model, kwargs):
    config, fn, v, args = _linearised(model, kwargs)
    r, lin = jax.linearize(lambda y: fn(y, args), v)
    operator = lx.FunctionLinearOperator(lin, jax.eval_shape(lambda: v))
    info = optx.FunctionInfo.ResidualJac(r, operator)
    descent = NormalDampedNewtonDescent(channels=channel_index(config))
    state = descent.query(v, info, descent.init(v, None))
    jac = np.asarray(jax.jacfwd(fn)(v, args))
    r = np.asarray(r)
    jtj, jtr = jac.T @ jac, jac.T @ r
    np.testing.assert_allclose(np.asarray(state.jtj), jtj, rtol=1e-10, atol=1e-12 * abs(jtj).max())
    np.testing.assert_allclose(np.asarray(state.jtr), jtr, rtol=1e-10, atol=1e-12 * abs(jtr).max())


@pytest.mark.parametrize("solver", ["levenberg-marquardt", "dogleg"])
def test_large_table_recovers_the_truth(solver):
    truth = ngan("alumina-oxide")  # m = 0.0076: the narrowest lobe of the set
    res = brdffit.fit(_large(truth), solver=solver, multistart=1)
    assert res.converged, res.message
    assert max_rel_error(res, truth) < 1e-6


def test_a_fit_resolved_to_rounding_stops_as_converged():
    # A noisy 20k-sample table on which the batched solve (fit_many) used to reject every
    # step once at the minimum, shrink its trust region without end and stop at
    # max_steps with y and the cost unchanged, while fit() met optimistix's criterion.
    truth = brdffit.ngan2005(fresnel="schlick")["black-obsidian"]
    table = data_synth.synthesize(
        truth, data_synth.half_vector_dense(20000, seed=0), noise=0.02, seed=9
    )
    opts = {"fresnel": "schlick"}
    one = brdffit.fit(table, model_options=opts, multistart=1)
    # chunk_size: the batched path (on a CPU fit_many otherwise runs fit's own program)
    many = brdffit.fit_many([table], model_options=opts, multistart=1, chunk_size=1)[0]
    assert one.converged and many.converged, (one.message, many.message)
    # 13 steps each; without the stall rule, 25 (and before the FTOL rule, max_steps)
    assert one.iterations <= 18 and many.iterations <= 18
    # both stopped at the same minimum
    assert abs(many.cost - one.cost) <= 1e-12 * one.cost
    # atol: the red kd runs to its bound 0 (1e-14 and below), where the point at which
    # the drift stops is arbitrary and only a value far below the others' matters
    for k in one.params:
        np.testing.assert_allclose(many.params[k], one.params[k], rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("solver", ["dogleg", "levenberg-marquardt"])
def test_a_parameter_at_its_bound_or_a_dark_channel_does_not_break_the_solve(solver):
    # black-obsidian's red kd runs to its bound 0 (log kd to -inf), and a channel that
    # is zero everywhere leaves its kd and ks nothing to fit: either way J^T J turns
    # singular, and a Cholesky factorisation in Dogleg's step returned NaN ("non-finite").
    truth = brdffit.ngan2005(fresnel="schlick")["black-obsidian"]
    table = data_synth.synthesize(truth, data_synth.half_vector_dense(N_LARGE, seed=0), noise=0.02)
    opts = {"fresnel": "schlick"}
    values = np.asarray(table.values).copy()
    values[:, 0] = 0.0
    dark = brdffit.Samples(table.wi, table.wo, values, channels=table.channels)
    for t in (table, dark):
        res = brdffit.fit(t, model_options=opts, solver=solver, multistart=1)
        assert res.converged, res.message
        ref = brdffit.fit(t, model_options=opts, multistart=1)  # LM
        assert abs(res.cost - ref.cost) <= 1e-9 * ref.cost
    # the dark channel's specular part is fitted away (its diffuse part is at 0 anyway)
    assert res.params["ks"][0] < 1e-6 * res.params["ks"][1:].min()
