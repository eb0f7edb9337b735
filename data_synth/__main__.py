"""``python -m data_synth``: list and build the shipped recipes.

    python -m data_synth list
    python -m data_synth build gold-in-plane-1pct -o gold.csv
    python -m data_synth build my-recipe.toml -o my.npz --seed 3

The output format follows the extension of ``-o`` (``.csv``, ``.npz``, ``.binary``)
through ``brdffit.save``; ``.binary`` needs a ``merl-grid`` recipe. ``brdffit synth``
offers the same and builds from options too.
"""

from __future__ import annotations

import argparse
import sys

PROG = "python -m data_synth"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Synthetic gonioreflectometer data sets from named recipes.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n" + __doc__.split("\n\n", 1)[1].split("\n\nThe output")[0],
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.add_parser("list", help="list the shipped recipes with their descriptions")
    b = sub.add_parser("build", help="synthesise one recipe and write it")
    b.add_argument("recipe", metavar="RECIPE", help="a shipped recipe name or a .toml file")
    b.add_argument("-o", "--output", required=True, help="output file; format from extension")
    b.add_argument("--seed", type=int, default=None, help="override the recipe's seed")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command is None:
        build_parser().print_help()
        return 2
    import jax

    jax.config.update("jax_enable_x64", True)  # data files carry float64 values and angles
    import data_synth

    try:
        if args.command == "list":
            for name in data_synth.recipes():
                print(f"{name}\n    {data_synth.recipe(name).description}")
            return 0
        samples = data_synth.build(args.recipe, seed=args.seed)
        data_synth.save(samples, args.output)
        print(f"wrote {args.output}: {data_synth.summary(samples)}")
        return 0
    except (ValueError, OSError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
