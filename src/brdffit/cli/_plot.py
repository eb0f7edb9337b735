"""Draw one view of BRDFs: models, fits, measured tables and samples in one figure.

KIND is one of slice, polar, lobe3d, halfdiff, albedo, residuals. Each SOURCE is a
fit JSON (from 'brdffit fit'), a measured file read with brdffit.load (MERL .binary and
RGL .bsdf as tables, drawn as curves; .csv, .brdf and .npz as samples, drawn as
points). 'residuals' takes a fit and the data it was fitted to (MERL and RGL files are
then read as samples: --samples of them).

  slice      in-plane slice f(theta_o) at each --theta-i (log axis with --log)
  polar      the same slice as a polar lobe f cos(theta_o)
  lobe3d     the 3-D lobe f cos(theta_o) for the first --theta-i
  halfdiff   the (theta_h, theta_d) map at phi_d = 90 deg, log scale; with two
             sources: measured | fit | log ratio
  albedo     directional albedo against theta_i, with the energy bound at 1
  residuals  FIT DATA: the fit's residuals over (theta_i, theta_o) and a histogram

Examples:
  brdffit plot slice fit.json gold.binary --theta-i 30,60 --log --out slice.png
  brdffit plot residuals fit.json cayman.brdf --out residuals.pdf
"""

from __future__ import annotations

import os
import sys

HELP = "plot slices, lobes, θh×θd maps, albedo or residuals of fits and data"

KINDS = ("slice", "polar", "lobe3d", "halfdiff", "albedo", "residuals")
#: Samples read from a MERL or RGL file where samples are needed.
DEFAULT_SAMPLES = 20000
FIGURE_EXTENSIONS = (".png", ".svg", ".pdf")


def add_arguments(parser) -> None:
    parser.add_argument("kind", metavar="KIND", help=", ".join(KINDS))
    parser.add_argument("sources", metavar="SOURCE", nargs="+", help="fit JSON or data file")
    add_view_arguments(parser)
    parser.add_argument("--out", required=True, help="output figure (.png, .svg or .pdf)")


def add_view_arguments(parser) -> None:
    """Options shared by 'plot' and 'report'."""
    parser.add_argument(
        "--theta-i",
        default=None,
        help="light elevations in degrees, comma-separated, each in [0, 90) (default 30,60)",
    )
    parser.add_argument(
        "--channel", default="all", help="r, g, b (a channel name) or all (default all)"
    )
    parser.add_argument("--log", action="store_true", help="log value axis (slice, polar)")
    parser.add_argument(
        "--samples",
        type=int,
        default=DEFAULT_SAMPLES,
        help=f"samples read from a MERL or RGL file where samples are needed "
        f"(default {DEFAULT_SAMPLES})",
    )


def parse_theta_i(text: str | None):
    """``"30,60"`` -> ``(30.0, 60.0)``, each checked in ``[0, 90)``; ``None`` stays ``None``."""
    if text is None:
        return None
    try:
        values = tuple(float(p) for p in text.split(","))
    except ValueError:
        raise ValueError(f"--theta-i must be numbers separated by commas, got {text!r}.") from None
    for v in values:
        if not 0.0 <= v < 90.0:
            raise ValueError(f"--theta-i must lie in [0, 90) degrees, got {v:g}.")
    return values


def check_out(path: str) -> None:
    """The output's extension is a figure format and its folder exists, before any work."""
    if os.path.splitext(path)[1].lower() not in FIGURE_EXTENSIONS:
        raise ValueError(f"--out {path}: the extension must be one of .png, .svg, .pdf.")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ValueError(f"--out {path}: the folder {folder} does not exist.")


def load_source(path: str, *, samples: bool, n: int = DEFAULT_SAMPLES):
    """A fit JSON's FitResult, or a data file: a table (MERL, RGL) or Samples.

    ``samples=True`` reads MERL and RGL files as ``n`` samples instead of a table.
    """
    import brdffit as bf

    if not os.path.exists(path):
        raise OSError(f"{path}: no such file")
    ext = os.path.splitext(path)[1].lower()
    if ext == ".json":
        return bf.FitResult.from_json(path)
    if ext in (".binary", ".bsdf"):
        return bf.load(path, n=n) if samples else bf.load(path, table=True)
    return bf.load(path)


def run(args) -> int:
    kind = args.kind
    if kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}; expected one of {', '.join(KINDS)}.")
    check_out(args.out)
    theta_i = parse_theta_i(args.theta_i)
    channel = None if args.channel == "all" else args.channel
    if kind == "residuals" and len(args.sources) != 2:
        raise ValueError("residuals takes two sources: a fit JSON and the data it was fitted to.")
    if kind == "lobe3d" and theta_i is not None and len(theta_i) != 1:
        raise ValueError("lobe3d draws one light direction: give one --theta-i.")
    if kind == "albedo" and theta_i is not None:
        raise ValueError("albedo spans every theta_i; --theta-i does not apply.")
    if args.samples < 1:
        raise ValueError(f"--samples must be >= 1, got {args.samples}.")
    for path in args.sources:  # every file before any is read
        if not os.path.exists(path):
            raise OSError(f"{path}: no such file")

    from brdffit import plot

    sources = [
        load_source(p, samples=kind == "residuals" and k == 1, n=args.samples)
        for k, p in enumerate(args.sources)
    ]
    views = {
        "slice": lambda: plot.slice(
            *sources, theta_i=theta_i or plot.DEFAULT_THETA_I, channel=channel, log=args.log
        ),
        "polar": lambda: plot.polar(
            *sources, theta_i=theta_i or plot.DEFAULT_THETA_I, channel=channel, log=args.log
        ),
        "lobe3d": lambda: plot.lobe3d(*sources, theta_i=(theta_i or (30.0,))[0], channel=channel),
        "halfdiff": lambda: plot.halfdiff(*sources, channel=channel),
        "albedo": lambda: plot.albedo(*sources, channel=channel),
        "residuals": lambda: plot.residuals(*sources, channel=channel),
    }
    fig = views[kind]()
    plot.save(fig, args.out)
    print(f"wrote {args.out} ({kind} of {len(sources)} source(s))")
    sys.stdout.flush()
    return 0
