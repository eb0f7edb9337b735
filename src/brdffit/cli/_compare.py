"""Draw a comparison sheet: measured | fitted | relative-error heat map, in one PNG.

MEASURED is a MERL .binary (rendered per pixel through brdffit.MerlTable) or
another fit JSON; FIT is a fit JSON. Both are rendered in the same scene (the
default scene of 'brdffit render', exact ray-cast sphere unless --shading says
otherwise). Scattered gonioreflectometer samples (.csv, .brdf, .npz) cannot be
rendered directly and are refused with a message.

It prints the relative error of the sheet and the perceptual difference from
brdffit.fidelity: dE00 is the CIEDE2000 colour difference per pixel (about 1 is
just noticeable; 0.8 and 1.8 are the 50:50 perceptibility and acceptability
thresholds), reported as the mean and the 95th percentile over the lit pixels,
with the exposure that both images got. The dE00 protocol is fixed so that its
numbers compare across fits: the exact ray-cast sphere at --size pixels, the key
light from normalize(1, 1, 2) plus a grazing light 80 degrees from the view axis
(both E = pi), lit pixels where n.l and n.v exceed 0.02, one exposure factor for
both images putting the measured image's 99th-percentile luminance at Y = 0.8 (no
clipping), linear sRGB -> CIELAB (D65). --shading, --mesh and --light-dir change
the sheet only.

Example:
  brdffit compare gold-metallic-paint.binary fit.json --out sheet.png
"""

from __future__ import annotations

HELP = "render a measurement and a fit side by side (PNG); print relative error and CIEDE2000"


def add_arguments(parser) -> None:
    from ._render import add_scene_arguments

    parser.add_argument("measured", help="MERL .binary or a fit JSON")
    parser.add_argument("fit", help="fit JSON (from 'brdffit fit')")
    add_scene_arguments(parser, default_shading="exact")
    parser.add_argument("--out", required=True, help="output PNG")
    parser.add_argument(
        "--max-error",
        type=float,
        default=None,
        help="top of the error colour scale (default: 99th percentile)",
    )


def run(args) -> int:
    import os

    import brdffit as bf

    from ._render import load_source, render_args

    if not os.fspath(args.fit).lower().endswith(".json"):
        raise ValueError(f"{args.fit}: FIT must be a fit .json (from 'brdffit fit').")
    measured_brdf, fit_brdf = load_source(args.measured), load_source(args.fit)
    measured = render_args(measured_brdf, args)
    fitted = render_args(fit_brdf, args)
    if measured.shape[-1] != fitted.shape[-1]:
        if measured.shape[-1] == 1:
            measured = measured.repeat(fitted.shape[-1], axis=-1)
        elif fitted.shape[-1] == 1:
            fitted = fitted.repeat(measured.shape[-1], axis=-1)
    stats = bf.comparison_sheet(  # by keyword: the same call whichever argument order
        path=args.out,
        measured=measured,
        fitted=fitted,
        exposure=args.exposure,
        titles=(
            f"measured: {os.path.basename(args.measured)}",
            f"fit: {os.path.basename(args.fit)}",
        ),
        max_error=args.max_error,
    )
    print(
        f"wrote {stats['path']} (relative error over lit pixels: RMS {stats['rel_rms']:.4g}, "
        f"max {stats['rel_max']:.4g})"
    )
    try:
        fid = bf.fidelity(measured_brdf, fit_brdf, size=args.size)
    except ValueError as err:  # a black measurement has no exposure: say so, keep the sheet
        print(f"dE00 not computed: {err}")
        return 0
    print(
        f"dE00 (CIEDE2000) over {fid.n_lit} lit pixels: mean {fid.delta_e_mean:.3g}, "
        f"p95 {fid.delta_e_p95:.3g} (exposure x{fid.exposure:.4g}; 1 = just noticeable)"
    )
    return 0
