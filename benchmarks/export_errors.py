"""How far each renderer export is from the model: ``brdffit.export`` on representative models.

For each model and target (Mitsuba 3, pbrt-v4, glTF 2.0) this records whether the export is
exact, the closest equivalent (with the measured relative RMS difference of
``f cos theta_i cos theta_o`` over 65,536 cosine-distributed pairs, per channel, against the
numpy transcription of the renderer's definition), or refused (with the reason). For Mitsuba
the same measure is repeated with Mitsuba 3 itself (`scalar_rgb`) evaluating the exported BSDF.

Run: ``.venv/bin/python benchmarks/export_errors.py`` (writes
``benchmarks/results/export_errors.md``).
"""

from __future__ import annotations

import os
import pathlib
import platform
import sys

import numpy as np

import brdffit as bf
from brdffit import export
from brdffit.export import _measure

RESULTS = pathlib.Path(__file__).resolve().parent / "results" / "export_errors.md"
RGB = np.array
GOLD_N, GOLD_K = RGB([0.18, 0.42, 1.37]), RGB([3.42, 2.35, 1.77])
KD = RGB([0.3, 0.2, 0.1])


def models():
    sep = {"shadowing": "smith-separable"}
    return [
        ("lambert", bf.Lambert(RGB([0.2, 0.5, 0.7]))),
        ("oren-nayar sigma=0.3", bf.OrenNayar(RGB([0.2, 0.5, 0.7]), 0.3)),
        ("ggx-conductor gold alpha=0.2", bf.GGXConductor(0.2, GOLD_N, GOLD_K)),
        ("the demo's gold: kd=0.02 + ggx separable conductor ks=1 alpha=0.2",
         bf.Microfacet(0.02, 1.0, 0.2, GOLD_N, GOLD_K, fresnel="conductor", **sep)),
        ("microfacet ggx height-correlated conductor gold alpha=0.2",
         bf.Microfacet(None, 1.0, 0.2, GOLD_N, GOLD_K, fresnel="conductor", diffuse=False)),
        ("microfacet ggx height-correlated schlick F0 gold, ks=1",
         bf.Microfacet(None, 1.0, 0.2, f0=RGB([0.95, 0.64, 0.54]), fresnel="schlick",
                       diffuse=False)),
        ("ggx kd=(0.3,0.2,0.1) ks=0.5 alpha=0.1 eta=1.5", bf.GGX(KD, 0.5, 0.1, 1.5)),
        ("ggx kd=(0.3,0.2,0.1) ks=0.5 alpha=0.4 eta=1.5", bf.GGX(KD, 0.5, 0.4, 1.5)),
        ("microfacet ggx separable dielectric kd=(0.3,0.2,0.1) ks=0.5 alpha=0.1",
         bf.Microfacet(RGB([0.3, 0.2, 0.1]), 0.5, 0.1, 1.5, **sep)),
        ("microfacet ggx schlick kd=(0.3,0.2,0.1) ks=0.5 F0=0.04 alpha=0.2",
         bf.Microfacet(RGB([0.3, 0.2, 0.1]), 0.5, 0.2, f0=0.04, fresnel="schlick")),
        ("cook-torrance kd=(0.1,0.2,0.3) ks=0.5 m=0.1 eta=1.5",
         bf.CookTorrance(RGB([0.1, 0.2, 0.3]), 0.5, 0.1, 1.5)),
        ("cook-torrance kd=(0.1,0.2,0.3) ks=0.5 m=0.3 eta=1.5",
         bf.CookTorrance(RGB([0.1, 0.2, 0.3]), 0.5, 0.3, 1.5)),
        ("lambert + ggx(0.05) + ggx(0.3) (separable, ks 0.3, 0.2)",
         bf.Lambert(RGB([0.2, 0.3, 0.4]))
         + bf.Microfacet(None, 0.3, 0.05, 1.5, diffuse=False, **sep)
         + bf.Microfacet(None, 0.2, 0.3, 1.5, diffuse=False, **sep)),
        ("phong n=20", bf.Phong(0.3, 0.5, 20.0)),
    ]


def mitsuba_measure(model, material):
    """The export's measure with Mitsuba 3 (`scalar_rgb`) evaluating the material."""
    import mitsuba as mi

    wi, wo = _measure.pairs()
    bsdf = mi.load_dict(material)
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    got = np.empty((wi.shape[0], 3))
    for j in range(wi.shape[0]):
        si.wi = mi.Vector3f(*wo[j])  # Mitsuba's wi is brdffit's wo
        got[j] = bsdf.eval(ctx, si, mi.Vector3f(*wi[j]))  # f cos theta_i
    cosines = (wi[:, 2] * wo[:, 2])[:, None]
    f_model = _measure.model_f(model, wi, wo) * cosines
    return _measure.difference(f_model, got * wo[:, 2:3])


def main() -> int:
    try:
        import mitsuba as mi

        mi.set_variant("scalar_rgb")
        have_mi = True
    except ImportError:
        have_mi = False
    rows = []
    for label, model in models():
        for to in export.TARGETS:
            try:
                out = export.export(model, to)
            except ValueError as err:
                rows.append((label, to, "refused", str(err).split(": ", 1)[-1], "", ""))
                continue
            rel = ", ".join(f"{100 * x:.3g}" for x in out.measured.relative)
            by_mi = ""
            if to == "mitsuba" and have_mi:
                by_mi = ", ".join(
                    f"{100 * x:.3g}" for x in mitsuba_measure(model, out.material).relative
                )
            status = "exact" if out.exact else "closest"
            rows.append((label, to, status, "; ".join(out.differences), rel, by_mi))
            print(f"{label} -> {to}: {status} {rel}", file=sys.stderr)
    lines = [
        "# Export errors",
        "",
        "`benchmarks/export_errors.py` (run: `.venv/bin/python benchmarks/export_errors.py`).",
        "`brdffit.export.export(model, to)` on representative models. `difference [%]`: the",
        "relative RMS difference of `f cos theta_i cos theta_o` (per channel, % of the model's",
        "RMS) over 65,536 cosine-distributed direction pairs, against the numpy transcription of",
        "the renderer's definition; `by Mitsuba [%]`: the same measure with Mitsuba 3",
        "(`scalar_rgb`) evaluating the exported BSDF. Exact exports measure below 1e-11 %",
        "(float64 rounding) and, by Mitsuba, below 1e-3 % (its float32 rounding).",
        "",
        f"- machine: `os.cpu_count()` = {os.cpu_count()}, {platform.machine()}, "
        f"{platform.python_implementation()} {platform.python_version()}",
        "",
        "| model | to | result | what differs / why refused | difference [%] | by Mitsuba [%] |",
        "|---|---|---|---|---:|---:|",
    ]
    for label, to, status, what, rel, by_mi in rows:
        lines.append(f"| {label} | {to} | {status} | {what} | {rel} | {by_mi} |")
    lines.append("")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    tmp = RESULTS.with_suffix(".md.tmp")
    tmp.write_text("\n".join(lines))
    os.replace(tmp, RESULTS)
    print(f"wrote {RESULTS}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
