"""'brdffit render' and 'brdffit compare' end to end, in process."""

import json

import numpy as np
import pytest
from helpers import assert_allclose

import brdffit as bf
from brdffit.cli import main


def _fit_json(path, model, params, options=None):
    d = {
        "model": model,
        "params": params,
        "stderr": {k: 0.0 for k in params},
        "rmse": [0.0],
        "metric": "cosine",
        "converged": True,
        "message": "successful",
        "iterations": 1,
        "n_samples": 1,
        "seconds": 0.0,
        "brdffit_version": "test",
        "options": options or {},
    }
    path.write_text(json.dumps(d))
    return path


def test_render_exact_lambert_is_kd_n_dot_l(tmp_path, capsys):
    src = _fit_json(tmp_path / "fit.json", "lambert", {"kd": [1.0, 0.5, 0.25]})
    out, png = tmp_path / "s.exr", tmp_path / "s.png"
    rc = main(
        ["render", str(src), "--shading", "exact", "--size", "16", "--out", str(out),
         "--png", str(png), "--exposure", "-1"]
    )  # fmt: skip
    assert rc == 0
    assert str(out) in capsys.readouterr().out
    img = bf.read_exr(out)
    c = -1.1 + (np.arange(16) + 0.5) * 2.2 / 16
    x, y = np.meshgrid(c, -c)
    r2 = x * x + y * y
    n_dot_l = np.where(
        r2 <= 1, np.maximum((x + y + 2 * np.sqrt(np.maximum(1 - r2, 0))) / np.sqrt(6), 0), 0
    )
    want = n_dot_l[..., None] * [1.0, 0.5, 0.25]
    assert_allclose(img, want, rtol=1e-6, atol=1e-7)  # the EXR stores float32
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_compare_two_fits_writes_a_sheet(tmp_path, capsys):
    a = _fit_json(tmp_path / "a.json", "phong", {"kd": 0.3, "ks": 0.5, "shininess": 20.0})
    b = _fit_json(
        tmp_path / "b.json",
        "cook-torrance",
        {"kd": 0.3, "ks": 0.5, "m": 0.3, "eta": 1.5},
        {"distribution": "beckmann", "fresnel": "dielectric"},
    )
    sheet = tmp_path / "sheet.png"
    assert main(["compare", str(a), str(b), "--size", "16", "--out", str(sheet)]) == 0
    assert "relative error" in capsys.readouterr().out
    assert sheet.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    "argv, words",
    [
        (["render", "x.csv", "--out", "o.exr"], "cannot render"),
        (["render", "{fit}", "--size", "0", "--out", "o.exr"], "size"),
        (["render", "{fit}", "--light-dir", "0,0,0", "--out", "o.exr"], "zero"),
        (["render", "{fit}", "--light-dir", "1,2", "--out", "o.exr"], "three numbers"),
        (["compare", "{fit}", "x.csv", "--out", "o.png"], "fit .json"),
    ],
)
def test_cli_bad_input(tmp_path, capsys, argv, words):
    fit = _fit_json(tmp_path / "fit.json", "lambert", {"kd": 0.5})
    argv = [a.replace("{fit}", str(fit)) for a in argv]
    argv = [str(tmp_path / a) if a.startswith(("o.", "x.")) else a for a in argv]
    assert main(argv) == 1
    assert words in capsys.readouterr().err


def test_compare_merl_table_against_its_own_lambert_fit(tmp_path, capsys):
    # A MERL file tabulating a Lambertian, compared with that Lambertian's fit JSON:
    # the exact-mode renders agree, so the relative error is rounding only.
    kd = [0.6, 0.4, 0.2]
    merl = tmp_path / "lambert.binary"
    bf.write_merl(bf.MerlTable.from_model(bf.Lambert(kd)).table, merl)
    fit = _fit_json(tmp_path / "fit.json", "lambert", {"kd": kd})
    sheet = tmp_path / "sheet.png"
    assert main(["compare", str(merl), str(fit), "--size", "16", "--out", str(sheet)]) == 0
    out = capsys.readouterr().out
    rms = float(out.split("RMS ")[1].split(",")[0])
    assert rms < 1e-6  # float32 images of the same values
    assert sheet.read_bytes()[:4] == b"\x89PNG"
