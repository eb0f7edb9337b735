"""The fit's residual Jacobian, and the fits it drives.

Where a model declares its channels independent, the residual's JVP builds ``J`` from
one forward product per parameter (``fit/_residual.py``), which holds only because
channel ``c`` depends on a per-channel parameter only through its entry ``c``. That is
an internal invariant, so it is checked here through the internal residual against
central finite differences (independent of any derivative code), for every model and
parametrisation, and the descent's normal equations against numpy's on the dense
matrix. The fits below go through the public API.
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
from brdffit.fit._fit import prepare
from brdffit.fit._residual import residual_fn, with_scale
from brdffit.fit._solver import NormalDescent

N_LARGE = 4000  # ~3500 samples in the fit domain: ~10.5k residual rows
N_SMALL = 300


def _large(model, noise=None):
    return data_synth.synthesize(model, data_synth.half_vector_dense(N_LARGE, seed=3), noise=noise)


CASES = [
    ("cook-torrance", {}),
    ("coupled-cook-torrance", {}),
    ("cook-torrance", {"per_channel": ("eta",)}),
    ("cook-torrance", {"fixed": {"m": 0.3}}),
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
    layout = problem.config.layout
    assert layout.independent  # every built-in model declares it
    fn = residual_fn(layout, problem.config.metric)
    args = (problem.template, with_scale("cosine-weighted", lambda d: d)(problem.data))
    start = {n: np.asarray(problem.template.get(n)) for n in layout.names}
    v = jnp.asarray(layout.to_unconstrained(start)) + 0.05  # nothing special
    return layout, fn, v, args


@pytest.mark.parametrize("model, kwargs", CASES, ids=IDS)
def test_jacobian_matches_finite_differences(model, kwargs):
    layout, fn, v, args = _linearised(model, kwargs)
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
    layout, fn, v, args = _linearised(model, kwargs)
    r, lin = jax.linearize(lambda y: fn(y, args), v)
    operator = lx.FunctionLinearOperator(lin, jax.eval_shape(lambda: v))
    info = optx.FunctionInfo.ResidualJac(r, operator)
    descent = NormalDescent(1e-8, 1e-10, channels=layout.channel_index())
    state = descent.query(v, info, descent.init(v, None))
    jac = np.asarray(jax.jacfwd(fn)(v, args))
    r = np.asarray(r)
    jtj, jtr = jac.T @ jac, jac.T @ r
    # the descent keeps them with the columns scaled to unit norm
    d = np.sqrt(np.diag(jtj))
    np.testing.assert_allclose(np.asarray(state.scale), d, rtol=1e-10)
    scaled = jtj / np.outer(d, d)
    np.testing.assert_allclose(np.asarray(state.jtj), scaled, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(
        np.asarray(state.jtr), jtr / d, rtol=1e-10, atol=1e-12 * abs(jtr / d).max()
    )


@pytest.mark.parametrize("solver", ["levenberg-marquardt", "dogleg"])
def test_large_table_recovers_the_truth(solver):
    truth = ngan("alumina-oxide")  # m = 0.0076: the narrowest lobe of the set
    res = brdffit.fit(_large(truth), solver=solver, multistart=1)
    assert res.converged, res.message
    assert max_rel_error(res, truth) < 1e-6


def test_a_fit_resolved_to_rounding_stops_as_converged():
    # A noisy 20k-sample table on which a batched solve used to reject every step once
    # at the minimum, shrink its trust region without end and stop at max_steps with y
    # and the cost unchanged. It must stop as converged, at the minimum that
    # optimistix's own, untuned LevenbergMarquardt finds from the same start.
    truth = brdffit.ngan2005(fresnel="schlick")["black-obsidian"]
    table = data_synth.synthesize(
        truth, data_synth.half_vector_dense(20000, seed=0), noise=0.02, seed=9
    )
    opts = {"fresnel": "schlick"}
    one = brdffit.fit(table, model_options=opts, multistart=1)
    many = brdffit.fit_many([table], model_options=opts, multistart=1, batched=True)[0]
    assert one.converged and many.converged, (one.message, many.message)
    assert one.iterations <= 30 and many.iterations <= 30
    # the independent solve: optimistix's LevenbergMarquardt on the same residual
    problem = prepare(table, "cook-torrance", multistart=1, model_options=opts)
    layout = problem.config.layout
    fn = residual_fn(layout, problem.config.metric)
    args = (problem.template, with_scale("cosine-weighted", lambda d: d)(problem.data))
    start = {k: np.maximum(v, 1e-9) for k, v in one.params.items()}  # inside every range
    y0 = jnp.asarray(layout.to_unconstrained(start))
    y0 = y0 + 0.02 * jnp.sign(y0)  # a start beside the minimum
    ref = optx.least_squares(
        fn, optx.LevenbergMarquardt(1e-12, 1e-14), y0, args, max_steps=2000, throw=False
    )
    r = fn(ref.value, args)
    cost_ref = 0.5 * float(jnp.sum(r * r)) * float(args[1]["scale"]) ** 2
    assert one.cost <= cost_ref * (1 + 1e-10) and many.cost <= cost_ref * (1 + 1e-10)
    phys = layout.physical(ref.value)
    # atol: the red kd runs to its bound 0 (1e-14 and below), where the point at which
    # the drift stops is arbitrary and only a value far below the others' matters
    for k in one.free:
        np.testing.assert_allclose(one.params[k], np.asarray(phys[k]), rtol=1e-5, atol=1e-8)
        np.testing.assert_allclose(many.params[k], np.asarray(phys[k]), rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("solver", ["dogleg", "levenberg-marquardt"])
def test_a_parameter_at_its_bound_or_a_dark_channel_does_not_break_the_solve(solver):
    # black-obsidian's red kd runs to its bound 0, and a channel that is zero everywhere
    # leaves its kd and ks nothing to fit: either way J^T J turns singular.
    truth = brdffit.ngan2005(fresnel="schlick")["black-obsidian"]
    table = data_synth.synthesize(truth, data_synth.half_vector_dense(N_LARGE, seed=0), noise=0.02)
    opts = {"fresnel": "schlick"}
    values = np.asarray(table.values).copy()
    values[:, 0] = 0.0
    dark = brdffit.Samples(table.wi, table.wo, values, channels=table.channels)
    for t in (table, dark):
        res = brdffit.fit(t, model_options=opts, solver=solver, multistart=1)
        # optimistix's own Dogleg has only its Cauchy criterion, which a parameter
        # drifting to its bound never meets (its steps in log kd stay large): it may run
        # to max_steps, at the same minimum; brdffit's Levenberg-Marquardt stops there
        assert res.converged or solver == "dogleg", res.message
        assert np.all(np.isfinite(res.params["kd"]))
        ref = brdffit.fit(t, model_options=opts, multistart=1)  # LM
        assert ref.converged, ref.message
        assert abs(res.cost - ref.cost) <= 1e-8 * ref.cost
    # the dark channel's specular part is fitted away (its diffuse part is at 0 anyway)
    assert res.params["ks"][0] < 1e-6 * res.params["ks"][1:].min()
