"""Draw a comparison sheet: measured | fitted | relative-error heat map, in one PNG.

MEASURED is a MERL .binary (rendered per pixel through brdffit.MerlTable) or
another fit JSON; FIT is a fit JSON. Both are rendered in the same scene (the
default scene of 'brdffit render', exact ray-cast sphere unless --shading says
otherwise). Scattered gonioreflectometer samples (.csv, .brdf, .npz) cannot be
rendered directly and are refused with a message.

Example:
  brdffit compare gold-metallic-paint.binary fit.json --out sheet.png
"""

from __future__ import annotations

HELP = "render a measurement and a fit side by side with a relative-error map (PNG)"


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
    measured = render_args(load_source(args.measured), args)
    fitted = render_args(load_source(args.fit), args)
    if measured.shape[-1] != fitted.shape[-1]:
        if measured.shape[-1] == 1:
            measured = measured.repeat(fitted.shape[-1], axis=-1)
        elif fitted.shape[-1] == 1:
            fitted = fitted.repeat(measured.shape[-1], axis=-1)
    stats = bf.comparison_sheet(
        args.out,
        measured,
        fitted,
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
    return 0
