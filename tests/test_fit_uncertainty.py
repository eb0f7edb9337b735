"""Standard errors: sandwich and classic against an independent finite-difference computation."""

import numpy as np
from _fit_cases import measure, ngan

import brdffit
import data_synth


def _numeric_stderr(res, table, **options):
    """Sandwich and classic stderr from a numpy central-difference Jacobian in physical units.

    The residual is the cosine-weighted one, (f - f_ref) cos theta_i, over the fit domain.
    """
    wi, wo = np.asarray(table.wi), np.asarray(table.wo)
    keep = (wi[:, 2] >= np.cos(np.deg2rad(80))) & (wo[:, 2] >= np.cos(np.deg2rad(80)))
    wi, wo, ref = wi[keep], wo[keep], np.asarray(table.values)[keep]
    names = list(res.params)
    sizes = [res.params[n].size for n in names]
    x0 = np.concatenate([np.atleast_1d(res.params[n]) for n in names])

    def resid(x):
        parts = np.split(x, np.cumsum(sizes)[:-1])
        p = {n: (v if s > 1 else v[0]) for n, v, s in zip(names, parts, sizes, strict=True)}
        f = np.asarray(brdffit.CookTorrance(**p, **options)(wi, wo))
        return ((f - ref) * wi[:, 2:3]).reshape(-1)

    r = resid(x0)
    jac = np.empty((r.size, x0.size))
    for k in range(x0.size):
        # central differences; one-sided at a bound 0, with a step that still moves f
        h = 1e-6 * max(abs(x0[k]), 1e-3)
        lo, hi = x0.copy(), x0.copy()
        lo[k] = x0[k] - h if x0[k] > h else x0[k]
        hi[k] = x0[k] + h
        jac[:, k] = (resid(hi) - resid(lo)) / (hi[k] - lo[k])
    bread = np.linalg.inv(jac.T @ jac)
    sandwich = bread @ (jac.T * r**2) @ jac @ bread
    classic = bread * (r @ r) / (r.size - x0.size)
    return np.sqrt(np.diag(sandwich)), np.sqrt(np.diag(classic)), names, sizes


def _flat(d, names):
    return np.concatenate([np.atleast_1d(d[n]) for n in names])


def test_stderr_matches_finite_differences():
    table = measure(ngan("blue-acrylic"), noise=0.02, seed=3)
    res = brdffit.fit(table, multistart=1, metric="cosine-weighted")
    sandwich, classic, names, _ = _numeric_stderr(res, table)
    # central differences with h = 1e-6 relative: about 1e-6 relative error in J;
    # the stationarity of the solution is also only reached to the solver tolerance.
    np.testing.assert_allclose(_flat(res.stderr_sandwich, names), sandwich, rtol=1e-3)
    np.testing.assert_allclose(_flat(res.stderr_classic, names), classic, rtol=1e-3)
    np.testing.assert_array_equal(_flat(res.stderr, names), _flat(res.stderr_sandwich, names))


def test_a_parameter_at_its_bound_gets_the_standard_error_of_the_data():
    # black-obsidian's red kd runs to its bound 0 (log kd to -inf), where the Jacobian in
    # the solver's coordinates, kd df/dkd, vanishes with it: J^T J is then regular but
    # ill-conditioned by ~1e50. Its Cholesky inverse still gives, through the map to
    # physical units, the standard error that the data put on kd (a pseudo-inverse
    # dropped that direction and reported ~1e-40)
    truth = brdffit.ngan2005(fresnel="schlick")["black-obsidian"]
    geometry = data_synth.half_vector_dense(4000, seed=0)
    table = data_synth.synthesize(truth, geometry, noise=0.02, seed=0)
    res = brdffit.fit(
        table, multistart=1, metric="cosine-weighted", model_options={"fresnel": "schlick"}
    )
    assert res.params["kd"][0] < 1e-20 < 1e-3 < res.params["kd"][1:].min()
    sandwich, classic, names, _ = _numeric_stderr(res, table, fresnel="schlick")
    assert 1e-4 < sandwich[0] < 1e-2  # the data's uncertainty on kd, at the bound too
    np.testing.assert_allclose(_flat(res.stderr_sandwich, names), sandwich, rtol=1e-3)
    np.testing.assert_allclose(_flat(res.stderr_classic, names), classic, rtol=1e-3)


def test_sandwich_covers_the_truth_under_multiplicative_noise():
    truth = ngan("blue-acrylic")
    true = np.concatenate([np.atleast_1d(np.asarray(getattr(truth, n))) for n in res_names()])
    tables = [measure(truth, noise=0.02, seed=s) for s in range(4)]
    inside_s, inside_c = [], []
    for r in brdffit.fit_many(tables, multistart=1, chunk_size=2):
        err = np.abs(_flat(r.params, res_names()) - true)
        inside_s += list(err <= 3 * _flat(r.stderr_sandwich, res_names()))
        inside_c += list(err <= 3 * _flat(r.stderr_classic, res_names()))
    # 32 parameters; a calibrated 3-sigma interval covers 99.7 %: allow a few misses
    assert np.mean(inside_s) >= 0.85
    assert np.mean(inside_s) >= np.mean(inside_c)  # the classic form is overconfident here


def res_names():
    return ["kd", "ks", "m", "eta"]


def test_parameters_no_residual_depends_on_get_a_standard_error_of_zero():
    # with ks held at 0, m and eta move nothing: their columns of J are zero, the factor
    # of J^T J fails in the compiled solve, and the host's pseudo-inverse reports them as
    # undetermined (0) while kd keeps the standard error of a Lambert fit of the same data
    table = data_synth.synthesize(
        brdffit.Lambert(kd=[0.2, 0.4, 0.6]),
        data_synth.half_vector_dense(2000, seed=0),
        noise=0.02,
        seed=0,
    )
    lam = brdffit.fit(table, "lambert", multistart=1)
    for dtype, rtol in ((np.float64, 1e-9), (np.float32, 1e-3)):
        res = brdffit.fit(
            table,
            "cook-torrance",
            fixed={"ks": 0.0},
            init={"m": 0.3, "eta": 1.5},
            multistart=1,
            dtype=dtype,
        )
        for se in (res.stderr_sandwich, res.stderr_classic):
            assert se["m"] == 0.0 and se["eta"] == 0.0
        # (the classic form's degrees of freedom count the two undetermined coordinates)
        np.testing.assert_allclose(res.stderr_sandwich["kd"], lam.stderr_sandwich["kd"], rtol=rtol)
        dof = res.n_samples * 3 - np.array([3, 5])
        np.testing.assert_allclose(
            res.stderr_classic["kd"],
            lam.stderr_classic["kd"] * np.sqrt(dof[0] / dof[1]),
            rtol=rtol,
        )
        assert np.all(np.isfinite(res.correlation))
