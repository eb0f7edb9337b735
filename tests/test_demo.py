"""brdffit demo, the main job: every file it names, the truth recovered, no thread left."""

import json
import threading

import numpy as np

import brdffit as bf
from brdffit.cli import main

FILES = ("scan.csv", "fit.json", "truth.exr", "truth.png", "fit.exr", "fit.png", "compare.png")


def test_the_demo_recovers_gold_and_writes_every_file(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out-dir", str(out), "--size", "32"]) == 0
    printed = capsys.readouterr().out
    for name in FILES:
        assert (out / name).stat().st_size > 0 and str(out / name) in printed
    for name in ("truth.png", "fit.png", "compare.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [t.name for t in threading.enumerate() if t.name.startswith("brdffit-demo")]

    # the fit recovers the truth the demo synthesised (its defaults: kd 0.02, alpha 0.15,
    # gold's per-channel (n, k)) within a few standard errors plus 1 % noise's bias
    fit = json.loads((out / "fit.json").read_text())
    gold = bf.material("gold")
    truth = {"kd": np.full(3, 0.02), "alpha": 0.15, "eta": gold.n, "k": gold.k}
    for name, want in truth.items():
        got, se = (np.asarray(fit[key][name], float) for key in ("params", "stderr"))
        assert np.all(np.abs(got - want) <= 5 * se + 0.01 * np.abs(want) + 1e-3), name
    assert fit["converged"] and np.all(np.asarray(fit["params"]["ks"]) == 1.0)  # held

    # both images: a lit sphere on a black ground, the fit's within 1 % RMS of the truth's
    truth_img, fit_img = bf.read_exr(out / "truth.exr"), bf.read_exr(out / "fit.exr")
    assert truth_img.shape == fit_img.shape == (32, 32, 3)
    assert np.all(np.isfinite(truth_img)) and np.all(truth_img >= 0)
    assert np.all(truth_img[0, 0] == 0) and np.all(truth_img[16, 16] > 0)
    rel = np.sqrt(np.mean((fit_img - truth_img) ** 2) / np.mean(truth_img**2))
    assert rel < 0.01
