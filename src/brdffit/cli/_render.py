"""Render a fitted (or measured) BRDF on a sphere in the default scene.

SOURCE is a fit JSON written by 'brdffit fit' (FitResult.to_json) or a MERL
.binary table (rendered per pixel through brdffit.MerlTable). The default scene:
a unit sphere at the origin seen by an orthographic camera looking down -z
(wo = (0, 0, 1)), the image covering x, y in [-1.1, 1.1], one directional light
from normalize(1, 1, 2) with irradiance pi, background 0. The EXR holds linear
float32 radiance in channels R, G, B; the optional PNG is sRGB-encoded after
scaling by 2**EV.

Example:
  brdffit render fit.json --shading phong --size 512 --out sphere.exr --png sphere.png
"""

from __future__ import annotations

import os
import sys

HELP = "render a fit JSON or a MERL table on a sphere (EXR, optional PNG)"

SHADINGS = ("flat", "gouraud", "phong", "exact")

#: brdffit.render's quality presets (brdffit._quality.QUALITIES, spelled out so that --help
#: does not import JAX; tested equal).
QUALITIES = ("draft", "default", "exact")


def _light_dir(text: str):
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) != 3:
        raise ValueError(f"--light-dir must be three numbers x,y,z, got {text!r}.")
    if all(p == 0 for p in parts):
        raise ValueError("--light-dir must not be the zero vector.")
    return tuple(parts)


def add_scene_arguments(parser, *, default_shading: str) -> None:
    """Options shared by 'render' and 'compare'."""
    parser.add_argument(
        "--shading",
        choices=SHADINGS,
        default=default_shading,
        help=f"shading mode (default {default_shading})",
    )
    parser.add_argument(
        "--mesh",
        default="uv-sphere",
        help="uv-sphere, icosphere or PATH.obj (default uv-sphere; ignored by --shading exact)",
    )
    parser.add_argument(
        "--tessellation",
        type=int,
        default=None,
        help="UV-sphere rings (default 32) or icosphere subdivisions (default 3)",
    )
    parser.add_argument("--size", type=int, default=256, help="image side in pixels (default 256)")
    parser.add_argument(
        "--light-dir",
        default="1,1,2",
        help="direction toward the light, x,y,z in world space (default 1,1,2)",
    )
    parser.add_argument(
        "--exposure", type=float, default=0.0, help="PNG exposure in EV, x 2**EV (default 0)"
    )


def add_arguments(parser) -> None:
    parser.add_argument("source", help="fit JSON (from 'brdffit fit') or MERL .binary")
    add_scene_arguments(parser, default_shading="phong")
    parser.set_defaults(shading=None)  # unset: the --quality preset's (phong by default)
    parser.add_argument(
        "--quality", default=None, metavar="Q",
        help="preset of --shading and --tessellation: draft (phong, 8 rings), default "
        "(phong, 32 rings) or exact (the ray-cast sphere; phong on an OBJ); an option "
        "given explicitly wins (default: default)",
    )  # fmt: skip
    parser.add_argument("--out", required=True, help="output EXR (linear float32 R, G, B)")
    parser.add_argument("--png", default=None, help="also write an sRGB PNG here")


def load_source(path):
    """The BRDF to render from ``path``: a fit JSON's model or a MERL file's MerlTable."""
    import brdffit as bf

    name = os.fspath(path)
    low = name.lower()
    if low.endswith(".json"):
        return bf.FitResult.from_json(name).model
    if low.endswith(".binary"):
        return bf.load(name, table=True)
    raise ValueError(
        f"{name}: cannot render this source; expected a fit .json or a MERL .binary "
        "(scattered gonioreflectometer samples (.csv, .brdf, .npz) cannot be rendered "
        "directly: fit them first with 'brdffit fit')."
    )


def render_args(model, args):
    """Render ``model`` with the scene options of ``args``; returns a numpy image."""
    import numpy as np

    import brdffit as bf

    from .._quality import render_quality

    if args.size <= 0:
        raise ValueError(f"--size must be a positive integer, got {args.size}.")
    quality = getattr(args, "quality", None)  # 'compare' has no --quality
    if quality is not None and quality not in QUALITIES:
        raise ValueError(f"--quality must be one of {', '.join(QUALITIES)}, got {quality!r}")
    scene = bf.default_scene(light_dir=_light_dir(args.light_dir))
    q = render_quality(quality, shading=args.shading, tessellation=args.tessellation,
                       mesh=args.mesh)  # fmt: skip
    args.shading = q["shading"]  # as rendered, for the report line
    if args.shading == "exact":
        mesh = bf.uv_sphere(2)  # exact ray-casts the analytic unit sphere behind it
    elif args.mesh.lower().endswith(".obj"):
        mesh = bf.load_obj(args.mesh)
    else:
        mesh = args.mesh  # a sphere's name; bf.render refuses any other
    image = bf.render(
        model, args.shading, mesh, tessellation=q["tessellation"], size=args.size, scene=scene
    )
    return np.asarray(image, np.float32)


def run(args) -> int:
    import brdffit as bf

    model = load_source(args.source)
    image = render_args(model, args)
    out = bf.write_exr(image, args.out)
    print(f"wrote {out} ({args.size}x{args.size}, {args.shading} shading, linear float32 RGB)")
    if args.png:
        png = bf.write_png(image, args.png, exposure=args.exposure)
        print(f"wrote {png} (sRGB, exposure {args.exposure:+g} EV)")
    sys.stdout.flush()
    return 0
