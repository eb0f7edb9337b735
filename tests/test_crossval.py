"""K-fold cross-validation with folds by geometry (brdffit.fit.cross_validate).

Independent facts: a cosine-weighted Lambertian fit has the closed form
``kd = pi sum(f cos^2) / sum(cos^2)`` over the samples it sees, so each fold's ``kd``
shows which samples it was fitted on; held-out residuals recomputed in numpy from
``kd / pi``; whole geometry groups stay in one fold.
"""

import numpy as np
import pytest

import brdffit as bf
import data_synth as ds
from brdffit.fit import cross_validate
from brdffit.fit._crossval import assign_folds, geometry_groups


def _lambert_table(noise=0.02, seed=0):
    truth = bf.Lambert(kd=[0.6, 0.4, 0.2])
    geom = ds.hemisphere(theta_i_deg=[5, 15, 25, 35, 45, 55, 65, 75], n_theta_o=6, n_phi_o=8)
    return ds.synthesize(truth, geom, noise=noise, seed=seed)


def test_groups_by_wi_on_a_rig_and_by_theta_i_bands_otherwise():
    s = _lambert_table()
    group, how = geometry_groups(s)
    assert how == "wi"
    assert np.unique(group).size == 8  # eight light positions
    wi = np.asarray(s.wi)
    for g in np.unique(group):
        assert np.allclose(wi[group == g], wi[group == g][0])
    u = ds.synthesize(bf.Lambert(kd=0.5), ds.uniform(400, seed=1))
    group, how = geometry_groups(u)
    assert how == "theta_i bands"
    theta = np.degrees(np.arccos(np.asarray(u.wi)[:, 2]))
    for g in np.unique(group):  # one 5-degree band per group
        band = np.floor(theta[group == g] / 5.0)
        assert np.all(band == band[0])


def test_folds_keep_groups_whole_and_balanced():
    rng = np.random.default_rng(0)
    group = rng.integers(0, 40, 2000)
    fold = assign_folds(group, 5, seed=3)
    for g in np.unique(group):
        assert np.unique(fold[group == g]).size == 1
    counts = np.bincount(fold, minlength=5)
    assert counts.min() > 0.8 * counts.max()
    with pytest.raises(ValueError, match="geometry group"):
        assign_folds(np.array([0, 0, 1, 1]), 3)


def test_each_fold_is_fitted_without_its_heldout_samples():
    s = _lambert_table()
    # a given start skips the data-driven guess: the solve alone decides kd
    init = {"kd": [0.5, 0.5, 0.5]}
    cv = cross_validate(s, "lambert", folds=4, metric="cosine-weighted", init=init)
    f = np.asarray(s.values)
    c2 = np.asarray(s.wi)[:, 2:3] ** 2
    inside = np.minimum(np.asarray(s.wi)[:, 2], np.asarray(s.wo)[:, 2]) >= np.cos(
        np.radians(80.0 + 1e-9)
    )
    assert cv.converged
    for k, res in enumerate(cv.fold_fits):
        train = inside & (cv.fold != k)
        # least squares of (kd / pi - f) cos_i: kd = pi sum(f cos^2) / sum(cos^2) over the
        # training samples
        kd = np.pi * (f[train] * c2[train]).sum(axis=0) / c2[train].sum()
        assert np.allclose(res.params["kd"], kd, rtol=1e-6)
        held = inside & (cv.fold == k)
        r = (res.params["kd"] / np.pi - f[held]) * np.sqrt(c2[held])
        assert np.allclose(cv.rmse_heldout[k], np.sqrt(np.mean(r**2, axis=0)), rtol=1e-9)
    kd = np.pi * (f[inside] * c2[inside]).sum(axis=0) / c2[inside].sum()
    assert np.allclose(cv.fit.params["kd"], kd, rtol=1e-6)
    assert cv.n_heldout.sum() == inside.sum()


def test_heldout_error_is_not_below_training_error_on_average():
    s = _lambert_table(noise=0.02, seed=5)
    # the settings of the test above: one compiled program serves both
    init = {"kd": [0.5, 0.5, 0.5]}
    cv = cross_validate(s, "lambert", folds=4, metric="cosine-weighted", init=init)
    assert np.all(np.isfinite(cv.rmse_heldout)) and np.all(np.isfinite(cv.rmse_train))
    # averaged over folds, held-out >= train up to the noise of an RMS estimate from
    # ~70 samples per fold and channel (relative SE ~ 1/sqrt(2 * 70 * 4) ~ 4 %)
    assert cv.rmse_heldout.mean() >= 0.92 * cv.rmse_train.mean()


def test_bad_folds():
    s = _lambert_table()
    with pytest.raises(ValueError, match="folds"):
        cross_validate(s, "lambert", folds=1)
    with pytest.raises(ValueError, match="Samples"):
        cross_validate(np.zeros(3), "lambert")
