"""Fit an analytic BRDF to measured tables and write the parameters as JSON.

Each TABLE is read with brdffit.load (.csv, .binary, .brdf, .npz). Only samples
with theta_i and theta_o at or below --max-theta (default 80 degrees) are fitted.
With one table the result goes to --out (default <stem>.fit.json); with several,
all are fitted in one batched solve and written to --out-dir DIR/<stem>.json
together with DIR/summary.csv. A table of parameters ± standard errors (sandwich
covariance), the RMSE per channel in sr^-1, convergence and time is printed.

--model takes any registered model name (brdffit.model_names(); plugins add
theirs through the "brdffit.models" entry point group). --fixed, --init,
--bounds and --per-channel work for any parameter the model declares.

examples:
  brdffit fit acrylic.csv --model cook-torrance --out acrylic.json
  brdffit fit cayman.brdf --model coupled-cook-torrance --require-converged
  brdffit fit gold.csv --fresnel schlick --fixed eta=1.5 --metric log
  brdffit fit gold.csv --per-channel eta --bounds m=0.01,0.5
  brdffit fit a.csv b.csv c.csv --out-dir fits/

exit status: 0 on success; 1 on bad input (message on stderr); 3 when
--require-converged is given and a fit did not converge. Fits run in float64
(--float32 for speed) with one XLA thread unless XLA_FLAGS is set. Compiled
solves are cached on disk (BRDFFIT_CACHE_DIR), so a second run with tables of
the same size does not compile again.
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import sys

HELP = "fit an analytic BRDF model to measured tables (JSON out)"

_METRICS = ("l2", "cosine-weighted", "log", "cube-root")
_SOLVERS = ("levenberg-marquardt", "dogleg")


def _assignment(text: str) -> tuple[str, list[float]]:
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE[,VALUE...], got {text!r}")
    try:
        return name.strip(), [float(v) for v in value.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number in {text!r}") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("tables", nargs="+", metavar="TABLE", help="measured table(s)")
    parser.add_argument(
        "--model", default="cook-torrance", help="model name (default cook-torrance)"
    )
    parser.add_argument("--metric", choices=_METRICS, default="cosine-weighted")
    parser.add_argument("--solver", choices=_SOLVERS, default="levenberg-marquardt")
    parser.add_argument(
        "--per-channel",
        action="append",
        default=[],
        metavar="NAME",
        help="fit one value per channel of a shared parameter (repeatable), e.g. eta",
    )
    parser.add_argument(
        "--bounds",
        type=_assignment,
        action="append",
        default=[],
        metavar="NAME=LO,HI",
        help="narrow a parameter's range (repeatable), e.g. m=0.01,0.5",
    )
    parser.add_argument("--fresnel", choices=("dielectric", "schlick"), default=None)
    parser.add_argument("--distribution", choices=("beckmann", "phong"), default=None)
    parser.add_argument(
        "--fixed",
        type=_assignment,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="hold a parameter at a value (repeatable; per channel: kd=0.1,0.2,0.3)",
    )
    parser.add_argument(
        "--init",
        type=_assignment,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="starting value of a parameter (repeatable)",
    )
    parser.add_argument("--multistart", type=int, default=8, help="starting points (default 8)")
    parser.add_argument("--max-steps", type=int, default=256)
    parser.add_argument("--max-theta", type=float, default=80.0, help="fit domain, degrees")
    parser.add_argument("--covariance", choices=("sandwich", "classic"), default="sandwich")
    parser.add_argument("--float32", action="store_true", help="compute in float32")
    parser.add_argument("--out", "-o", default=None, help="JSON file (one table)")
    parser.add_argument("--out-dir", default=None, help="folder for several tables")
    parser.add_argument(
        "--require-converged",
        action="store_true",
        help="exit with status 3 if a fit did not converge",
    )


def _write_text(path: str, text: str) -> None:
    from .._atomic import atomic_open

    with atomic_open(path, "w") as fh:
        fh.write(text)


def _stem(path: str) -> str:
    return os.path.splitext(os.path.basename(path))[0]


def _summary_csv(paths, results) -> str:
    names = list(results[0].params)
    buf = io.StringIO()
    w = csv.writer(buf)
    header = ["table", "model", "converged", "rmse_mean", "n_samples", "iterations", "seconds"]
    cols = []
    for n in names:
        size = int(results[0].params[n].size)
        cols += [(n, i) for i in range(size)] if size > 1 else [(n, None)]
    header += [f"{n}_{i}" if i is not None else n for n, i in cols]
    header += [f"stderr_{n}_{i}" if i is not None else f"stderr_{n}" for n, i in cols]
    w.writerow(header)
    for p, r in zip(paths, results, strict=True):
        row = [p, r.model_name, r.converged, f"{float(r.rmse.mean()):.9g}", r.n_samples]
        row += [r.iterations, f"{r.seconds:.4f}"]
        for src in (r.params, r.stderr):
            for n, i in cols:
                v = src[n].reshape(-1)
                row.append(f"{float(v[0 if i is None else i]):.12g}")
        w.writerow(row)
    return buf.getvalue()


def run(args) -> int:
    import jax  # set up by brdffit.cli.configure_jax (one XLA thread, inline dispatch)

    if not args.float32:
        jax.config.update("jax_enable_x64", True)
    import numpy as np

    import brdffit

    if len(args.tables) > 1 and args.out is not None:
        raise ValueError("--out takes one table; with several tables use --out-dir DIR")
    if len(args.tables) > 1 and args.out_dir is None:
        raise ValueError(f"{len(args.tables)} tables need --out-dir DIR")
    def value(v):
        return np.asarray(v if len(v) > 1 else v[0])

    bounds = {}
    for k, v in args.bounds:
        if len(v) != 2:
            raise ValueError(f"--bounds {k}=LO,HI takes two numbers, got {len(v)}")
        bounds[k] = tuple(v)
    options = {
        k: v for k, v in (("fresnel", args.fresnel), ("distribution", args.distribution)) if v
    }
    kwargs = dict(
        metric=args.metric,
        solver=args.solver,
        init={k: value(v) for k, v in args.init} or None,
        fixed={k: value(v) for k, v in args.fixed},
        bounds=bounds or None,
        per_channel=tuple(args.per_channel),
        multistart=args.multistart,
        dtype=np.float32 if args.float32 else np.float64,
        max_steps=args.max_steps,
        max_theta=args.max_theta,
        covariance=args.covariance,
        model_options=options or None,
    )
    tables = [brdffit.load(p) for p in args.tables]
    for path, table in zip(args.tables, tables, strict=True):
        if table.meta.n_negative:  # real data, kept and fitted; said once per table
            print(
                f"{path}: {table.meta.n_negative} of {len(table)} samples have a negative "
                "channel (measurement noise or out-of-gamut colour); kept as data",
                file=sys.stderr,
            )
        if table.meta.n_dropped:
            print(f"{path}: {table.meta.n_dropped} invalid cells dropped on load", file=sys.stderr)
    if len(tables) == 1:
        results = [brdffit.fit(tables[0], args.model, **kwargs)]
        outs = [args.out or f"{_stem(args.tables[0])}.fit.json"]
    else:
        os.makedirs(args.out_dir, exist_ok=True)
        results = brdffit.fit_many(tables, args.model, **kwargs)
        outs = [os.path.join(args.out_dir, f"{_stem(p)}.json") for p in args.tables]
    for path, res, out in zip(args.tables, results, outs, strict=True):
        res.to_json(out)
        print(f"{path}  ->  {out}")
        print(res.summary())
    if len(tables) > 1:
        summary = os.path.join(args.out_dir, "summary.csv")
        _write_text(summary, _summary_csv(args.tables, results))
        print(f"summary: {summary}")
    bad = [p for p, r in zip(args.tables, results, strict=True) if not r.converged]
    if bad and args.require_converged:
        print(
            f"brdffit fit: error: did not converge: {', '.join(bad)} "
            f"({results[[r.converged for r in results].index(False)].message})",
            file=sys.stderr,
        )
        return 3
    return 0
