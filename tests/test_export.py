"""Export to renderers (brdffit.export, `brdffit export`), checked against Mitsuba 3 itself.

Mitsuba's `scalar_rgb` variant evaluates one direction pair per call (about 1 us each here),
so the 1e4 pairs of an exact export are a plain loop. Its `si.wi` is brdffit's `wo`, its `wo`
brdffit's `wi`, and `eval` returns `f cos(theta_i)` (REFERENCE §8.1).
"""

from __future__ import annotations

import json
import os
import warnings

import mitsuba as mi
import numpy as np
import pytest

import brdffit as bf
from brdffit import export
from brdffit.cli import main
from brdffit.export import _measure
from brdffit.fit import FitResult

mi.set_variant("scalar_rgb")

RGB = np.array


def _models_exact():
    """Models with an exact Mitsuba equivalent, one per kind of BSDF tree."""
    return {
        "lambert": bf.Lambert(RGB([0.2, 0.5, 0.7])),
        "ggx-conductor": bf.GGXConductor(0.3, RGB([0.2, 0.5, 1.2]), RGB([3.0, 2.5, 2.0])),
        "beckmann-walter-conductor": bf.Microfacet(
            None,
            RGB([0.9, 0.7, 0.5]),
            0.15,
            RGB([0.2, 0.5, 1.2]),
            RGB([3.0, 2.5, 2.0]),
            distribution="beckmann",
            shadowing="smith-separable",
            g1="walter",
            fresnel="conductor",
            diffuse=False,
        ),
        "lambert-ggx-dielectric": bf.Microfacet(
            RGB([0.2, 0.3, 0.4]), RGB([0.5, 0.4, 0.3]), 0.2, 1.6, shadowing="smith-separable"
        ),
        "lambert+two-lobes": bf.Lambert(RGB([0.2, 0.3, 0.4]))
        + bf.Microfacet(None, 0.3, 0.08, 1.5, shadowing="smith-separable", diffuse=False)
        + bf.Microfacet(
            None, 0.2, 0.5, RGB([1.4, 1.5, 1.7]), shadowing="smith-separable", diffuse=False
        ),
    }


def _pairs(n: int, seed: int):
    """Uniform directions in the upper hemisphere (theta up to 89.4 deg), float32-exact."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(2):
        v = rng.normal(size=(n, 3))
        v[:, 2] = np.abs(v[:, 2]) + 0.01
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        out.append(v.astype(np.float32).astype(np.float64))  # the directions Mitsuba sees
    return out


def _mitsuba_eval(bsdf, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """Mitsuba's `bsdf.eval` = brdffit's `f(wi, wo) cos(theta_i)`, `(N, 3)`."""
    ctx = mi.BSDFContext()
    si = mi.SurfaceInteraction3f()
    out = np.empty((wi.shape[0], 3))
    for j in range(wi.shape[0]):
        si.wi = mi.Vector3f(*wo[j])  # Mitsuba's wi points to the viewer: brdffit's wo
        out[j] = bsdf.eval(ctx, si, mi.Vector3f(*wi[j]))
    return out


def _load_xml(text: str):
    return mi.load_string(text.replace("<bsdf ", '<bsdf version="3.0.0" ', 1))


def _f_cos(model, wi, wo):
    return _measure.model_f(model, wi, wo) * wi[:, 2:3]  # jitted, in float64


@pytest.mark.parametrize("name", list(_models_exact()))
def test_exact_mitsuba_export_equals_mitsuba_eval(name):
    model = _models_exact()[name]
    out = export.export(model, "mitsuba")
    assert out.exact and out.warning() is None, out.differences
    wi, wo = _pairs(10_000, seed=len(name))
    ref = _f_cos(model, wi, wo)
    got = _mitsuba_eval(mi.load_dict(out.material), wi, wo)
    assert np.all(np.isfinite(got)) and np.all(ref >= 0) and np.mean(ref > 1e-3) > 0.05
    # Mitsuba computes in float32: relative 1e-5 is about 100 float32 ulps. atol: far in
    # Beckmann's tail exp(-x), x = tan^2/alpha^2, has float32 relative error x * 6e-8 (1e-5
    # at x = 170) and underflows to 0; values below 1e-8 of the peak are compared absolutely
    atol = 1e-8 * np.max(ref)
    np.testing.assert_allclose(got, ref, rtol=1e-5, atol=atol)
    # the XML snippet is the same BSDF
    xml = export.text(out, fmt="xml")
    got_xml = _mitsuba_eval(_load_xml(xml), wi[:500], wo[:500])
    np.testing.assert_allclose(got_xml, ref[:500], rtol=1e-5, atol=atol)


def _stated_vs_mitsuba(model):
    """(the export's stated difference, the same measure with Mitsuba evaluating the export)."""
    out = export.export(model, "mitsuba")
    wi, wo = _measure.pairs()
    cosines = (wi[:, 2] * wo[:, 2])[:, None]
    f_model = _measure.model_f(model, wi, wo) * cosines
    f_mitsuba = _mitsuba_eval(mi.load_dict(out.material), wi, wo) * wo[:, 2:3]  # f ci co
    return out, _measure.difference(f_model, f_mitsuba)


@pytest.mark.parametrize(
    "model",
    [
        bf.GGX(RGB([0.2, 0.3, 0.4]), 0.5, 0.2, 1.5),  # height-correlated G
        bf.CookTorrance(RGB([0.1, 0.2, 0.3]), RGB([0.5, 0.4, 0.3]), 0.25, 1.5),  # V-cavity G
        # the demo's gold: kd + ks = 1.02 does not fit in a blend of reflectances <= 1
        bf.Microfacet(
            0.02, 1.0, 0.2, RGB([0.18, 0.42, 1.37]), RGB([3.42, 2.35, 1.77]),
            shadowing="smith-separable", fresnel="conductor",
        ),
    ],
    ids=["ggx", "cook-torrance", "kd+ks>1"],
)
def test_approximate_mitsuba_export_states_the_difference_mitsuba_measures(model):
    out, by_mitsuba = _stated_vs_mitsuba(model)
    assert not out.exact
    assert "measured RMS difference" in out.warning()
    assert " G " in out.warning() or "add up to 1.02 > 1" in out.warning()
    assert np.all(out.measured.relative > 1e-3)  # a real difference, not rounding
    # the stated number is the one Mitsuba's own evaluation gives, to its float32 precision
    np.testing.assert_allclose(out.measured.rms, by_mitsuba.rms, rtol=1e-4)
    for x in out.measured.relative:  # and the message states it
        assert f"{100 * x:.3g}%" in out.warning()


def test_to_mitsuba_warns_only_when_approximate(tmp_path):
    exact = bf.GGXConductor(0.3, RGB([0.2, 0.5, 1.2]), RGB([3.0, 2.5, 2.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d = _fit_result(exact).to_mitsuba()
    assert d["type"] == "roughconductor" and d["distribution"] == "ggx"
    assert d["eta"] == {"type": "rgb", "value": [0.2, 0.5, 1.2]}
    with pytest.warns(export.ExportWarning, match="height-correlated"):
        d = _fit_result(bf.GGX(0.2, 0.5, 0.2, 1.5)).to_mitsuba()
    assert d["type"] == "blendbsdf"


@pytest.mark.parametrize(
    "model, target, match",
    [
        (bf.OrenNayar(0.5, 0.3), "mitsuba", "Oren-Nayar .* sigma = 0"),
        (bf.Phong(0.3, 0.5, 20.0), "mitsuba", "'phong' has no Mitsuba 3 equivalent"),
        (bf.ABC(), "pbrt", "'abc' has no pbrt-v4 equivalent"),
        (bf.CookTorrance(0.1, 0.5, 0.2, 1.5), "gltf", "glTF's D is GGX"),
        (bf.CookTorrance(0.1, 0.5, 0.2, 1.5), "pbrt", "Trowbridge-Reitz"),
        (bf.GGX(0.1, RGB([0.5, 0.4, 0.3]), 0.2, 1.5), "pbrt", "no scale"),
    ],
)
def test_no_equivalent_is_refused_with_the_difference(model, target, match):
    with pytest.raises(ValueError, match=match):
        export.export(model, target)


@pytest.mark.parametrize("target", ["mitsuba", "pbrt"])
def test_weights_past_one_export_the_closest_of_the_candidates(target):
    model = bf.GGX(0.5, 0.8, 0.2, 1.5)  # kd + ks = 1.3: no mix of reflectances <= 1 holds it
    out = export.export(model, target)
    assert "add up to 1.3 > 1" in out.warning()
    module = {"mitsuba": export._mitsuba, "pbrt": export._pbrt}[target]
    options = module.candidates(model)
    assert len(options) >= 2  # every term scaled by 1/1.3, or one term shrunk
    errors = [np.mean(export.measure(model, target, m).relative) for m, _ in options]
    assert np.mean(out.measured.relative) == pytest.approx(min(errors))
    assert max(errors) > 1.05 * min(errors)  # the choice matters


def test_oren_nayar_at_sigma_zero_is_lambert_exactly():
    out = export.export(bf.OrenNayar(RGB([0.2, 0.4, 0.6]), 0.0), "mitsuba")
    assert out.exact
    rgb = {"type": "rgb", "value": [0.2, 0.4, 0.6]}
    assert out.material == {"type": "diffuse", "reflectance": rgb}


def test_pbrt_conductor_line_and_value_at_normal_incidence():
    model = bf.Microfacet(
        None, 1.0, 0.3, RGB([0.2, 0.5, 1.2]), RGB([3.0, 2.5, 2.0]), fresnel="conductor",
        diffuse=False,
    )  # GGX, height-correlated G, conductor F: pbrt-v4's conductor
    out = export.export(model, "pbrt")
    assert out.exact, out.differences
    line = export.text(out).strip().splitlines()[-1]
    assert line.startswith('Material "conductor" "float roughness" 0.3 ')
    assert '"bool remaproughness" false' in line and '"rgb k" [ 3.0 2.5 2.0 ]' in line
    # pbrt's conductor at wi = wo = n: F0(n, k) D(1) G / 4 with D(1) = 1/(pi alpha^2), G = 1
    n, k = RGB([0.2, 0.5, 1.2]), RGB([3.0, 2.5, 2.0])
    f0 = ((n - 1) ** 2 + k**2) / ((n + 1) ** 2 + k**2)
    z = np.array([[0.0, 0.0, 1.0]])
    got = export.evaluate(out, z, z, 3)
    np.testing.assert_allclose(got[0], f0 / (4 * np.pi * 0.09), rtol=1e-12)


def test_pbrt_lambert_plus_lobe_is_a_mix():
    out = export.export(bf.GGX(RGB([0.2, 0.3, 0.4]), 0.5, 0.2, 1.5), "pbrt")
    assert out.exact
    lines = export.text(out).strip().splitlines()
    assert lines[-1].startswith('NamedMaterial "')
    mix = [x for x in lines if '"mix"' in x]
    assert len(mix) == 1 and '"float amount" 0.5' in mix[0]
    diffuse = [x for x in lines if '"diffuse"' in x][0]
    assert "[ 0.4 0.6 0.8 ]" in diffuse  # kd / (1 - amount)


def test_gltf_metal_is_exact_and_matches_the_spec_at_normal_incidence():
    f0 = RGB([0.95, 0.64, 0.54])
    model = bf.Microfacet(None, 1.0, 0.25, f0=f0, fresnel="schlick", diffuse=False)
    out = export.export(model, "gltf")
    assert out.exact, out.differences
    mat = out.material["materials"][0]
    pbr = mat["pbrMetallicRoughness"]
    assert pbr["metallicFactor"] == 1.0 and pbr["baseColorFactor"][:3] == list(f0)
    assert pbr["roughnessFactor"] == pytest.approx(0.5)  # alpha = roughness^2
    # Appendix B at wi = wo = n: F = F0, Vis = 1/4, D = 1/(pi alpha^2)
    z = np.array([[0.0, 0.0, 1.0]])
    np.testing.assert_allclose(export.evaluate(out, z, z, 3)[0], f0 / (4 * np.pi * 0.0625))
    json.loads(export.text(out))  # a JSON document


def test_gltf_dielectric_conversion_matches_at_normal_incidence():
    model = bf.Microfacet(
        RGB([0.3, 0.2, 0.1]), RGB([0.8, 0.7, 0.6]), 0.3, f0=RGB([0.04, 0.05, 0.06]),
        fresnel="schlick",
    )
    out = export.export(model, "gltf")
    assert not out.exact and "1 - F" in out.warning()
    ext = out.material["materials"][0]["extensions"]
    assert set(ext) == {"KHR_materials_ior", "KHR_materials_specular"}
    z = np.array([[0.0, 0.0, 1.0]])
    ref = _measure.model_f(model, z, z)
    # s c f0d = ks F0 and baseColor = kd / (1 - ks F0) make normal incidence agree exactly
    np.testing.assert_allclose(export.evaluate(out, z, z, 3), ref, rtol=1e-12)
    assert 1e-4 < np.max(out.measured.relative) < 0.2


# -- the command line ------------------------------------------------------------------------


def _fit_result(model) -> FitResult:
    c = model.n_channels() if callable(getattr(model, "n_channels", None)) else 3
    return FitResult(
        model=model,
        stderr={},
        rmse=np.zeros(c),
        metric="f",
        converged=True,
        message="successful",
        iterations=0,
        n_samples=0,
        seconds=0.0,
        max_theta=80.0,
    )


def _write_fit(tmp_path, model, name="fit.json") -> str:
    path = str(tmp_path / name)
    _fit_result(model).to_json(path)
    return path


def test_cli_writes_xml_and_json_that_mitsuba_loads(tmp_path, capsys):
    model = bf.GGXConductor(0.3, RGB([0.2, 0.5, 1.2]), RGB([3.0, 2.5, 2.0]))
    fit = _write_fit(tmp_path, model)
    xml, js = str(tmp_path / "m.xml"), str(tmp_path / "m.json")
    assert main(["export", fit, "--to", "mitsuba", "--out", xml]) == 0
    assert main(["export", fit, "--to", "mitsuba", "--out", js]) == 0
    err = capsys.readouterr().err
    assert "warning" not in err and "exact" in err
    wi, wo = _pairs(200, seed=3)
    ref = _f_cos(model, wi, wo)
    with open(xml) as fh:
        np.testing.assert_allclose(_mitsuba_eval(_load_xml(fh.read()), wi, wo), ref, rtol=1e-5)
    with open(js) as fh:
        bsdf = mi.load_dict(json.load(fh))
    np.testing.assert_allclose(_mitsuba_eval(bsdf, wi, wo), ref, rtol=1e-5)


def test_cli_warns_on_an_approximate_export_and_exact_refuses_it(tmp_path, capsys):
    fit = _write_fit(tmp_path, bf.GGX(0.2, 0.5, 0.2, 1.5))
    assert main(["export", fit, "--to", "pbrt"]) == 0  # exact: stdout, no warning
    cap = capsys.readouterr()
    assert 'NamedMaterial "' in cap.out and cap.err == ""
    assert main(["export", fit, "--to", "mitsuba"]) == 0
    cap = capsys.readouterr()
    assert cap.out.startswith("<!--") and "<bsdf" in cap.out
    assert cap.err.startswith("brdffit export: warning:") and "measured RMS" in cap.err
    assert main(["export", fit, "--to", "mitsuba", "--exact"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--exact" in err


@pytest.mark.parametrize(
    "args, match",
    [
        (["--to", "blender"], "--to must be one of mitsuba, pbrt, gltf, got 'blender'"),
        (["--to", "gltf", "--format", "json"], "--format applies to --to mitsuba only"),
    ],
)
def test_cli_bad_target_is_one_line(tmp_path, capsys, args, match):
    fit = _write_fit(tmp_path, bf.Lambert(0.5))
    assert main(["export", fit, *args]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("brdffit export: error:")
    assert match in err


def test_cli_no_equivalent_and_missing_file_are_one_line(tmp_path, capsys):
    fit = _write_fit(tmp_path, bf.OrenNayar(0.5, 0.3))
    out = str(tmp_path / "m.xml")
    assert main(["export", fit, "--to", "mitsuba", "--out", out]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fit in err and "Oren-Nayar" in err
    assert not os.path.exists(out)
    missing = str(tmp_path / "missing.json")
    assert main(["export", missing, "--to", "gltf"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "missing.json: no such file" in err


def test_cli_write_is_atomic(tmp_path, monkeypatch, capsys):
    fit = _write_fit(tmp_path, bf.Lambert(0.5))
    out = tmp_path / "m.gltf"
    out.write_text("old")

    def fail(fd):
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", fail)  # the write fails after the data went out
    assert main(["export", fit, "--to", "gltf", "--out", str(out)]) == 1
    assert "disk full" in capsys.readouterr().err
    assert out.read_text() == "old"  # the old file is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fit.json", "m.gltf"]  # no temp file
    monkeypatch.undo()
    assert main(["export", fit, "--to", "gltf", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] == [0.5] * 3 + [1.0]
