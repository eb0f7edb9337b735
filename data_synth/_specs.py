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

#: Extra keys a spec may give for a model with an ``eta`` parameter (its index from a
#: tabulated F0 or a named material), and a published fit to start from.
_ETA_EXTRA = ("material", "f0")
_NGAN = "ngan"


def models() -> dict:
    """Model name -> class: every model brdffit knows, plugins included."""
    return {name: brdffit.model_class(name) for name in brdffit.model_names()}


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


def _options(cls) -> tuple[str, ...]:
    """The static options of a model class (their default instance names them)."""
    return tuple(cls().options())


def model_keys(name: str) -> tuple[str, ...]:
    """The spec keys model ``name`` accepts besides ``model`` (sorted): its declared
    parameters and static options, and ``material``/``f0``/``ngan`` where it has ``eta``."""
    known = models()
    if name not in known:
        raise _unknown("model", name, known)
    cls = known[name]
    params = tuple(p.name for p in cls.declared())
    extra = (*_ETA_EXTRA, _NGAN) if "eta" in params else ()
    return tuple(sorted({*params, *_options(cls), *extra}))


def make_model(spec: dict) -> brdffit.AbstractBRDF:
    """Build a brdffit model from a model spec (see the module docstring).

    The keys are the model's declared parameters (missing ones take their declared
    defaults) and static options. For a model with ``eta``, the index comes from at most
    one of ``eta``, ``f0`` (``eta_from_f0``) or ``material`` (:func:`brdffit.material`);
    with ``f0`` or ``material`` the diffuse ``kd`` defaults to 0 (the material's Fresnel
    reflection alone). ``ngan`` starts from a published Cook-Torrance fit, whose values
    the spec's own keys override. Unknown names and keys raise ``ValueError``.
    """
    spec = {k: v for k, v in spec.items() if v is not None}
    name = spec.pop("model", "cook-torrance")
    allowed = model_keys(name)
    cls = models()[name]
    extra = sorted(set(spec) - set(allowed))
    if extra:
        raise ValueError(
            f"model {name!r} does not take {', '.join(extra)}; it takes {', '.join(allowed)}."
        )
    declared = [p.name for p in cls.declared()]
    options = {k: spec[k] for k in _options(cls) if k in spec}
    params = {}
    if _NGAN in spec:
        base = ngan_model(spec[_NGAN], spec.get("fresnel", "schlick"))
        params = {k: v for k, v in base.values().items() if k in declared}
        options.setdefault("fresnel", base.fresnel)
    sources = [k for k in ("eta", "f0", "material") if k in spec]
    if len(sources) > 1:
        raise ValueError(f"give at most one of eta, f0 and material, got {', '.join(sources)}.")
    params.update({k: _param(spec[k]) for k in declared if k in spec})
    if "f0" in spec:
        f0 = np.asarray(spec["f0"], np.float64)
        if np.any(f0 <= 0.0) or np.any(f0 >= 1.0) or not np.all(np.isfinite(f0)):
            raise ValueError(f"f0 must lie in (0, 1), got {spec['f0']!r}.")
        params["eta"] = _param((1.0 + np.sqrt(f0)) / (1.0 - np.sqrt(f0)))  # REFERENCE §2
    if "material" in spec:
        params["eta"] = brdffit.material(spec["material"]).eta
    if sources and sources[0] != "eta" and "kd" in declared and _NGAN not in spec:
        # a material named by its index reflects by Fresnel alone unless kd says otherwise
        params.setdefault("kd", 0.0)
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
