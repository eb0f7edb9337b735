"""The fitter recovers known parameters from noise-free synthetic tables."""

import numpy as np
import pytest
from _fit_cases import FAMILY, max_rel_error, measure, ngan
from helpers import assert_allclose

import brdffit

# Noise-free data and float64: the optimum is the truth; 1e-6 leaves room for the
# termination tolerance (rtol 1e-8 on the scaled residual) on ill-conditioned m/eta.
RTOL = 1e-6


@pytest.mark.parametrize("name", ["alumina-oxide", "blue-acrylic", "black-soft-plastic"])
def test_cook_torrance_recovers_ngan_materials(name):
    # alumina-oxide has m = 0.0076, black-soft-plastic m = 0.325; the default 8 starts (from
    # one start, alumina-oxide's lightness fit ends in a local minimum at eta = 17)
    truth = ngan(name)
    res = brdffit.fit(measure(truth))
    assert res.converged, res.message
    assert max_rel_error(res, truth) < RTOL
    assert res.n_samples > 500 and res.max_theta == 80.0


@pytest.mark.parametrize(
    "model",
    [
        brdffit.Lambert(kd=[0.2, 0.5, 0.05]),
        brdffit.Phong(kd=[0.1, 0.2, 0.3], ks=[0.3, 0.2, 0.4], shininess=60.0),
        brdffit.BlinnPhong(kd=[0.1, 0.2, 0.3], ks=[0.3, 0.2, 0.4], shininess=300.0),
    ],
    ids=lambda m: m.name,
)
def test_other_models_recover(model):
    res = brdffit.fit(measure(model), model.name, multistart=1)
    assert res.converged, res.message
    assert max_rel_error(res, model) < RTOL


@pytest.mark.parametrize("name", list(FAMILY))
def test_family_recovers_from_the_default_starts(name, tmp_path):
    # every model of the family through the one fitter, from its own data-driven start: a
    # name (the registry's defaults) or, for Microfacet, a default model with the options
    truth = FAMILY[name]
    model = brdffit.Microfacet(**truth.options()) if name == "microfacet" else name
    res = brdffit.fit(measure(truth), model, multistart=1)
    assert res.converged, res.message
    assert set(res.params) == set(truth.parameters())
    assert max_rel_error(res, truth) < RTOL
    # the fit's JSON rebuilds the same model (namespaced names for a sum)
    path = tmp_path / "fit.json"
    res.to_json(path)
    back = brdffit.FitResult.from_json(path)
    assert type(back.model) is type(truth) and back.model.options() == truth.options()
    s = measure(truth)
    assert_allclose(back.model(s.wi[:50], s.wo[:50]), res.model(s.wi[:50], s.wo[:50]), rtol=0)


@pytest.mark.parametrize("solver", ["levenberg-marquardt", "dogleg"])
def test_each_solver_recovers(solver):
    truth = ngan("blue-acrylic")
    res = brdffit.fit(measure(truth), solver=solver, multistart=1)
    assert res.converged, res.message
    assert res.solver == solver
    assert max_rel_error(res, truth) < RTOL


@pytest.mark.parametrize("metric", ["l2", "log", "cube-root"])
def test_each_metric_recovers(metric):
    truth = ngan("blue-acrylic")
    res = brdffit.fit(measure(truth), metric=metric, multistart=1)
    assert res.converged, res.message
    assert res.metric == metric
    assert max_rel_error(res, truth) < RTOL


def test_multistart_keeps_the_best_start():
    # 1 % noise keeps the costs far above the rounding floor (noise-free ones are ~1e-24,
    # where "no worse than the best start" would compare rounding errors)
    truth = ngan("alumina-oxide")
    res = brdffit.fit(measure(truth, noise=0.01), multistart=8)
    assert res.start_costs.shape == (8,)
    assert res.cost <= np.min(res.start_costs) * (1 + 1e-9)
    assert max_rel_error(res, truth) < 0.05


def test_model_object_gives_options_start_and_fixed_value():
    truth = brdffit.ngan2005(fresnel="schlick")["blue-acrylic"]
    eta = float(truth.eta)
    start = brdffit.CookTorrance(kd=0.05, ks=0.05, m=0.02, eta=eta, fresnel="schlick")
    res = brdffit.fit(measure(truth), start, fixed=("eta",), multistart=1)
    assert res.options["fresnel"] == "schlick" and res.model.fresnel == "schlick"
    assert float(res.params["eta"]) == eta  # held bit-exactly: never passed through a transform
    assert float(res.stderr["eta"]) == 0.0
    assert res.converged, res.message
    assert max_rel_error(res, truth) < RTOL


def test_fixed_parameter_away_from_the_truth_makes_the_others_compensate():
    truth = brdffit.ngan2005(fresnel="schlick")["blue-acrylic"]
    start = brdffit.CookTorrance(kd=0.05, ks=0.05, m=0.02, eta=2.5, fresnel="schlick")
    res = brdffit.fit(measure(truth), start, fixed=("eta",), multistart=1)  # same compile
    assert float(res.params["eta"]) == 2.5
    assert abs(float(res.params["m"]) - float(truth.m)) > 1e-6


def test_coupled_constraint_is_respected():
    truth = brdffit.CoupledCookTorrance(ks=np.array([0.3, 0.5, 0.7]), m=0.15, eta=1.6)
    res = brdffit.fit(measure(truth), "coupled-cook-torrance", multistart=1)
    assert res.converged, res.message
    ks, eta = res.params["ks"], res.params["eta"]
    assert set(res.params) == {"ks", "m", "eta"}  # kd is derived, not fitted
    f0 = ((eta - 1) / (eta + 1)) ** 2
    assert_allclose(res.model.kd, (1 - ks) * f0, rtol=1e-12)  # kd + ks = 1 weights
    # the lecture form is the plain model with that kd
    plain = brdffit.CookTorrance.coupled(ks, res.params["m"], eta)
    s = measure(truth)
    assert_allclose(res.model(s.wi, s.wo), plain(s.wi, s.wo), rtol=1e-12)
    assert np.all((ks > 0) & (ks < 1))
    assert max_rel_error(res, truth) < RTOL


def test_eta_per_channel():
    truth = brdffit.CookTorrance(kd=[0.1, 0.2, 0.05], ks=0.8, m=0.1, eta=[1.3, 1.6, 2.4])
    res = brdffit.fit(measure(truth), per_channel=("eta",), multistart=1)
    assert res.params["eta"].shape == (3,)
    assert max_rel_error(res, truth) < RTOL


def test_constraints_hold_without_clipping():
    # a nearly index-matched, very smooth surface: eta close to 1 (F0 = 6e-4) and m small
    truth = brdffit.CookTorrance(kd=[0.3, 0.3, 0.3], ks=1.2, m=0.01, eta=1.05)
    res = brdffit.fit(measure(truth), multistart=1)
    assert float(res.params["m"]) > 0 and float(res.params["eta"]) > 1
    assert np.all(res.params["kd"] > 0) and np.all(res.params["ks"] > 0)
    assert max_rel_error(res, truth) < RTOL  # an interior value, recovered exactly: not clipped


def test_single_channel_table_fits_a_single_channel_model():
    truth = brdffit.CookTorrance(kd=0.1, ks=0.5, m=0.1, eta=1.5)
    res = brdffit.fit(measure(truth), multistart=1)
    assert res.params["kd"].shape == (1,)
    assert max_rel_error(res, truth) < RTOL


def test_result_model_reproduces_the_data():
    truth = ngan("blue-acrylic")
    s = measure(truth)
    res = brdffit.fit(s, multistart=1)
    f = np.asarray(res.model(s.wi, s.wo))
    assert_allclose(f, np.asarray(s.values), rtol=1e-6, atol=1e-9)  # noise-free: near-exact
    assert np.all(res.rmse < 1e-6)


def test_float32_fit_while_x64_is_on():
    # regression: optimistix's internal scalars followed the x64 default (float64) and
    # clashed with float32 parameters ("Vector and operator structures do not match")
    truth = ngan("blue-acrylic")
    s = measure(truth)
    s32 = brdffit.Samples(*(np.asarray(a, np.float32) for a in (s.wi, s.wo, s.values)))
    res = brdffit.fit(s32, multistart=1)
    assert res.converged, res.message
    # float32 residuals resolve the weak diffuse part of a sharp highlight to about 1 %
    assert max_rel_error(res, truth) < 0.05
