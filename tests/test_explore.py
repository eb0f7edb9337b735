"""brdffit.explore: sliders from the declarations, a move's frame against the model built
directly (its slice, lobe, rendered sphere and RMSE), no recompilation, the static PNG."""

from __future__ import annotations

import base64

import jax
import numpy as np
import pytest
from helpers import assert_allclose

import brdffit as bf
from brdffit.plot import Explorer
from brdffit.plot._explore import slider_specs


def _dir(theta, phi):
    t, p = np.radians(theta), np.radians(phi)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t) + 0 * p], -1)


@pytest.fixture(scope="module")
def samples():
    import data_synth

    truth = bf.CookTorrance(kd=[0.1, 0.2, 0.3], ks=[0.8, 0.6, 0.4], m=0.25, eta=1.6)
    return data_synth.synthesize(truth, data_synth.hemisphere(), noise=0.02, seed=4)


@pytest.fixture(scope="module")
def explorer(samples):
    return bf.explore(bf.CookTorrance(kd=0.2, ks=0.5, m=0.3, eta=1.5), samples, size=32)


def test_one_slider_per_declared_parameter_and_channel(explorer):
    labels = [s.label for s in explorer.specs]
    assert labels == [f"{n}[{c}]" for n in ("kd", "ks") for c in "rgb"] + ["m", "eta"]
    params = bf.CookTorrance().parameters()
    for s in explorer.specs:
        c = params[s.name].constraint
        assert c.lo <= s.lo <= s.value <= s.hi <= c.hi, s
    scale = {s.label: s.scale for s in explorer.specs}
    assert scale["kd[r]"] == "linear" and scale["m"] == "log" and scale["eta"] == "log"
    # a sum's namespaced parameters, the held kd left out
    specs = slider_specs(bf.Lambert(kd=0.3) + bf.GGX(kd=0.0), ("r", "g", "b"))
    assert [x.label for x in specs] == ["lambert.kd", "ggx.ks", "ggx.alpha", "ggx.eta"]


def test_a_move_redraws_the_model_built_directly(explorer, samples):
    ex = explorer
    ex.update(m=0.12, eta=2.0, **{"kd[g]": 0.4, "ks[b]": 0.9})
    direct = bf.CookTorrance(kd=[0.2, 0.4, 0.2], ks=[0.5, 0.5, 0.9], m=0.12, eta=2.0)
    for name, v in direct.values().items():
        assert_allclose(ex.model.values()[name], v)
    # the slice's lines: the model at the slice's geometry, built here
    x = np.asarray(ex._slice_lines[0].get_xdata())
    wi = _dir(np.full_like(x, 30.0), 0.0)
    wo = _dir(np.abs(x), np.where(x >= 0, 180.0, 0.0))
    f = np.asarray(direct(wi, wo))
    for ch, line in enumerate(ex._slice_lines):
        assert_allclose(line.get_ydata(), f[:, ch], rtol=1e-10, atol=1e-14)
    for ch, line in enumerate(ex._polar_lines):
        assert_allclose(line.get_ydata(), f[:, ch] * np.cos(np.radians(x)), rtol=1e-10, atol=1e-14)
    # the sphere: the renderer's exact sphere of the model, in the same exposure
    _, _, image, rmse = ex.compute()
    assert_allclose(image, np.asarray(bf.exact(direct, size=32)), rtol=1e-9, atol=1e-12)
    assert ex._image.get_array().shape == (32, 32, 3)
    # the RMSE over the domain: theta_i, theta_o <= 80°
    wi_s, wo_s = np.asarray(samples.wi), np.asarray(samples.wo)
    inside = np.minimum(wi_s[:, 2], wo_s[:, 2]) >= np.cos(np.radians(80.0))
    err = np.asarray(direct(wi_s[inside], wo_s[inside])) - np.asarray(samples.values)[inside]
    assert_allclose(ex.rmse, np.sqrt(np.mean(err**2, axis=0)), rtol=1e-9)
    assert_allclose(rmse, ex.rmse)
    assert ex.n_used == int(inside.sum())
    assert ex._suptitle.get_text().startswith("cook-torrance: RMSE r ")


def test_the_rmse_at_a_fit_is_the_fitters_rmse(samples):
    fit = bf.fit(samples, "lambert", multistart=1)
    ex = bf.explore(fit, samples, size=16)
    assert_allclose(ex.rmse, fit.rmse, rtol=1e-6)
    assert ex.max_theta == fit.max_theta


def test_moves_do_not_compile_again(explorer):
    explorer.update(m=0.2)  # compiled by the fixture already; this move warms the padding
    compiles = []

    def listener(event, duration, **kwargs):
        if event == "/jax/core/compile/backend_compile_duration":
            compiles.append(event)

    jax.monitoring.register_event_duration_secs_listener(listener)
    try:
        for k in range(5):
            explorer.update(m=0.1 + 0.05 * k, **{"ks[r]": 0.2 + 0.1 * k})
        explorer.update(theta_i=55.0)  # new slice geometry and points, same shapes
    finally:
        jax.monitoring.unregister_event_duration_listener(listener)
    assert compiles == []
    assert explorer.theta_i == 55.0
    assert explorer._slice_data.panels[0].theta_i == 55.0


def test_the_widget_moves_the_model_and_the_bundle_has_a_png(samples):
    ex = bf.explore(bf.CookTorrance(), samples, size=32)  # the fixture's compiled frame
    bundle = ex._repr_mimebundle_()
    assert base64.b64decode(bundle["image/png"])[:8] == b"\x89PNG\r\n\x1a\n"
    assert "application/vnd.jupyter.widget-view+json" in bundle
    assert set(ex._sliders) == {s.label for s in ex.specs} | {"theta_i"}
    before = ex.png()
    ex._sliders["m"].value = 0.05  # as a user's drag: the observer redraws
    assert_allclose(ex.model.values()["m"], 0.05, rtol=1e-12)
    assert ex.png() != before
    assert "RMSE" in ex._label.value
    ex.update(m=0.4)  # and a programmatic move shows on the slider
    assert ex._sliders["m"].value == pytest.approx(0.4)


def test_bad_input_names_what_is_wrong(explorer, samples):
    with pytest.raises(ValueError, match="no slider 'sigma'"):
        explorer.update(sigma=0.3)
    with pytest.raises(ValueError, match=r"\[0, 90\)"):
        explorer.update(theta_i=95.0)
    with pytest.raises(ValueError, match="must be Samples"):
        bf.explore(bf.Lambert(), "scan.csv")
    with pytest.raises(ValueError, match="first argument"):
        bf.explore(object())
    with pytest.raises(ValueError, match="theta_i"):
        Explorer(bf.Lambert(), theta_i=90.0)


def test_import_brdffit_loads_neither_matplotlib_nor_ipywidgets():
    """brdffit.explore imports the explorer on its first call, not with the package."""
    import subprocess
    import sys

    code = (
        "import sys, brdffit\n"
        "assert callable(brdffit.explore)\n"
        "print(sorted(m for m in ('matplotlib', 'ipywidgets') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_a_grey_model_without_data():
    """No data: no points, no RMSE; one channel: the sphere drawn grey (regression: the
    axis limits of a slice without points)."""
    ex = bf.explore(bf.Lambert(kd=0.4), size=16, log=False)
    assert ex.rmse is None and [s.label for s in ex.specs] == ["kd"]
    ex.update(kd=0.8, theta_i=60.0)
    x = np.asarray(ex._slice_lines[0].get_xdata())
    lit = np.abs(x) < 90.0
    assert_allclose(np.asarray(ex._slice_lines[0].get_ydata())[lit], 0.8 / np.pi, rtol=1e-12)
    rgb = np.asarray(ex._image.get_array())
    assert rgb.shape == (16, 16, 3) and np.all(rgb[..., 0] == rgb[..., 1])
