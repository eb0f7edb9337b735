"""A model defined here and nowhere else works everywhere (issue 13's acceptance test).

The class below is the whole model: its parameter declarations, its formula and its
registration. fit, fit_many, the fit JSON, the renderer, data_synth, the MERL writer and
the CLI take it with no edit anywhere in the package.
"""

import json
import sys
import textwrap
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_allclose, assert_finite

import brdffit as bf
import data_synth
from brdffit.cli import main


@bf.register_model
class GaussLobe(bf.AbstractBRDF):
    """Lambert plus a spherical Gaussian lobe around the mirror direction, normalised
    over the sphere: ``kd/pi + ks k exp(k (r.wo - 1)) / (2 pi (1 - exp(-2k)))``."""

    kd: jax.Array = bf.parameter(
        per_channel=True, constraint=bf.Interval(0.0, 1.0), default=0.3, linear=True
    )
    ks: jax.Array = bf.parameter(
        per_channel=True, constraint=bf.Interval(0.0, 1.0), default=0.2, linear=True
    )
    width: jax.Array = bf.parameter(
        per_channel=False,
        constraint=bf.Interval(0.01, 1.0),
        default=0.2,
        grid=(0.03, 0.06, 0.1, 0.2, 0.4, 0.8),
    )
    name: ClassVar[str] = "test-gauss-lobe"
    channels_independent: ClassVar[bool] = True

    def evaluate(self, g):
        mu = 2.0 * g.ci * g.co - g.wi_dot_wo  # the mirror of wi about z, dotted with wo
        k = 1.0 / (self.width * self.width)
        lobe = k * jnp.exp(k * (mu - 1.0)) / (2.0 * jnp.pi * (1.0 - jnp.exp(-2.0 * k)))
        lobe = lobe[..., None]  # (..., 1); the channels (C,) as (1, ..., 1, C): equal ranks
        kd, ks = (jnp.reshape(p, (1,) * (lobe.ndim - 1) + (-1,)) for p in (self.kd, self.ks))
        return kd / jnp.pi + ks * lobe


TRUTH = GaussLobe(kd=np.array([0.2, 0.3, 0.1]), ks=np.array([0.5, 0.4, 0.3]), width=0.15)


@pytest.fixture(scope="module")
def table():
    return data_synth.synthesize(TRUTH, data_synth.half_vector_dense(1500, seed=2))


def _by_hand(wi, wo):
    """The formula above, written in numpy."""
    r = np.stack([-wi[:, 0], -wi[:, 1], wi[:, 2]], -1)
    k = 1.0 / 0.15**2
    lobe = k * np.exp(k * (np.sum(r * wo, -1) - 1.0)) / (2 * np.pi * (1 - np.exp(-2 * k)))
    f = np.array([0.2, 0.3, 0.1]) / np.pi + np.array([0.5, 0.4, 0.3]) * lobe[:, None]
    return np.where(((wi[:, 2] > 0) & (wo[:, 2] > 0))[:, None], f, 0.0)


def test_synthesize_evaluates_the_model(table):
    wi, wo = np.asarray(table.wi), np.asarray(table.wo)
    assert_allclose(np.asarray(table.values), _by_hand(wi, wo), rtol=1e-12)


def test_fit_recovers_the_parameters(table):
    res = bf.fit(table, "test-gauss-lobe")
    assert res.converged, res.message
    assert type(res.model) is GaussLobe
    for name, value in TRUTH.values().items():
        assert_allclose(res.params[name], value, rtol=1e-6, err_msg=name)


def test_fit_many_and_the_json_round_trip(table, tmp_path):
    other = data_synth.synthesize(
        TRUTH.replace(width=jnp.asarray(0.3)), data_synth.half_vector_dense(1200, seed=5)
    )
    results = bf.fit_many([table, other], GaussLobe, multistart=2)
    assert_allclose(results[1].params["width"], 0.3, rtol=1e-6)
    path = tmp_path / "fit.json"
    results[0].to_json(path)
    assert json.loads(path.read_text())["model"] == "test-gauss-lobe"
    back = bf.FitResult.from_json(path)
    assert type(back.model) is GaussLobe
    wi, wo = np.asarray(table.wi), np.asarray(table.wo)
    assert_allclose(back.model(wi, wo), results[0].model(wi, wo), rtol=0)


def test_render_and_the_merl_writer(tmp_path):
    image = np.asarray(bf.render(TRUTH, "phong", size=24, dtype=np.float32))
    assert image.shape == (24, 24, 3)
    assert_finite(image)
    assert image.max() > 0
    path = tmp_path / "lobe.binary"
    bf.save(TRUTH, path)
    measured = bf.load(path, table=True)
    # at cell centres the table holds the formula's value (through the file's float64)
    cells = np.arange(0, bf.merl.MERL_CELLS, 9973)
    wi, wo = bf.merl.cell_centre_dirs(cells)
    keep = bf.merl.above_horizon(cells)
    assert keep.sum() > 50
    assert_allclose(measured(wi[keep], wo[keep]), _by_hand(wi[keep], wo[keep]), rtol=1e-12)


def test_the_cli_finds_it_by_name(table, tmp_path, capsys):
    csv = tmp_path / "lobe.csv"
    bf.save(table, csv)
    out = tmp_path / "lobe.json"
    assert main(["fit", str(csv), "--model", "test-gauss-lobe", "--out", str(out)]) == 0
    assert_allclose(bf.FitResult.from_json(out).params["width"], 0.15, rtol=1e-6)
    assert "test-gauss-lobe" in capsys.readouterr().out


def test_a_plugin_package_adds_a_model_through_its_entry_point(tmp_path, monkeypatch):
    # a package on the path with an entry point in the group brdffit.models
    (tmp_path / "brdffit_plugin_demo.py").write_text(
        textwrap.dedent(
            """
            from test_new_model import GaussLobe

            class PluginLobe(GaussLobe):
                pass
            """
        )
    )
    info = tmp_path / "brdffit_plugin_demo-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: brdffit-plugin-demo\nVersion: 0.1\n"
    )
    (info / "entry_points.txt").write_text(
        "[brdffit.models]\nplugin-lobe = brdffit_plugin_demo:PluginLobe\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "plugin-lobe" in bf.model_names()
    cls = bf.model_class("plugin-lobe")
    assert cls.__name__ == "PluginLobe" and issubclass(cls, GaussLobe)
    monkeypatch.delitem(sys.modules, "brdffit_plugin_demo", raising=False)
