"""The checks after every fit (fit/_checks.py): each code on a synthetic case built to
trigger it, and on one that must not; and the degenerate results of real measurements,
recreated synthetically, never passing silently."""

import json

import numpy as np
import pytest
from _fit_cases import measure, ngan
from helpers import assert_allclose

import brdffit as bf
import data_synth


def codes(result) -> set:
    return {w.code for w in result.warnings}


@pytest.fixture(scope="module")
def clean():
    """A well-posed fit: blue acrylic, noise-free, the default geometry."""
    return bf.fit(measure(ngan("blue-acrylic")), multistart=1)


def test_a_good_fit_has_no_warnings(clean):
    assert clean.converged
    assert clean.warnings == []


def test_not_converged():
    res = bf.fit(measure(ngan("blue-acrylic")), multistart=1, max_steps=1)
    assert "not-converged" in codes(res)
    assert any("maximum number of steps" in w.message for w in res.warnings)


def test_at_bound_names_the_parameter_and_channel():
    # no diffuse red at all: kd[0] runs to its bound 0
    truth = bf.CookTorrance(kd=np.array([0.0, 0.2, 0.3]), ks=0.6, m=0.2, eta=1.5)
    res = bf.fit(measure(truth), multistart=1)
    hits = [w.message for w in res.warnings if w.code == "at-bound"]
    assert len(hits) == 1 and hits[0].startswith("kd[0] = ")
    # a roughness below the fit's floor (1e-3) pins m there
    smooth = bf.CookTorrance(kd=0.2, ks=0.6, m=3e-4, eta=1.5)
    res = bf.fit(measure(smooth), multistart=1)
    assert any(w.code == "at-bound" and w.message.startswith("m = ") for w in res.warnings)


def test_degenerate_when_the_geometry_cannot_separate_ks_and_f0():
    # every sample near the mirror at small theta_d: F is F0 throughout, and only the
    # product ks F0 is measured
    wi, wo = data_synth.half_vector_dense(3000, seed=4)
    cos_d = np.sum(np.asarray(wi) * (np.asarray(wi) + np.asarray(wo)), -1)
    cos_d /= np.linalg.norm(np.asarray(wi) + np.asarray(wo), axis=-1)
    near = cos_d > np.cos(np.radians(8.0))
    truth = bf.CookTorrance(kd=0.1, ks=0.5, m=0.1, eta=1.6)
    table = data_synth.synthesize(truth, (np.asarray(wi)[near], np.asarray(wo)[near]))
    res = bf.fit(table, multistart=1)
    hits = [w.message for w in res.warnings if w.code == "degenerate"]
    assert any("ks" in m and "eta" in m for m in hits), res.warnings


def test_energy_when_kd_plus_ks_exceeds_one():
    bright = bf.CookTorrance(kd=0.9, ks=1.2, m=0.4, eta=3.0)  # albedo near 1.9 at normal
    res = bf.fit(measure(bright), multistart=1)
    assert_allclose(res.params["kd"], 0.9, rtol=1e-6)
    assert "energy" in codes(res)
    direct = np.asarray(bf.albedo(bright, np.radians([0.0])))
    assert direct.max() > 1.0  # the model itself, by the same quadrature


def test_lobe_off_and_dark_when_a_lobe_or_the_diffuse_part_is_held_away(clean):
    table = measure(ngan("blue-acrylic"))
    off = bf.fit(table, multistart=1, fixed={"ks": 1e-9})
    assert "lobe-off" in codes(off) and "lobe-off" not in codes(clean)
    black = bf.fit(table, multistart=1, fixed={"kd": 1e-9})
    assert "dark" in codes(black) and "dark" not in codes(clean)


def test_warnings_go_into_the_json(tmp_path):
    res = bf.fit(measure(ngan("blue-acrylic")), multistart=1, max_steps=1)
    path = tmp_path / "fit.json"
    res.to_json(path)
    d = json.loads(path.read_text())
    assert {"code": "not-converged", "message": res.warnings[0].message} in d["warnings"]
    assert bf.FitResult.from_json(path).warnings == res.warnings


# ---------------------------------------------------------------- the degenerate cases


def _ct_numpy(p: dict, wi, wo):
    """Cook-Torrance (Beckmann, V-cavity, dielectric F) from REFERENCE §2, in numpy."""
    kd, ks = np.asarray(p["kd"], float), np.asarray(p["ks"], float)
    m, eta = float(p["m"]), np.asarray(p["eta"], float)
    ci, co = wi[:, 2], wo[:, 2]
    h = wi + wo
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    ch, c = h[:, 2], np.sum(wo * h, axis=1)
    d = np.exp(-(1 - ch**2) / (ch**2 * m * m)) / (np.pi * m * m * ch**4)
    g = np.minimum(1.0, np.minimum(2 * ch * co / c, 2 * ch * ci / c))
    gg = np.sqrt(eta[None] ** 2 + c[:, None] ** 2 - 1)
    cc = c[:, None]
    f = (
        0.5
        * (gg - cc) ** 2
        / (gg + cc) ** 2
        * (1 + ((cc * (gg + cc) - 1) / (cc * (gg - cc) + 1)) ** 2)
    )
    return kd / np.pi + ks * f * (d * g / (4 * ci * co))[:, None]


DEGENERATE = {
    # eta -> 1 with ks -> infinity: a specular part so faint that only ks F0 is seen
    "eta-to-one": bf.CookTorrance(kd=0.3, ks=1.2, m=0.05, eta=1.0 + 4e-4),
    # a narrow lobe on a bright diffuse base: the lobe must be found, not switched off
    "narrow-lobe": bf.CookTorrance(kd=0.6, ks=0.1, m=0.01, eta=1.5),
    # kd + ks above one in a channel
    "kd-plus-ks": bf.CookTorrance(kd=np.array([0.8, 0.3, 0.3]), ks=1.1, m=0.3, eta=5.0),
}


@pytest.mark.parametrize("name", list(DEGENERATE))
def test_json_parameters_reproduce_the_reported_rmse(name, tmp_path):
    truth = DEGENERATE[name]
    table = data_synth.synthesize(truth, data_synth.half_vector_dense(4000, seed=7), noise=0.02)
    res = bf.fit(table)
    path = tmp_path / "fit.json"
    res.to_json(path)
    d = json.loads(path.read_text())
    wi, wo = np.asarray(table.wi, float), np.asarray(table.wo, float)
    keep = np.minimum(wi[:, 2], wo[:, 2]) >= np.cos(np.radians(d["settings"]["max_theta"]))
    f = _ct_numpy(d["params"], wi[keep], wo[keep])
    rmse = np.sqrt(np.mean((f - np.asarray(table.values)[keep]) ** 2, axis=0))
    assert_allclose(rmse, d["rmse"], rtol=1e-6)
    if name == "narrow-lobe":  # found: its lobe recovered, nothing to warn about
        assert_allclose(res.params["m"], 0.01, rtol=0.05)
        assert "lobe-off" not in codes(res)
    else:  # each case is flagged
        assert codes(res) & {"at-bound", "degenerate", "energy"}, res.warnings


def test_a_narrow_lobe_on_a_bright_base_is_found_from_the_default_starts():
    # the optimum a scipy fit found where a fit from one start switched the lobe off
    truth = bf.CookTorrance(kd=0.7, ks=0.03, m=0.006, eta=1.5)
    table = data_synth.synthesize(truth, data_synth.half_vector_dense(4000, seed=8), noise=0.01)
    res = bf.fit(table)
    assert_allclose(res.params["m"], 0.006, rtol=0.05)
    assert_allclose(res.params["ks"], 0.03, rtol=0.1)
    assert "lobe-off" not in codes(res)


def test_energy_conserve_holds_the_albedo_at_one():
    bright = bf.CookTorrance(kd=0.9, ks=1.2, m=0.4, eta=3.0)  # albedo near 1.9 at normal
    table = measure(bright)
    res = bf.fit(table, multistart=1, energy="conserve")
    assert res.converged, res.message
    a = np.asarray(bf.albedo(res.model, np.radians([0.0, 40.0, 70.0, 85.0]), n=128))
    assert a.max() <= 1.0 + 2e-3  # the finer rule: within the quadrature's error of 1
    assert a.max() > 0.97  # and not far below: the data want more
    assert "energy" not in codes(res)
    free = bf.fit(table, multistart=1)
    assert free.cost < res.cost  # the constraint binds


@pytest.mark.parametrize(
    "model, rule",
    [
        (bf.Lambert(kd=[0.2, 0.5, 0.7]), 32),  # far below 1: the coarse rule
        (bf.Lambert(kd=[0.2, 0.99, 1.2]), 64),  # near 1 and above: the fine rule
    ],
)
def test_energy_albedo_is_the_coarse_or_the_fine_rule(model, rule):
    """The energy check gives brdffit.albedo's value of the rule it picks: the coarse one
    far below 1, the fine one near 1 (an internal invariant of fit/_checks). The fit
    computes it in float32: within 2e-5 of the float64 rule, a hundredth of the check's
    tolerance of 2e-3."""
    from brdffit.fit._checks import ALBEDO_ANGLES_DEG, energy_albedo

    got = np.asarray(energy_albedo(model))
    assert got.dtype == np.float32
    want = np.asarray(bf.albedo(model, np.deg2rad(ALBEDO_ANGLES_DEG), n=rule))
    np.testing.assert_allclose(got, want, rtol=0, atol=2e-5)
    other = np.asarray(bf.albedo(model, np.deg2rad(ALBEDO_ANGLES_DEG), n=96 - rule))
    assert np.max(np.abs(got - other)) > 1e-3  # the two rules differ: the pick is tested


@pytest.mark.parametrize("n", [1, 2, 7, 1000, 100_000])
def test_highlight_quantiles_are_numpys_lower_quantiles(n):
    """The highlight checks' median and 99.9th percentile per row equal
    ``numpy.quantile(..., method="lower")`` (an internal invariant of fit/_checks: its
    sort must select the same order statistics)."""
    from brdffit.fit._checks import highlight_quantiles

    rng = np.random.default_rng(n)
    lum = rng.lognormal(size=(2, n))
    lum[1, : n // 3] = lum[1, 0]  # ties, as a table of many equal values has
    want = np.quantile(lum, [0.5, 0.999], axis=-1, method="lower")
    np.testing.assert_array_equal(highlight_quantiles(lum), want)
