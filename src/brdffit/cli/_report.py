"""One page of a fit against its data: parameters ± stderr, slices, θh×θd, residuals, spheres.

FIT.json is a fit written by 'brdffit fit'. --data is the table it was fitted to (any
format brdffit.load reads): the measured points on the slices and the map, and the
residuals. A MERL .binary or RGL .bsdf file is also read as a table, which gives the
reference curves, the full measured map and the measured sphere, rendered next to the
fitted one with their CIEDE2000 difference (brdffit.fidelity).

Example:
  brdffit report gold.json --data gold.binary --out gold-report.png
"""

from __future__ import annotations

import os
import sys

from ._plot import DEFAULT_SAMPLES, check_out, load_source, parse_theta_i

HELP = "one page of a fit: parameters, slices, θh×θd, residuals and rendered spheres"


def add_arguments(parser) -> None:
    parser.add_argument("fit", metavar="FIT.json", help="fit JSON (from 'brdffit fit')")
    parser.add_argument("--data", default=None, help="the measured table the fit was made from")
    parser.add_argument(
        "--theta-i",
        default=None,
        help="slice light elevations, degrees, comma-separated (default: the data's nearest 30,60)",
    )
    parser.add_argument(
        "--samples",
        type=int,
        default=DEFAULT_SAMPLES,
        help=f"samples read from a MERL or RGL file (default {DEFAULT_SAMPLES})",
    )
    parser.add_argument("--size", type=int, default=128, help="sphere side in pixels (default 128)")
    parser.add_argument("--out", required=True, help="output page (.png, .svg or .pdf)")


def run(args) -> int:
    check_out(args.out)
    theta_i = parse_theta_i(args.theta_i)
    if not args.fit.lower().endswith(".json"):
        raise ValueError(f"{args.fit}: expected a fit JSON written by 'brdffit fit'.")
    if args.size < 8:
        raise ValueError(f"--size must be at least 8 pixels, got {args.size}.")
    if args.samples < 1:
        raise ValueError(f"--samples must be >= 1, got {args.samples}.")
    for path in (args.fit, args.data):
        if path is not None and not os.path.exists(path):
            raise OSError(f"{path}: no such file")

    from brdffit import plot

    fit = load_source(args.fit, samples=False)
    samples = table = None
    if args.data is not None:
        samples = load_source(args.data, samples=True, n=args.samples)
        if os.path.splitext(args.data)[1].lower() in (".binary", ".bsdf"):
            table = load_source(args.data, samples=False)
    fig = plot.report(fit, samples, table=table, theta_i=theta_i, size=args.size)
    plot.save(fig, args.out)
    print(f"wrote {args.out} (report of {args.fit})")
    sys.stdout.flush()
    return 0
