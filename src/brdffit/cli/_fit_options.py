"""``brdffit fit``'s options turned into ``brdffit.fit`` arguments, checked before any fit.

Every parameter name given to ``--fixed``, ``--init``, ``--bounds`` and ``--per-channel``
is checked against the parameters the model declares, and every value against the
parameter's range, so that a typo is answered at once, in the option's own words,
with the model's parameters listed, and not after the first table was read.
"""

from __future__ import annotations

import difflib
import inspect
import json
import math
import os
from dataclasses import dataclass

import numpy as np

from ._sampling import DEFAULT_SAMPLES

#: Formats whose tables are subsampled (--samples): MERL cells, RGL direction pairs.
SAMPLED = (".binary", ".bsdf")


@dataclass(frozen=True)
class Settings:
    """What ``brdffit fit`` passes to every table's fit, and what it records of it."""

    model: str
    kwargs: dict  # keyword arguments of brdffit.fit
    options: dict  # JSON-ready: every option that changes a fit's result, defaults resolved
    samples: int | None  # cells per MERL table (direction pairs per RGL table); None: all
    seed: int

    def recorded(self, path: str) -> dict:
        """The options recorded in a table's JSON (``source.options``), compared by --resume.

        The sampling options belong only to the formats they change.
        """
        out = dict(self.options)
        if os.path.splitext(path)[1].lower() in SAMPLED:
            out["samples"] = "all" if self.samples is None else self.samples
            out["seed"] = self.seed
        return json.loads(json.dumps(out))  # the form it takes once read back


def _number(v: float) -> str:
    return f"{v:g}"


def _listing(params: dict) -> str:
    parts = []
    for name, p in params.items():
        layout = "per channel" if p.per_channel else "shared"
        if not p.per_channel and p.may_be_per_channel:
            layout += " (--per-channel may split it)"
        doc = f", {p.doc}" if p.doc else ""
        parts.append(f"{name} ({layout}, {p.constraint.describe()}{doc})")
    return "; ".join(parts)


def _unknown(flag: str, name: str, model: str, params: dict) -> ValueError:
    close = difflib.get_close_matches(name, list(params), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return ValueError(
        f"{flag}: model {model!r} has no parameter {name!r}{hint}; its parameters: "
        f"{_listing(params)}"
    )


def model_parameters(model: str, model_options: dict) -> tuple[object, dict]:
    """``(default model object, {name: Param})`` of ``--model`` with its options."""
    import brdffit

    try:
        cls = brdffit.model_class(model)
    except ValueError as err:
        raise ValueError(f"--model {model}: {err}") from None
    known = cls().options()
    for key in model_options:
        if key not in known:
            takes = ", ".join(f"--{k}" for k in known) or "none"
            raise ValueError(f"--{key}: model {model!r} has no such option (its options: {takes})")
    try:
        base = cls(**model_options)
    except (TypeError, ValueError) as err:
        raise ValueError(f"--model {model}: {err}") from None
    return base, base.parameters()


def _values(flag: str, name: str, values: list[float], param) -> np.ndarray:
    """A --fixed/--init value: one number, or one per channel where the parameter may be."""
    if len(values) > 1 and not (param.per_channel or param.may_be_per_channel):
        raise ValueError(
            f"{flag} {name}=...: {name!r} is one value shared by every channel; "
            f"give one number, got {len(values)}"
        )
    v = np.asarray(values if len(values) > 1 else values[0], np.float64)
    if not np.all(param.admits(v)):
        shown = ",".join(_number(x) for x in values)
        raise ValueError(
            f"{flag} {name}={shown}: outside the range of {name!r}, {param.describe_domain()}"
        )
    return v


def settings_from_args(args) -> Settings:
    """Check the options of ``args`` against the model and build the fit's arguments."""
    import brdffit

    given = (
        ("fresnel", args.fresnel),
        ("distribution", args.distribution),
        ("shadowing", getattr(args, "shadowing", None)),
    )
    model_options = {k: v for k, v in given if v}
    base, params = model_parameters(args.model, model_options)
    model = args.model

    per_channel = []
    for name in args.per_channel:
        if name not in params:
            raise _unknown(f"--per-channel {name}", name, model, params)
        p = params[name]
        if not (p.per_channel or p.may_be_per_channel):
            can = [n for n, q in params.items() if q.may_be_per_channel and not q.per_channel]
            raise ValueError(
                f"--per-channel {name}: {name!r} is shared by every channel and cannot be "
                f"split; {model!r} can split: {', '.join(can) or 'none'}"
            )
        if name not in per_channel:
            per_channel.append(name)

    bounds, constraints = {}, {n: p.constraint for n, p in params.items()}
    for name, values in args.bounds:
        flag = f"--bounds {name}={','.join(_number(x) for x in values)}"
        if name not in params:
            raise _unknown(flag, name, model, params)
        if len(values) != 2:
            raise ValueError(f"{flag}: give two numbers, LO,HI, got {len(values)}")
        try:
            constraints[name] = params[name].constraint.bounded(*values)
        except ValueError as err:
            raise ValueError(f"{flag}: {err}") from None
        bounds[name] = (float(values[0]), float(values[1]))

    fixed = {}
    for name, values in args.fixed:
        if name not in params:
            raise _unknown(f"--fixed {name}=...", name, model, params)
        fixed[name] = _values("--fixed", name, values, params[name])
    if fixed and set(fixed) >= set(params):
        raise ValueError(
            f"--fixed holds every parameter of {model!r} ({', '.join(params)}); "
            "nothing is left to fit"
        )
    init = {}
    for name, values in args.init:
        if name not in params:
            raise _unknown(f"--init {name}=...", name, model, params)
        v = _values("--init", name, values, params[name])
        if name not in fixed and not np.all(constraints[name].contains(v)):
            shown = ",".join(_number(x) for x in values)
            raise ValueError(
                f"--init {name}={shown}: a fit starts strictly inside the range it moves in, "
                f"{constraints[name].describe()}"
            )
        init[name] = v

    if args.multistart is not None and args.multistart < 1:
        raise ValueError(f"--multistart must be at least 1, got {args.multistart}")
    if args.max_steps < 1:
        raise ValueError(f"--max-steps must be at least 1, got {args.max_steps}")
    if not 0.0 < args.max_theta <= 90.0:
        raise ValueError(f"--max-theta must be in (0, 90] degrees, got {_number(args.max_theta)}")
    if args.samples is not None and args.samples < 1:
        raise ValueError(f"--samples must be at least 1, got {args.samples}")
    if args.samples is not None and args.all_samples:
        raise ValueError("--samples and --all-samples exclude each other")

    defaults = {
        k: p.default for k, p in inspect.signature(brdffit.fit).parameters.items()
        if p.default is not inspect.Parameter.empty
    }  # fmt: skip
    chosen = {"metric": args.metric, "solver": args.solver, "covariance": args.covariance}
    kwargs = {k: v for k, v in chosen.items() if v is not None}
    kwargs.update(
        init=init or None,
        fixed=fixed,
        bounds=bounds or None,
        per_channel=tuple(per_channel),
        multistart=args.multistart,
        dtype=np.float32 if args.float32 else np.float64,
        max_steps=args.max_steps,
        max_theta=args.max_theta,
        model_options=model_options or None,
    )
    as_list = {k: np.asarray(v).tolist() for k, v in init.items()}
    options = {
        "model": model,
        "model_options": {k: _plain(v) for k, v in base.options().items()},
        **{k: kwargs.get(k, defaults.get(k)) for k in ("metric", "solver", "covariance")},
        "multistart": args.multistart,
        "max_steps": args.max_steps,
        "max_theta": float(args.max_theta),
        "dtype": "float32" if args.float32 else "float64",
        "fixed": {k: np.asarray(v).tolist() for k, v in sorted(fixed.items())},
        "init": dict(sorted(as_list.items())),
        "bounds": {k: list(v) for k, v in sorted(bounds.items())},
        "per_channel": sorted(per_channel),
    }
    samples = None if args.all_samples else (args.samples or DEFAULT_SAMPLES)
    return Settings(model, kwargs, options, samples, args.seed)


def _plain(v):
    """A JSON-ready form of a model option (strings, numbers and booleans as they are)."""
    if isinstance(v, str | bool | int) or v is None:
        return v
    if isinstance(v, float):
        return v if math.isfinite(v) else str(v)
    return str(v)
