"""Synthesise gonioreflectometer data from a brdffit model, or from a named recipe.

A model (with parameters, a real material's eta, or a published Ngan 2005 fit) is
measured on a rig's geometry with instrument effects, reproducibly from --seed,
and written to -o; the format follows the extension (.csv, .npz; .binary for
--geometry merl-grid) through brdffit.save. Values are f in sr^-1 (without the
cosine); CSV angles are in degrees.

examples:
  brdffit synth --model cook-torrance --material gold --m 0.2 --ks 0.5 \\
      --geometry hemisphere --noise 0.01 --seed 0 -o gold.csv
  brdffit synth --ngan blue-acrylic --geometry half-vector-dense --n 20000 -o acrylic.npz
  brdffit synth --model blinn-phong --kd 0.5,0.1,0.1 --ks 0.3 --shininess 80 \\
      --geometry in-plane --theta-i 0,30,60 --theta-o -85:85:1 --noise 0.02 -o plastic.csv
  brdffit synth --model lambert --kd 0.8 --geometry uniform --n 5000 \\
      --shot-exposure 1000 --noise-floor 1e-4 --jitter 0.2 --retro-cutoff 5 -o grey.csv
  brdffit synth --recipe gold-in-plane-1pct -o gold.csv
  brdffit synth --list-recipes

defaults: --model cook-torrance (any registered model name works; "brdffit fit
--help" lists them), each parameter at its declared default unless given (with
--material or --f0, kd 0); --geometry hemisphere (lights at 10, 30, 50, 70 degrees,
18 x 36 detector grid); --n 10000 for random geometries; no noise; --seed 0. The
same options and seed always give the same bytes.
"""

from __future__ import annotations

import argparse

HELP = "synthesise gonioreflectometer data from a model or a recipe"

#: CLI flag (argparse dest) -> keyword of the geometry functions in data_synth.
_GEOMETRY_FLAGS = {
    "theta_i": "theta_i_deg",
    "phi_i": "phi_i_deg",
    "theta_o": "theta_o_deg",
    "n_theta_o": "n_theta_o",
    "n_phi_o": "n_phi_o",
    "n": "n",
    "stride": "stride",
}
#: CLI flag (argparse dest) -> model spec key (data_synth.make_model).
_MODEL_FLAGS = ("kd", "ks", "m", "eta", "f0", "shininess", "material", "ngan")
_MODEL_OPTIONS = ("fresnel", "distribution")
#: CLI flag (argparse dest) -> data_synth.Noise field.
_NOISE_FLAGS = {
    "noise": "relative",
    "noise_floor": "floor",
    "shot_exposure": "shot_exposure",
    "jitter": "jitter_deg",
    "retro_cutoff": "retro_cutoff_deg",
}
_GEOMETRIES = (
    "in-plane",
    "hemisphere",
    "uniform",
    "cosine-weighted",
    "half-vector-dense",
    "merl-grid",
)
_DEFAULT_N = 10000


def _flag(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def _channels(text: str):
    """``0.5`` -> 0.5; ``0.5,0.4,0.3`` -> [0.5, 0.4, 0.3]."""
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number or comma-separated numbers (per channel), got {text!r}"
        ) from None
    return values[0] if len(values) == 1 else values


def _degrees_list(text: str):
    """``0,30,60`` -> a list; ``START:STOP:STEP`` -> an inclusive range table."""
    try:
        if ":" in text:
            start, stop, step = (float(x) for x in text.split(":"))
            return {"start": start, "stop": stop, "step": step}
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated degrees or START:STOP:STEP, got {text!r}"
        ) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    src = parser.add_argument_group("what to measure")
    src.add_argument("--recipe", metavar="NAME", help="a named recipe (or a .toml recipe file)")
    src.add_argument("--list-recipes", action="store_true", help="list the recipes and exit")
    src.add_argument("--model", help="a registered model name (default cook-torrance)")
    src.add_argument("--ngan", metavar="NAME", help="a published Ngan 2005 Cook-Torrance fit")
    src.add_argument("--material", metavar="NAME", help="eta of a real material (gold, pmma...)")
    for name, text in (
        ("kd", "diffuse albedo"),
        ("ks", "specular weight"),
        ("eta", "Cook-Torrance relative index"),
        ("f0", "Cook-Torrance normal-incidence reflectance (instead of eta)"),
    ):
        src.add_argument(f"--{name}", type=_channels, metavar="V[,V,V]", help=text)
    src.add_argument("--m", type=float, help="Cook-Torrance RMS slope (roughness) > 0")
    src.add_argument("--shininess", type=float, help="Phong / Blinn-Phong exponent")
    src.add_argument("--fresnel", choices=("dielectric", "schlick"), help="Cook-Torrance F")
    src.add_argument("--distribution", choices=("beckmann", "phong"), help="Cook-Torrance D")

    geo = parser.add_argument_group("geometry")
    geo.add_argument("--geometry", choices=_GEOMETRIES, help="the rig (default hemisphere)")
    geo.add_argument(
        "--theta-i", type=_degrees_list, metavar="DEG,...", help="light elevations (degrees)"
    )
    geo.add_argument("--phi-i", type=_degrees_list, metavar="DEG,...", help="light azimuths")
    geo.add_argument(
        "--theta-o",
        type=_degrees_list,
        metavar="DEG,...|A:B:STEP",
        help="in-plane signed detector angles (default -85:85:1)",
    )
    geo.add_argument("--n-theta-o", type=int, metavar="K", help="hemisphere detector rows")
    geo.add_argument("--n-phi-o", type=int, metavar="K", help="hemisphere detector columns")
    geo.add_argument(
        "--n", type=int, metavar="N", help=f"pairs for random geometries (default {_DEFAULT_N})"
    )
    geo.add_argument("--stride", type=int, metavar="K", help="merl-grid: every K-th cell")

    noise = parser.add_argument_group("instrument effects (all off by default)")
    noise.add_argument("--noise", type=float, metavar="SIGMA", help="relative Gaussian sigma")
    noise.add_argument("--noise-floor", type=float, metavar="SIGMA", help="additive sigma, sr^-1")
    noise.add_argument(
        "--shot-exposure", type=float, metavar="E", help="photon counts per unit f*cos(theta_i)"
    )
    noise.add_argument("--jitter", type=float, metavar="DEG", help="positioning sigma, degrees")
    noise.add_argument(
        "--retro-cutoff", type=float, metavar="DEG", help="drop pairs with angle(wi,wo) < DEG"
    )

    out = parser.add_argument_group("output")
    out.add_argument("--seed", type=int, default=None, help="random seed >= 0 (default 0)")
    out.add_argument("-o", "--output", metavar="FILE", help="output file (.csv, .npz, .binary)")


def _given(args, names) -> list[str]:
    return [n for n in names if getattr(args, n) is not None]


def _recipe_from_args(args):
    import inspect

    import data_synth

    name = args.model or "cook-torrance"
    model = {"model": name}
    model.update(
        {k: v for k in (*_MODEL_FLAGS, *_MODEL_OPTIONS) if (v := getattr(args, k)) is not None}
    )
    allowed = data_synth.model_keys(name)
    bad = sorted(set(model) - set(allowed) - {"model"})
    if bad:
        raise ValueError(
            f"{', '.join(map(_flag, bad))} not accepted by --model {name} "
            f"(it takes {', '.join(map(_flag, allowed))})."
        )

    kind = args.geometry or "hemisphere"
    params = inspect.signature(data_synth.GEOMETRIES[kind]).parameters
    geometry = {"type": kind}
    for dest, key in _GEOMETRY_FLAGS.items():
        value = getattr(args, dest)
        if value is None:
            continue
        if key not in params:
            takes = [_flag(d) for d, k in _GEOMETRY_FLAGS.items() if k in params]
            raise ValueError(
                f"{_flag(dest)} does not apply to --geometry {kind} "
                f"(it takes {', '.join(takes) or 'no options'})."
            )
        geometry[key] = value
    if "n" in params:
        geometry.setdefault("n", _DEFAULT_N)

    noise = {}
    for dest, key in _NOISE_FLAGS.items():
        value = getattr(args, dest)
        if value is None:
            continue
        if not value >= 0 or value == float("inf"):
            raise ValueError(f"{_flag(dest)} must be a finite number >= 0, got {value}.")
        noise[key] = value
    return data_synth.Recipe(
        name="cli", model=model, geometry=geometry, noise=noise, seed=0, description="brdffit synth"
    )


def run(args) -> int:
    import jax

    jax.config.update("jax_enable_x64", True)  # data files carry float64 values and angles
    import data_synth

    if args.list_recipes:
        for name in data_synth.recipes():
            print(f"{name}\n    {data_synth.recipe(name).description}")
        return 0
    if args.output is None:
        raise ValueError("-o/--output FILE is required (its extension picks the format).")
    if args.seed is not None and args.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {args.seed}.")
    if args.recipe is not None:
        others = _given(
            args,
            ("model", "geometry", *_MODEL_FLAGS, *_MODEL_OPTIONS, *_GEOMETRY_FLAGS, *_NOISE_FLAGS),
        )
        if others:
            raise ValueError(
                f"--recipe fixes model, geometry and noise; drop {', '.join(map(_flag, others))} "
                "(only --seed and -o go with it)."
            )
        recipe = data_synth.recipe(args.recipe)
    else:
        recipe = _recipe_from_args(args)
    samples = data_synth.build(recipe, seed=args.seed)
    data_synth.save(samples, args.output)
    seed = recipe.seed if args.seed is None else args.seed
    print(f"wrote {args.output}: {data_synth.summary(samples)} (seed {seed})")
    return 0
