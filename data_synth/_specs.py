"""Plain dicts (TOML tables, CLI options) -> models and geometries.

A **model spec** names a model and its parameters::

    {"model": "cook-torrance", "material": "gold", "kd": 0.0, "ks": 1.0, "m": 0.2}
    {"ngan": "blue-acrylic"}                     # a published Ngan 2005 fit
    {"model": "blinn-phong", "kd": [0.5, 0.1, 0.1], "ks": 0.3, "shininess": 80}

A **geometry spec** names a rig and passes the rest as keyword arguments; an array
argument may be a list or ``{start, stop, step}`` (inclusive of ``stop``)::

    {"type": "in-plane", "theta_i_deg": [0, 30, 60], "theta_o_deg": {start=-85, stop=85, step=1}}
    {"type": "half-vector-dense", "n": 20000}
"""

from __future__ import annotations

import difflib
import inspect

import numpy as np

import brdffit

from ._rigs import GEOMETRIES, Geometry

#: Model name -> class (the public brdffit models, by their ``name``).
MODELS = {
    cls.name: cls
    for cls in (brdffit.Lambert, brdffit.Phong, brdffit.BlinnPhong, brdffit.CookTorrance)
}

#: Defaults per model, used where a spec leaves a parameter out.
DEFAULTS = {
    "lambert": {"kd": 0.5},
    "phong": {"kd": 0.5, "ks": 0.5, "shininess": 50.0},
    "blinn-phong": {"kd": 0.5, "ks": 0.5, "shininess": 50.0},
    "cook-torrance": {"kd": 0.0, "ks": 1.0, "m": 0.2, "eta": 1.5},
}
#: Extra keys a Cook-Torrance spec accepts besides its constructor arguments.
_CT_EXTRA = ("material", "f0", "ngan", "fresnel", "distribution")


def _unknown(kind: str, name: str, known) -> ValueError:
    close = difflib.get_close_matches(name, list(known), n=3, cutoff=0.5)
    hint = f" Did you mean {', '.join(map(repr, close))}?" if close else ""
    return ValueError(f"unknown {kind} {name!r}.{hint} Known: {', '.join(known)}.")


def _param(value):
    """A scalar or per-channel list as a float or float64 array."""
    arr = np.asarray(value, dtype=np.float64)
    return float(arr) if arr.ndim == 0 else arr


def ngan_model(name: str, fresnel: str = "schlick") -> brdffit.CookTorrance:
    """The published Ngan 2005 Cook-Torrance fit of MERL material ``name``."""
    fits = brdffit.ngan2005(fresnel=fresnel)
    if name not in fits:
        raise _unknown("Ngan 2005 material", name, fits)
    return fits[name]


def model_keys(name: str) -> tuple[str, ...]:
    """The spec keys model ``name`` accepts besides ``model`` (sorted)."""
    if name not in MODELS:
        raise _unknown("model", name, MODELS)
    extra = _CT_EXTRA if name == "cook-torrance" else ()
    return tuple(sorted({*DEFAULTS[name], *extra}))


def make_model(spec: dict) -> brdffit.AbstractBRDF:
    """Build a brdffit model from a model spec (see the module docstring).

    Cook-Torrance's ``eta`` comes from at most one of ``eta``, ``f0``
    (``eta_from_f0``) or ``material`` (:func:`brdffit.material`); ``ngan`` starts from
    a published fit, and any of ``kd``, ``ks``, ``m``, ``eta`` given beside it
    override the fit's values. Unknown names and keys raise ``ValueError``.
    """
    spec = {k: v for k, v in spec.items() if v is not None}
    name = spec.pop("model", "cook-torrance")
    allowed = model_keys(name)
    cls = MODELS[name]
    extra = sorted(set(spec) - set(allowed))
    if extra:
        raise ValueError(
            f"model {name!r} does not take {', '.join(extra)}; it takes {', '.join(allowed)}."
        )
    if name != "cook-torrance":
        return cls(**{k: _param(spec.get(k, v)) for k, v in DEFAULTS[name].items()})

    sources = [k for k in ("eta", "f0", "material") if k in spec]
    if len(sources) > 1:
        raise ValueError(f"give at most one of eta, f0 and material, got {', '.join(sources)}.")
    options = {k: spec[k] for k in ("distribution",) if k in spec}
    if "ngan" in spec:
        base = ngan_model(spec["ngan"], spec.get("fresnel", "schlick"))
        params = {k: getattr(base, k) for k in ("kd", "ks", "m", "eta")}
        options["fresnel"] = base.fresnel
    else:
        params = dict(DEFAULTS["cook-torrance"])
        options["fresnel"] = spec.get("fresnel", "dielectric")
    params.update({k: _param(spec[k]) for k in ("kd", "ks", "m", "eta") if k in spec})
    if "f0" in spec:
        f0 = np.asarray(spec["f0"], np.float64)
        if np.any(f0 <= 0.0) or np.any(f0 >= 1.0) or not np.all(np.isfinite(f0)):
            raise ValueError(f"f0 must lie in (0, 1), got {spec['f0']!r}.")
        params["eta"] = _param((1.0 + np.sqrt(f0)) / (1.0 - np.sqrt(f0)))  # REFERENCE §2
    if "material" in spec:
        params["eta"] = brdffit.material(spec["material"]).eta
    return cls(**params, **options)


def _array_arg(value):
    """``{start, stop, step}`` -> an inclusive ``arange``; lists and numbers unchanged."""
    if isinstance(value, dict):
        keys = set(value)
        if keys != {"start", "stop", "step"}:
            raise ValueError(f"a range must have keys start, stop, step; got {sorted(keys)}.")
        start, stop, step = (float(value[k]) for k in ("start", "stop", "step"))
        if step <= 0 or stop < start:
            raise ValueError(f"a range needs step > 0 and stop >= start, got {value!r}.")
        count = int(np.floor((stop - start) / step + 1e-9)) + 1
        return start + step * np.arange(count)
    return value


def make_geometry(spec: dict, *, seed: int = 0) -> Geometry:
    """Build a :class:`Geometry` from a geometry spec; ``seed`` is the default for random rigs."""
    spec = dict(spec)
    kind = spec.pop("type", None)
    if kind not in GEOMETRIES:
        raise _unknown("geometry", str(kind), GEOMETRIES)
    fn = GEOMETRIES[kind]
    params = inspect.signature(fn).parameters
    extra = sorted(set(spec) - set(params))
    if extra:
        raise ValueError(
            f"geometry {kind!r} does not take {', '.join(extra)}; it takes {', '.join(params)}."
        )
    if "seed" in params:
        spec.setdefault("seed", seed)
    return fn(**{k: _array_arg(v) for k, v in spec.items()})
