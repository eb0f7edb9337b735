"""FitResult: JSON schema and round trip, convergence reporting, fit_many."""

import json
import os
import threading

import numpy as np
import pytest
from _fit_cases import measure, ngan
from helpers import assert_allclose

import brdffit
import data_synth

SCHEMA = {
    "model",
    "params",
    "options",
    "stderr",
    "rmse",
    "rmse_metric",
    "metric",
    "converged",
    "message",
    "iterations",
    "n_samples",
    "seconds",
    "compile_seconds",
    "brdffit_version",
    "settings",
    "warnings",
    "source",
}


@pytest.fixture(scope="module")
def table():
    return measure(ngan("blue-acrylic"))


@pytest.fixture(scope="module")
def result(table):
    return brdffit.fit(table, multistart=1)


def test_json_schema_keys(result, tmp_path):
    path = tmp_path / "fit.json"
    result.to_json(path)
    d = json.loads(path.read_text())
    assert set(d) == SCHEMA
    assert set(d["params"]) == {"kd", "ks", "m", "eta"} == set(d["stderr"])
    assert len(d["params"]["kd"]) == 3 and isinstance(d["params"]["m"], float)
    assert d["model"] == "cook-torrance" and d["metric"] == "lightness"  # the default
    assert d["options"] == {"distribution": "beckmann", "fresnel": "dielectric"}
    assert d["settings"]["max_theta"] == 80.0 and d["settings"]["fixed"] == []
    assert isinstance(d["warnings"], list)
    assert d["brdffit_version"] == brdffit.__version__


def test_json_round_trip_rebuilds_the_model(result, table, tmp_path):
    path = tmp_path / "fit.json"
    result.to_json(path)
    back = brdffit.FitResult.from_json(path)
    for k in result.params:
        assert_allclose(back.params[k], result.params[k], rtol=0)  # repr round-trips floats
        assert_allclose(back.stderr[k], result.stderr[k], rtol=0)
    assert back.converged == result.converged and back.n_samples == result.n_samples
    f0, f1 = result.model(table.wi, table.wo), back.model(table.wi, table.wo)
    assert_allclose(f1, f0, rtol=0)
    assert back.model.fresnel == result.model.fresnel


def test_phong_json_uses_shininess(table, tmp_path):
    res = brdffit.fit(measure(brdffit.Phong(0.2, 0.3, 50.0)), "phong", multistart=1)
    path = tmp_path / "phong.json"
    res.to_json(path)
    d = json.loads(path.read_text())
    assert set(d["params"]) == {"kd", "ks", "shininess"}
    assert isinstance(brdffit.FitResult.from_json(path).model, brdffit.Phong)


def test_from_json_names_the_file_on_bad_content(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"model": "lambert",\n "params": }')
    with pytest.raises(ValueError, match="bad.json: line 2"):
        brdffit.FitResult.from_json(path)


def test_non_convergence_is_reported_not_raised(table):
    res = brdffit.fit(table, max_steps=1, multistart=1)
    assert res.converged is False
    assert "maximum number of steps" in res.message
    with pytest.raises(RuntimeError, match="did not converge"):
        brdffit.fit(table, max_steps=1, multistart=1, throw=True)


def test_result_reports_rmse_both_units(result):
    assert result.rmse.shape == (3,) and result.rmse_metric.shape == (3,)
    assert result.iterations > 0 and result.seconds > 0
    assert "±" in result.summary()


@pytest.mark.parametrize("metric", ["cosine-weighted", "log"])
def test_rmse_against_numpy(metric):
    # noisy data, so the RMSE is far from 0; weights, some of them 0 (those samples drop out)
    base = measure(ngan("blue-acrylic"), noise=0.05, seed=3)
    weight = np.random.default_rng(0).uniform(0.5, 2.0, len(base))
    weight[::7] = 0.0
    table = brdffit.Samples(base.wi, base.wo, base.values, weight=weight)
    res = brdffit.fit(table, metric=metric, multistart=1)
    wi, wo, ref = (np.asarray(a, np.float64) for a in (table.wi, table.wo, table.values))
    keep = (np.minimum(wi[:, 2], wo[:, 2]) >= np.cos(np.radians(80.0))) & (weight > 0)
    f = np.asarray(res.model(wi, wo), np.float64)[keep]
    ci, w, ref = wi[keep, 2:3], weight[keep, None], ref[keep]
    assert_allclose(res.rmse, np.sqrt(np.mean((f - ref) ** 2, axis=0)), rtol=1e-10)
    if metric == "log":
        r = (np.log1p(f * ci) - np.log1p(ref * ci)) * w
    else:
        r = (f - ref) * ci * w
    assert_allclose(res.rmse_metric, np.sqrt(np.mean(r**2, axis=0)), rtol=1e-10)
    assert res.n_samples == int(keep.sum())


def test_fit_many_agrees_with_fit_on_two_workers(table, monkeypatch):
    others = [measure(ngan("alumina-oxide")), measure(ngan("black-soft-plastic"))]
    tables = [table] + others
    # two solves must be running at the same time to pass the barrier: one worker
    # would time out on it
    from brdffit.fit import _many

    barrier = threading.Barrier(2, timeout=120)
    solve = _many.solve_problem
    threads, calls = set(), []

    def solve_problem(problem):
        threads.add(threading.get_ident())
        calls.append(problem)
        if len(calls) <= 2:  # the first two solves meet here
            try:
                barrier.wait()
            except threading.BrokenBarrierError:
                pass
        return solve(problem)

    monkeypatch.setattr(_many, "solve_problem", solve_problem)
    many = brdffit.fit_many(tables, multistart=1, workers=2)
    assert not barrier.broken and len(threads) == 2
    assert len(many) == 3
    for s, r in zip(tables, many, strict=True):
        one = brdffit.fit(s, multistart=1)
        for k in one.params:
            # the same steps on a padded table: only the summation order differs
            assert_allclose(r.params[k], one.params[k], rtol=1e-6)
        assert r.converged == one.converged


def test_fit_many_batched_agrees_with_fit(table):
    tables = [table, measure(ngan("alumina-oxide")), measure(ngan("black-soft-plastic"))]
    many = brdffit.fit_many(tables, multistart=1, batched=True, chunk_size=2)
    for s, r in zip(tables, many, strict=True):
        one = brdffit.fit(s, multistart=1)
        for k in one.params:
            assert_allclose(r.params[k], one.params[k], rtol=1e-6)
        assert r.converged and one.converged


def test_fit_many_compiles_once_for_tables_of_different_sizes():
    # The tables are padded to the largest one, so one compiled program serves them all
    # (only the first table's result reports compile time), and the zero-weight padding
    # changes no result.
    truths = [ngan("alumina-oxide"), ngan("black-soft-plastic"), ngan("blue-acrylic")]
    tables = [
        data_synth.synthesize(t, data_synth.half_vector_dense(n, seed=k), noise=0.01, seed=k)
        for k, (t, n) in enumerate(zip(truths, (701, 901, 1101), strict=True))
    ]
    many = brdffit.fit_many(tables, multistart=1, workers=1)
    assert [r.compile_seconds > 0 for r in many] == [True, False, False]
    assert all(r.converged for r in many)
    # one table against its own fit (each fit of another size compiles anew)
    one = brdffit.fit(tables[0], multistart=1)
    assert many[0].n_samples == one.n_samples
    for k in one.params:
        assert_allclose(many[0].params[k], one.params[k], rtol=1e-6)


def test_padding_past_the_guess_subset_changes_no_start():
    # Cayman (1439 samples) padded beside a table longer than the guess's 4096-sample
    # subset: padding rows must take no place of its samples in the grid search. They
    # once took 70 % of the strided part, and the 8 starts' costs moved by 6 %.
    short = brdffit.load(os.path.join(os.path.dirname(__file__), "data", "cayman.brdf"))
    long = data_synth.synthesize(
        ngan("alumina-oxide"), data_synth.half_vector_dense(6000, seed=2), noise=0.01, seed=2
    )
    many = brdffit.fit_many([short, long], workers=1)
    one = brdffit.fit(short)
    assert many[0].n_samples == one.n_samples < 4096 < many[1].n_samples
    # the same starts: the grid search saw the same samples (only summation order differs)
    assert_allclose(many[0].start_costs, one.start_costs, rtol=1e-9)
    assert_allclose(many[0].cost, one.cost, rtol=1e-9)


def test_fit_many_rejects_zero_workers(table):
    with pytest.raises(ValueError, match="workers"):
        brdffit.fit_many([table], workers=0)


def test_fit_many_float32_with_workers_finishes(table):
    # float32 solves on two worker threads at once (optimistix's QR solves deadlocked in
    # XLA there). Run in a daemon thread so a regression fails here instead of hanging.

    out = {}

    def run():
        out["res"] = brdffit.fit_many([table, table], dtype=np.float32, multistart=2, workers=2)

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(timeout=300)
    assert "res" in out, "fit_many(dtype=float32, workers=2) did not finish in 300 s"
    one = brdffit.fit(table, dtype=np.float32, multistart=2)
    for r in out["res"]:
        assert r.params["m"].dtype == np.float64  # reported as float64 arrays
        assert_allclose(r.params["m"], one.params["m"], rtol=1e-4)
