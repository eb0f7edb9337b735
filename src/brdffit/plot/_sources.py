"""What a view draws: models, fits, measured tables and scattered samples, as one list.

Every view takes any mix of

- an analytic model (an :class:`~brdffit.AbstractBRDF`, or any object with the model
  methods ``parameters`` and ``values``), drawn as curves;
- a fit: a :class:`~brdffit.FitResult`, a fit JSON's path, or its dict; drawn as the
  fitted model's curves, with the fit's facts (metric, fit domain) at hand;
- a measured table (a :class:`~brdffit.MerlTable`, a :class:`~brdffit.RglTable`, any
  callable ``f(wi, wo)``), drawn as curves in the measured style;
- scattered :class:`~brdffit.Samples`, drawn as points.

Data files other than fit JSONs are read with :func:`brdffit.load` first (the CLI does
it for its arguments): this package sits beside :mod:`brdffit.io`, not above it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from .._jit import filter_jit
from .._registry import model_from_dict
from .._samples import Samples
from ..fit import FitResult


@dataclass(frozen=True, eq=False)
class Source:
    """One thing to draw.

    Attributes:
        label: the legend entry.
        brdf: a callable ``f(wi, wo) -> (..., C)`` (model or table), or ``None`` for samples.
        samples: the scattered samples, or ``None``.
        fit: the :class:`~brdffit.FitResult` a fitted model came from, or ``None``.
        measured: a table or samples (data), not a model.
        material: the material's name where known (a file's stem), else ``""``.
    """

    label: str
    brdf: object = None
    samples: Samples | None = None
    fit: FitResult | None = None
    measured: bool = False
    material: str = ""

    @property
    def is_model(self) -> bool:
        return self.brdf is not None and not self.measured


def _stem(path) -> str:
    return os.path.splitext(os.path.basename(os.fspath(path)))[0] if path else ""


def _is_model(obj) -> bool:
    return callable(getattr(obj, "parameters", None)) and callable(getattr(obj, "values", None))


def _from_fit(fit: FitResult, stem: str = "") -> Source:
    material = _stem(fit.source.get("path", "")) if isinstance(fit.source, dict) else ""
    return Source(f"{fit.model.name} fit", brdf=fit.model, fit=fit, material=material or stem)


def as_source(obj, label: str | None = None) -> Source:
    """The :class:`Source` of one argument of a view (see the module docstring)."""
    if isinstance(obj, Source):
        src = obj
    elif isinstance(obj, FitResult):
        src = _from_fit(obj)
    elif isinstance(obj, str | os.PathLike):
        path = os.fspath(obj)
        if not path.lower().endswith(".json"):
            raise ValueError(
                f"{path}: the plot functions read fit JSONs only; read data with "
                "brdffit.load(path) (table=True for MERL and RGL files) and pass the result."
            )
        src = _from_fit(FitResult.from_json(path), _stem(path))
    elif isinstance(obj, dict):
        if "stderr" in obj:
            src = _from_fit(FitResult.from_dict(obj))
        else:
            model = model_from_dict(obj)
            src = Source(model.name, brdf=model)
    elif isinstance(obj, Samples):
        # a file's stem names the material; a synthetic source string does not
        material = "" if obj.meta.format == "synthetic" else _stem(obj.meta.source)
        src = Source("measured", samples=obj, measured=True, material=material)
    elif _is_model(obj):
        src = Source(getattr(obj, "name", type(obj).__name__), brdf=obj)
    elif callable(obj):
        src = Source(
            f"measured ({getattr(obj, 'name', type(obj).__name__)})", brdf=obj, measured=True
        )
    else:
        raise ValueError(
            "a plot source must be a model, a FitResult, a fit JSON path, a measured table "
            f"or Samples, got {type(obj).__name__}."
        )
    if label is not None:
        src = Source(label, src.brdf, src.samples, src.fit, src.measured, src.material)
    return src


def as_sources(sources, labels=None) -> list[Source]:
    """:func:`as_source` of each of ``sources``; ``labels`` (a sequence) overrides the legend."""
    if not sources:
        raise ValueError("a plot needs at least one source (a model, fit, table or Samples).")
    if labels is not None and len(labels) != len(sources):
        raise ValueError(f"{len(labels)} labels for {len(sources)} sources.")
    return [as_source(s, None if labels is None else labels[k]) for k, s in enumerate(sources)]


#: Evaluations run in chunks of at most this many direction pairs.
_CHUNK = 1 << 16


@filter_jit
def _call(brdf, wi, wo):
    return brdf(wi, wo)


def evaluate(brdf, wi, wo) -> np.ndarray:
    """``f(wi, wo)`` as float64 numpy ``(..., C)``, computed in JAX's default float.

    Jitted, with the batch padded to a power of two (at least 1024): the views evaluate
    many differently sized grids, and a few padded sizes compile once each where eager
    evaluation would compile every operation again for every size.
    """
    dtype = jnp.result_type(float)
    wi, wo = np.broadcast_arrays(np.asarray(wi, dtype), np.asarray(wo, dtype))
    shape = wi.shape[:-1]
    wi, wo = wi.reshape(-1, 3), wo.reshape(-1, 3)
    n = wi.shape[0]
    size = min(_CHUNK, max(1024, 1 << max(n - 1, 1).bit_length()))
    out = []
    for start in range(0, max(n, 1), size):
        a, b = wi[start : start + size], wo[start : start + size]
        pad = size - a.shape[0]
        if pad:  # the normal, a valid direction, fills the padding
            up = np.broadcast_to(np.asarray([0.0, 0.0, 1.0], dtype), (pad, 3))
            a, b = np.concatenate([a, up]), np.concatenate([b, up])
        out.append(np.asarray(_call(brdf, a, b), np.float64)[: size - pad])
    f = np.concatenate(out)[:n]
    return f.reshape(shape + f.shape[-1:])


def channels_of(sources: list[Source], n_channels: int) -> tuple:
    """The channel names a view labels its ``n_channels`` with: the data's, else the fit's."""
    for s in sources:
        if s.samples is not None and len(s.samples.channels) == n_channels:
            return tuple(s.samples.channels)
    for s in sources:
        if s.fit is not None and len(s.fit.channels) == n_channels:
            return tuple(s.fit.channels)
    if n_channels == 3:
        return ("r", "g", "b")
    return ("f",) if n_channels == 1 else tuple(str(k) for k in range(n_channels))


def broadcast_channels(f: np.ndarray, n_channels: int) -> np.ndarray:
    """A grey model's ``(..., 1)`` values repeated to ``n_channels``; others unchanged."""
    if f.shape[-1] == n_channels:
        return f
    if f.shape[-1] == 1:
        return np.repeat(f, n_channels, axis=-1)
    raise ValueError(f"sources disagree on the channel count: {f.shape[-1]} and {n_channels}.")


def n_channels_of(sources: list[Source], probe) -> int:
    """The largest channel count among the sources (a model's from one evaluation at ``probe``)."""
    counts = []
    for s in sources:
        if s.samples is not None:
            counts.append(s.samples.n_channels)
        if s.brdf is not None:
            counts.append(evaluate(s.brdf, *probe).shape[-1])
    return max(counts)


def material_of(sources: list[Source]) -> str:
    """The first material name among the sources (data first), else ``""``."""
    for s in sorted(sources, key=lambda s: not s.measured):
        if s.material:
            return s.material
    return ""


def describe(sources: list[Source]) -> str:
    """``"cook-torrance fit vs measured"``: the sources' labels, for a title."""
    return " vs ".join(dict.fromkeys(s.label for s in sources))


__all__ = [
    "Source",
    "as_source",
    "as_sources",
    "broadcast_channels",
    "channels_of",
    "describe",
    "evaluate",
    "material_of",
    "n_channels_of",
]
