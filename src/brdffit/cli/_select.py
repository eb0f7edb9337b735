"""Choose the cheapest model that a scene cannot tell from the measurement.

Every candidate is fitted to TABLE, cross-validated (K folds by measurement geometry),
scored by AIC and BIC, timed (ns per sample, float32, compiled) and rendered in the
scene beside the reference image; the difference is CIEDE2000 (dE00) per lit pixel.
The choice is the cheapest converged candidate whose 95th-percentile dE00 is at or
below --threshold (1.0: about one just-noticeable difference; costs within 25 % count
as a tie, won by the fewer fitted numbers); if none is, the best one, and the output
says so. The reference image is the table itself for a MERL
.binary, else the fit of the richest candidate.

Candidates are model names (see 'brdffit fit --help'), with options after colons:
cook-torrance:fresnel=schlick, cook-torrance:per_channel=eta. The default ladder is
lambert, oren-nayar, blinn-phong, cook-torrance with Schlick F, with the full F, with
a per-channel eta, ggx, ggx-conductor, abc and lambert+ggx+ggx.

The scene is a JSON file (camera, image size, exposure, directional and point
lights, an equirectangular EXR environment turned into directional lights, a sphere or
an OBJ object; see brdffit.render.scene_from_dict); the default is the renderer's
default sphere scene (one light from normalize(1, 1, 2)).

Examples:
  brdffit select cayman.brdf --out selection.json --plot selection.png
  brdffit select gold.binary --candidates lambert,ggx,ggx-conductor --scene studio.json
"""

from __future__ import annotations

HELP = "choose the cheapest model a scene cannot tell apart (fits, held-out error, cost, dE00)"


def add_arguments(parser) -> None:
    parser.add_argument("table", help="measured table: .binary (MERL), .csv, .brdf, .npz, .bsdf")
    parser.add_argument(
        "--candidates",
        default=None,
        help="comma-separated models, options after colons (default: the ladder above)",
    )
    parser.add_argument("--scene", default=None, help="scene JSON (default: the default scene)")
    parser.add_argument(
        "--threshold", type=float, default=1.0, help="largest dE00 p95 to accept (default 1.0)"
    )
    parser.add_argument("--folds", type=int, default=5, help="cross-validation folds (default 5)")
    parser.add_argument(
        "--samples",
        type=int,
        default=20_000,
        help="fit at most this many samples, drawn at random (default 20000)",
    )
    parser.add_argument("--size", type=int, default=None, help="image side (default: scene's)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the draw and the folds")
    parser.add_argument("--float32", action="store_true", help="fit in float32 (faster)")
    parser.add_argument("--out", default=None, help="write the selection JSON here")
    parser.add_argument("--plot", default=None, help="write the Pareto-front PNG here")
    parser.add_argument("--sheet", default=None, help="write the render/dE00 sheet PNG here")
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def run(args) -> int:
    import os
    import sys

    import jax

    if not args.float32:
        jax.config.update("jax_enable_x64", True)
    import brdffit as bf

    for name, path in (("--out", args.out), ("--plot", args.plot), ("--sheet", args.sheet)):
        want = ".json" if name == "--out" else ".png"
        if path is not None and not path.lower().endswith(want):
            raise ValueError(f"{name} {path}: must end in {want}.")
    if not args.threshold > 0:
        raise ValueError(f"--threshold must be > 0, got {args.threshold}.")
    if args.samples < 1:
        raise ValueError(f"--samples must be >= 1, got {args.samples}.")
    if args.candidates is not None:
        from brdffit.select import parse_candidates

        candidates = parse_candidates(args.candidates)  # bad names fail before any loading
    else:
        candidates = None
    scene = bf.read_scene(args.scene) if args.scene else None
    if not os.path.isfile(args.table):
        raise FileNotFoundError(f"{args.table}: no such file.")
    if args.table.lower().endswith(".binary"):
        samples = bf.load(args.table, table=True)  # the table is also the reference image
    else:
        samples = bf.load(args.table)

    def say(msg: str) -> None:
        if not args.quiet:
            print(f"brdffit select: {msg}", file=sys.stderr, flush=True)

    sel = bf.select(
        samples,
        candidates,
        scene=scene,
        threshold=args.threshold,
        folds=args.folds,
        dtype="float32" if args.float32 else None,
        n_samples=args.samples,
        size=args.size,
        seed=args.seed,
        progress=say,
    )
    print(sel.table())
    for c in sel.candidates:
        if not c.converged:
            print(f"brdffit select: {c.label} did not converge: {c.fit.message}", file=sys.stderr)
        elif c.folds_converged < sel.folds:
            print(
                f"brdffit select: {c.label}: {sel.folds - c.folds_converged} of {sel.folds} "
                "cross-validation folds did not converge (its held-out RMSE is doubtful)",
                file=sys.stderr,
            )
    if args.out:
        sel.to_json(args.out)
        print(f"wrote {args.out}")
    if args.plot:
        sel.plot(args.plot)
        print(f"wrote {args.plot}")
    if args.sheet:
        sel.sheet(args.sheet)
        print(f"wrote {args.sheet}")
    return 0
