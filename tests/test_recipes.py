"""data_synth recipes, model specs, the Ngan 2005 conversion, and both command lines."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from importlib import resources

import equinox as eqx
import numpy as np
import pytest

import brdffit
import data_synth
from brdffit.cli import main as brdffit_main
from tests.helpers import assert_allclose, assert_finite


@eqx.filter_jit
def _truth(model, wi, wo):
    """The model evaluated directly (jitted so that tests do not dispatch op by op)."""
    return model(wi, wo)


ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _arrays(s):
    return [np.asarray(x) for x in (s.wi, s.wo, s.values)]


# -- recipes ---------------------------------------------------------------------------
def test_recipe_list_holds_the_named_data_sets():
    names = data_synth.recipes()
    for name in ("gold-in-plane-1pct", "ngan-blue-acrylic-hemisphere"):
        assert name in names
    assert len(names) >= 6
    kinds = {data_synth.recipe(n).geometry["type"] for n in names}
    assert kinds == set(data_synth.GEOMETRIES)  # every rig is exercised by some recipe


@pytest.mark.parametrize("name", data_synth.recipes())
def test_every_recipe_builds_and_is_deterministic(name):
    r = data_synth.recipe(name)
    assert r.description
    a, b = data_synth.build(name), data_synth.build(name)
    for x, y in zip(_arrays(a), _arrays(b), strict=True):
        assert x.tobytes() == y.tobytes()
    assert_finite(_arrays(a))
    assert len(a) > 0 and a.meta.format == "synthetic"
    notes = dict(a.meta.notes)
    assert notes["recipe"] == name and notes["seed"] == str(r.seed)
    # Every shipped recipe has noise: another seed gives other values.
    assert r.noise
    c = data_synth.build(name, seed=r.seed + 1)
    assert not np.array_equal(_arrays(a)[2], _arrays(c)[2])


def test_gold_in_plane_recipe_is_what_it_says():
    s = data_synth.build("gold-in-plane-1pct")
    # 6 lights x 171 detector angles, 9 per light lost to the 4.5 degree retro cut-off.
    assert len(s) == 6 * 171 - 6 * 9 and s.meta.n_dropped == 54
    gold = brdffit.CookTorrance(kd=0.0, ks=1.0, m=0.15, eta=brdffit.material("gold").eta)
    truth = np.asarray(_truth(gold, s.wi, s.wo))
    lit = truth > 0  # far from the highlight Beckmann's D underflows to exactly 0
    assert np.all(np.asarray(s.values)[~lit] == 0)
    rel = np.asarray(s.values)[lit] / truth[lit] - 1
    assert rel.size > 2000
    # 1 % relative noise: the sample sd is within 5 standard errors of 0.01.
    assert abs(rel.std() - 0.01) < 5 * 0.01 / np.sqrt(2 * rel.size)


def test_ngan_blue_acrylic_hemisphere_uses_the_published_fit():
    r = data_synth.recipe("ngan-blue-acrylic-hemisphere")
    model = data_synth.make_model(r.model)
    fit = brdffit.ngan2005()["blue-acrylic"]
    for field in ("kd", "ks", "m", "eta"):
        assert_allclose(getattr(model, field), getattr(fit, field), rtol=0)
    assert model.fresnel == "schlick"
    s = data_synth.build(r)
    assert len(s) + s.meta.n_dropped == 4 * 18 * 36


def test_user_recipe_file_and_bad_files(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(
        'seed = 3\n[model]\nmodel = "lambert"\nkd = 0.25\n'
        '[geometry]\ntype = "uniform"\nn = 100\n[noise]\nrelative = 0.1\n'
    )
    s = data_synth.build(str(path))
    assert len(s) == 100 and dict(s.meta.notes)["seed"] == "3"
    truth = 0.25 / np.pi
    assert abs(np.mean(np.asarray(s.values)) / truth - 1) < 5 * 0.1 / np.sqrt(100)
    broken = tmp_path / "broken.toml"
    broken.write_text("[model\nkd = 1\n")
    with pytest.raises(ValueError, match="broken.toml"):
        data_synth.read_recipe(broken)
    no_geometry = tmp_path / "nogeo.toml"
    no_geometry.write_text('[model]\nmodel = "lambert"\n')
    with pytest.raises(ValueError, match=r"nogeo.toml: a recipe needs a \[geometry\] table"):
        data_synth.read_recipe(no_geometry)
    with pytest.raises(ValueError, match="unknown recipe 'gold-in-plane'.*Did you mean"):
        data_synth.recipe("gold-in-plane")


# -- model and geometry specs ----------------------------------------------------------------
def test_model_specs_build_the_named_models():
    ct = data_synth.make_model({"material": "gold", "m": 0.3, "ks": 0.5})
    assert isinstance(ct, brdffit.CookTorrance) and ct.fresnel == "dielectric"
    assert_allclose(ct.eta, brdffit.material("gold").eta, rtol=0)
    assert float(ct.m) == 0.3 and float(ct.ks) == 0.5 and float(ct.kd) == 0.0
    f0 = data_synth.make_model({"f0": 0.04})
    assert_allclose(f0.eta, 1.5, rtol=1e-12)  # (1 + 0.2) / (1 - 0.2)
    bp = data_synth.make_model({"model": "blinn-phong", "kd": [0.5, 0.1, 0.1], "shininess": 80})
    assert isinstance(bp, brdffit.BlinnPhong) and float(bp.shininess) == 80.0
    assert_allclose(bp.kd, [0.5, 0.1, 0.1], rtol=0)
    rougher = data_synth.make_model({"ngan": "blue-acrylic", "m": 0.1})
    assert float(rougher.m) == 0.1
    assert_allclose(rougher.kd, brdffit.ngan2005()["blue-acrylic"].kd, rtol=0)


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ({"model": "ward"}, "unknown model 'ward'"),
        ({"model": "lambert", "m": 0.1}, "does not take m"),
        ({"material": "gold", "eta": 1.5}, "at most one of eta, f0 and material"),
        ({"material": "unobtainium"}, "unknown material 'unobtainium'"),
        ({"ngan": "blue-acrylc"}, "Did you mean 'blue-acrylic'"),
        ({"f0": 1.2}, "f0 must lie in (0, 1)"),
        ({"m": -0.1}, "must be > 0"),
    ],
)
def test_bad_model_specs(spec, needle):
    with pytest.raises(ValueError) as err:
        data_synth.make_model(spec)
    assert needle in str(err.value)


def test_geometry_specs():
    geo = data_synth.make_geometry(
        {
            "type": "in-plane",
            "theta_i_deg": [30],
            "theta_o_deg": {"start": -80, "stop": 80, "step": 40},
        }
    )
    assert_allclose(np.rad2deg(np.arccos(geo.wo[:, 2])), [80, 40, 0, 40, 80], atol=1e-12)
    a = data_synth.make_geometry({"type": "uniform", "n": 10}, seed=4)
    assert np.array_equal(a.wi, data_synth.uniform(10, seed=4).wi)
    with pytest.raises(ValueError, match="unknown geometry 'sphere'"):
        data_synth.make_geometry({"type": "sphere"})
    with pytest.raises(ValueError, match="does not take n"):
        data_synth.make_geometry({"type": "hemisphere", "n": 10})


# -- the Ngan 2005 conversion, checked against the published formula --------------------------
def _bbm_cook_torrance(row, wi, wo):
    """bbm's model written out: albedo/pi + albedo_s F_schlick D_beckmann G / (pi cos_i cos_o)."""
    albedo = np.array([float(row[f"diffuse_albedo_{c}"]) for c in "rgb"])
    albedo_s = np.array([float(row[f"specular_albedo_{c}"]) for c in "rgb"])
    f0, m = float(row["f0"]), float(row["roughness"])
    h = (wi + wo) / np.linalg.norm(wi + wo)
    ci, co, ch, vh = wi[2], wo[2], h[2], wo @ h
    tan2 = (1 - ch**2) / ch**2
    d = np.exp(-tan2 / m**2) / (np.pi * m**2 * ch**4)
    g = min(1.0, 2 * ch * co / vh, 2 * ch * ci / vh)
    fresnel = f0 + (1 - f0) * (1 - vh) ** 5
    return albedo / np.pi + albedo_s * fresnel * d * g / (np.pi * ci * co)


def _direction(theta_deg, phi_deg):
    t, p = np.deg2rad(theta_deg), np.deg2rad(phi_deg)
    return np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])


@pytest.mark.parametrize("name", ["blue-acrylic", "alum-bronze", "black-soft-plastic", "nickel"])
def test_ngan_conversion_matches_the_published_bbm_formula(name):
    text = resources.files("brdffit").joinpath("data", "ngan2005_cooktorrance.csv").read_text()
    row = next(r for r in csv.DictReader(text.splitlines()) if r["material"] == name)
    model = brdffit.ngan2005()[name]
    m = float(row["roughness"])
    pairs = [
        ((30, 0), (30, 180)),  # mirror direction: the peak
        ((30, 0), (30 + np.rad2deg(m), 180)),  # one roughness off the peak
        ((45, 20), (50, 210)),
        ((10, 0), (70, 90)),
        ((75, 0), (60, 170)),  # grazing: Fresnel and G matter
    ]
    for (ti, pi_), (to, po) in pairs:
        wi, wo = _direction(ti, pi_), _direction(to, po)
        want = _bbm_cook_torrance(row, wi, wo)
        got = np.asarray(_truth(model, wi, wo))
        assert_allclose(got, want, rtol=1e-10)


def test_merl_table_puts_samples_in_their_cells():
    from brdffit import _merl_table as mt

    lam = brdffit.Lambert(kd=np.array([0.2, 0.4, 0.6]))
    s = data_synth.synthesize(lam, data_synth.merl_grid(stride=50), noise=0.01, seed=0)
    table = data_synth.merl_table(s).reshape(3, -1)
    # Independent cell arithmetic: the centre of every 50th cell that is above the
    # horizon (tan th tan td |cos pd| < 1, see test_synth) holds one sample, in order.
    idx = np.arange(0, 90 * 90 * 180, 50)
    ih, itd, ipd = idx // (90 * 180), (idx // 180) % 90, idx % 180
    th = ((ih + 0.5) / 90) ** 2 * (np.pi / 2)
    td = (itd + 0.5) / 90 * (np.pi / 2)
    pd = (ipd + 0.5) / 180 * np.pi
    cells = idx[np.tan(th) * np.tan(td) * np.abs(np.cos(pd)) < 1]
    assert_allclose(table[:, cells].T, np.asarray(s.values), rtol=0)
    others = np.ones(90 * 90 * 180, bool)
    others[cells] = False
    scale = np.array([1.0, 1.15, 1.66]) / 1500  # REFERENCE §4: stored -1 means invalid
    assert np.all(table[:, others] / scale[:, None] == -1.0)
    off_grid = data_synth.synthesize(lam, data_synth.uniform(10))
    with pytest.raises(ValueError, match="not at a MERL cell centre"):
        data_synth.merl_table(off_grid)
    assert mt.MERL_CELLS == 90 * 90 * 180


# -- command lines --------------------------------------------------------------------------
def _run(*args):
    env = dict(os.environ, BRDFFIT_CACHE_DIR="off", PYTHONPATH=ROOT)
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, cwd=ROOT, env=env, timeout=120
    )


def test_python_m_data_synth_list_and_build(tmp_path, capsys):
    out = _run("-m", "data_synth", "list")
    assert out.returncode == 0, out.stderr
    for name in data_synth.recipes():
        assert f"{name}\n" in out.stdout
    path = tmp_path / "gold.csv"
    out = _run("-m", "data_synth", "build", "gold-in-plane-1pct", "-o", str(path))
    assert out.returncode == 0, out.stderr
    assert "972 samples" in out.stdout and str(path) in out.stdout
    back = brdffit.load(path)
    want = data_synth.build("gold-in-plane-1pct")
    assert len(back) == len(want) == 972
    assert_allclose(np.asarray(back.values), np.asarray(want.values), rtol=1e-12)
    from data_synth.__main__ import main as data_synth_main

    assert data_synth_main(["build", "no-such-recipe", "-o", str(path)]) == 1
    assert "unknown recipe 'no-such-recipe'" in capsys.readouterr().err


def test_brdffit_synth_example_command(tmp_path, capsys):
    path = tmp_path / "gold.csv"
    argv = "synth --model cook-torrance --material gold --m 0.2 --ks 0.5 --geometry hemisphere"
    rc = brdffit_main([*argv.split(), "--noise", "0.01", "--seed", "0", "-o", str(path)])
    assert rc == 0
    printed = capsys.readouterr().out
    assert f"wrote {path}: 2592 samples, 3 channels (r,g,b) (seed 0)" in printed
    back = brdffit.load(path)
    gold = brdffit.CookTorrance(kd=0.0, ks=0.5, m=0.2, eta=brdffit.material("gold").eta)
    geo = data_synth.hemisphere()
    assert len(back) == 2592
    rel = np.asarray(back.values) / np.asarray(_truth(gold, geo.wi, geo.wo)) - 1
    assert abs(rel.std() - 0.01) < 5 * 0.01 / np.sqrt(2 * rel.size)  # 5 standard errors
    # The same command again: the same bytes.
    again = tmp_path / "again.csv"
    assert brdffit_main([*argv.split(), "--noise", "0.01", "-o", str(again)]) == 0
    assert again.read_bytes() == path.read_bytes()


def test_brdffit_synth_recipe_ngan_and_merl_binary(tmp_path, capsys):
    npz = tmp_path / "r.npz"
    assert brdffit_main(["synth", "--recipe", "phong-lecture-in-plane", "-o", str(npz)]) == 0
    assert len(brdffit.load(npz)) == len(data_synth.build("phong-lecture-in-plane"))
    acrylic = tmp_path / "a.csv"
    argv = ["synth", "--ngan", "blue-acrylic", "--geometry", "half-vector-dense", "--n", "300"]
    assert brdffit_main([*argv, "-o", str(acrylic)]) == 0
    s = brdffit.load(acrylic)
    assert_allclose(
        np.asarray(s.values),
        np.asarray(_truth(brdffit.ngan2005()["blue-acrylic"], s.wi, s.wo)),
        rtol=1e-8,
    )
    merl = tmp_path / "t.binary"
    argv = ["synth", "--model", "lambert", "--kd", "0.2,0.4,0.6", "--geometry", "merl-grid"]
    assert brdffit_main([*argv, "--stride", "3", "-o", str(merl)]) == 0
    assert merl.stat().st_size == 12 + 3 * 8 * 90 * 90 * 180  # REFERENCE §4: 34,992,012 bytes
    capsys.readouterr()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        ("--material unobtainium", "unknown material 'unobtainium'"),
        ("--noise -0.1", "--noise must be a finite number >= 0, got -0.1"),
        ("--jitter -1", "--jitter must be a finite number >= 0"),
        ("--model lambert --m 0.2", "--m not accepted by --model lambert"),
        ("--geometry hemisphere --n 5", "--n does not apply to --geometry hemisphere"),
        ("--recipe gold-in-plane-1pct --kd 0.3", "--recipe fixes model, geometry and noise"),
        ("--recipe nope", "unknown recipe 'nope'"),
        ("--seed -1", "--seed must be an integer >= 0"),
        ("--geometry in-plane --theta-i 95", "theta_i_deg"),
    ],
)
def test_brdffit_synth_bad_input_errors_clearly(tmp_path, capsys, args, needle):
    rc = brdffit_main(["synth", *args.split(), "-o", str(tmp_path / "x.csv")])
    err = capsys.readouterr().err
    assert rc == 1
    assert err.startswith("brdffit synth: error: ") and needle in err
    assert not (tmp_path / "x.csv").exists()


def test_brdffit_synth_unknown_geometry_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as stop:
        brdffit_main(["synth", "--geometry", "sphere", "-o", "x.csv"])
    assert stop.value.code == 2
    assert "invalid choice: 'sphere'" in capsys.readouterr().err


def test_brdffit_synth_help_and_missing_output(capsys):
    with pytest.raises(SystemExit):
        brdffit_main(["synth", "--help"])
    text = capsys.readouterr().out
    assert "examples:" in text and "--recipe gold-in-plane-1pct" in text
    assert brdffit_main(["synth", "--kd", "0.5"]) == 1
    assert "-o/--output FILE is required" in capsys.readouterr().err
