"""The figures of the README and the docs, drawn by brdffit.plot from real fits.

Run: ``make figures`` (or ``.venv/bin/python benchmarks/figures.py [--out-dir DIR]``);
writes into ``docs/images/``:

- ``slice_cayman.png``: Cornell's Cayman paint (``tests/data/cayman.brdf``, a real
  gonioreflectometer measurement) with its Cook-Torrance fit, in-plane slices at the
  measured elevations 30° and 60°: measured points and the fitted curves;
- ``halfdiff_blue_acrylic.png``: the θh × θd comparison, measured | fit | log ratio, of a
  MERL-format table written by ``data_synth`` (Ngan et al.'s blue-acrylic with 2 %
  noise on every cell of the MERL grid) against a Cook-Torrance fit to 20,000 of its
  cells;
- ``report_blue_acrylic.png``: ``brdffit report``'s page of that fit.

Every figure comes from the code as it is: nothing is drawn by hand. The fits run in
float64 with the fitter's defaults (lightness metric, ``theta <= 80°``), four starts.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
OUT_DIR = os.path.join(ROOT, "docs", "images")
#: Resolution of the written PNGs (the figures' own sizes are in inches): small files.
DPI = {"slice": 90, "halfdiff": 90, "report": 64}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", default=OUT_DIR, help="folder of the PNGs (docs/images)")
    args = parser.parse_args(argv)
    os.makedirs(args.out_dir, exist_ok=True)

    import jax

    jax.config.update("jax_enable_x64", True)  # fits in float64

    import brdffit as bf
    import data_synth
    from brdffit import plot

    def write(fig, name, kind):
        """The figure at its resolution, reduced to a 256-colour palette (small files)."""
        from PIL import Image

        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=DPI[kind])
        img = Image.open(buf).convert("RGB").quantize(256, method=Image.Quantize.MEDIANCUT)
        path = os.path.join(args.out_dir, name)
        tmp = path + ".tmp"
        img.save(tmp, format="png", optimize=True)
        os.replace(tmp, path)  # whole or not at all
        print(f"wrote {os.path.relpath(path, ROOT)} ({os.path.getsize(path) // 1024} KiB)")

    # 1. a real measurement and its fit: slices with the measured points
    cayman = bf.load(os.path.join(ROOT, "tests", "data", "cayman.brdf"))
    fit = bf.fit(cayman, "cook-torrance", multistart=4)
    fig = plot.slice(
        fit,
        cayman,
        theta_i=(30, 60),
        log=True,
        labels=["Cook-Torrance fit", "measured (Cornell)"],
        title="Cayman paint: measured samples and the fitted Cook-Torrance model",
    )
    write(fig, "slice_cayman.png", "slice")

    # 2. a MERL-format table from data_synth, fitted: the θh × θd comparison and the report
    truth = bf.ngan2005()["blue-acrylic"]
    measured = data_synth.synthesize(truth, data_synth.merl_grid(), noise=0.02, seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "blue-acrylic.binary")
        data_synth.save(measured, path)
        table = bf.load(path, table=True)
        samples = bf.load(path, n=20000)
    fit_merl = bf.fit(samples, "cook-torrance", multistart=4)
    fig = plot.halfdiff(
        table,
        fit_merl,
        labels=["measured (MERL table)", "Cook-Torrance fit"],
        title="blue-acrylic (synthetic MERL table): measured | fit | log ratio",
    )
    write(fig, "halfdiff_blue_acrylic.png", "halfdiff")
    fig = plot.report(fit_merl, samples, table=table, size=128, title="blue-acrylic: fit report")
    write(fig, "report_blue_acrylic.png", "report")
    return 0


if __name__ == "__main__":
    sys.exit(main())
