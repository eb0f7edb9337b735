"""Write a fitted material for a renderer: Mitsuba 3, pbrt-v4 or glTF 2.0.

FIT.json is a fit written by 'brdffit fit'. --to picks the renderer:

  mitsuba  a Mitsuba 3 BSDF: diffuse, roughconductor, or a blendbsdf of them; an XML
           <bsdf> element (--out *.xml, the default) or a mitsuba.load_dict JSON (*.json)
  pbrt     pbrt-v4 Material lines: diffuse, conductor, or a mix of them; "float roughness"
           is the GGX alpha, written with "bool remaproughness" false
  gltf     a glTF 2.0 document with one material: pbrMetallicRoughness, with
           KHR_materials_ior and KHR_materials_specular where the fit needs them

A material whose renderer evaluates the fitted model's own formula is written silently.
Otherwise the closest equivalent is written with a warning on stderr that names each
difference and gives the measured RMS difference of f cos(theta_i) cos(theta_o) over the
hemisphere (65,536 cosine-distributed direction pairs); --exact refuses it instead. A
model with no equivalent is refused with the reason.

Without --out the material goes to standard output.

Examples:
  brdffit export gold.json --to mitsuba --out gold.xml
  brdffit export plastic.json --to gltf --out plastic.gltf
"""

from __future__ import annotations

import os
import sys

HELP = "write a fit as a Mitsuba 3, pbrt-v4 or glTF 2.0 material (exact, or with its error)"

#: --to values (brdffit.export.TARGETS, listed here so that --help needs no import).
TARGETS = ("mitsuba", "pbrt", "gltf")


def add_arguments(parser) -> None:
    parser.add_argument("fit", metavar="FIT.json", help="fit JSON (from 'brdffit fit')")
    parser.add_argument("--to", required=True, metavar="TARGET", help=" | ".join(TARGETS))
    parser.add_argument(
        "--out",
        default=None,
        help="output file (default: standard output); for mitsuba, .xml or .json picks the form",
    )
    parser.add_argument(
        "--format",
        default=None,
        choices=("xml", "json"),
        help="mitsuba only: xml (default unless --out ends in .json) or json",
    )
    parser.add_argument(
        "--exact",
        action="store_true",
        help="refuse a material that is not exactly the fitted model",
    )


def _format(args) -> str | None:
    if args.to != "mitsuba":
        if args.format is not None:
            raise ValueError(f"--format applies to --to mitsuba only, not {args.to!r}.")
        return None
    if args.format is not None:
        return args.format
    if args.out is not None and args.out.lower().endswith(".json"):
        return "json"
    return "xml"


def run(args) -> int:
    if args.to not in TARGETS:
        raise ValueError(f"--to must be one of {', '.join(TARGETS)}, got {args.to!r}.")
    if not args.fit.lower().endswith(".json"):
        raise ValueError(f"{args.fit}: expected a fit JSON written by 'brdffit fit'.")
    if not os.path.exists(args.fit):
        raise OSError(f"{args.fit}: no such file")
    fmt = _format(args)

    from brdffit import export
    from brdffit._atomic import atomic_open
    from brdffit.fit import FitResult

    fit = FitResult.from_json(args.fit)
    try:
        out = export.export(fit.model, args.to)
    except ValueError as err:
        raise ValueError(f"{args.fit}: {err}") from None
    if args.exact and not out.exact:
        raise ValueError(f"{args.fit}: --exact: {out.warning()}")
    text = export.text(out, fmt=fmt, title=f"brdffit export of {os.path.basename(args.fit)}")
    if args.out is None:
        sys.stdout.write(text)
    else:
        with atomic_open(args.out, "w") as fh:
            fh.write(text)
    if not out.exact:
        print(f"brdffit export: warning: {out.warning()}", file=sys.stderr)
    if args.out is not None:
        status = "exact" if out.exact else "closest equivalent"
        print(f"wrote {args.out} ({args.to}, {status})", file=sys.stderr)
    return 0
