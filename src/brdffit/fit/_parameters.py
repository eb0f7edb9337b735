"""Which parameters each model fits, and how a model is rebuilt from them.

A :class:`ModelSpec` is hashable (it is part of the key of the compiled solve):
the model name, its static constructor options, the channel count and the
:class:`~brdffit.fit._transform.ParamSpec` of every fitted coordinate. The
fitter never evaluates a formula itself: it builds the model object from the
physical parameters and calls it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from .._models import MODELS, AbstractBRDF, CookTorrance
from ._transform import ParamSpec, to_physical

#: Static constructor options of each model (only Cook-Torrance has any).
_OPTIONS = {"cook-torrance": ("distribution", "fresnel")}


def model_names() -> tuple[str, ...]:
    return tuple(MODELS)


@dataclass(frozen=True)
class ModelSpec:
    """The fitted parametrisation of one model.

    Attributes:
        name: key of :data:`brdffit._models.MODELS`.
        options: static constructor options as ``((key, value), ...)``.
        coupled: Cook-Torrance in the lecture's form ``kd = (1 - ks) F0``.
        n_channels: ``C``; per-channel parameters have shape ``(C,)``.
        params: the fitted coordinates, in solver order.
    """

    name: str
    options: tuple[tuple[str, str], ...]
    coupled: bool
    n_channels: int
    params: tuple[ParamSpec, ...]

    @staticmethod
    def make(
        name: str,
        options: dict,
        *,
        coupled: bool,
        eta_per_channel: bool,
        n_channels: int,
    ) -> ModelSpec:
        if name not in MODELS:
            allowed = " or ".join(repr(n) for n in MODELS)
            raise ValueError(f"`fit(model=...)` must be {allowed} or a model object, got {name!r}.")
        allowed_opts = _OPTIONS.get(name, ())
        unknown = sorted(set(options) - set(allowed_opts))
        if unknown:
            raise ValueError(
                f"`fit(model_options=...)`: {name!r} takes {list(allowed_opts) or 'no options'}, "
                f"got {unknown}."
            )
        if coupled and name != "cook-torrance":
            raise ValueError(f"`fit(coupled=True)` needs model='cook-torrance', got {name!r}.")
        if eta_per_channel and name != "cook-torrance":
            raise ValueError(
                f"`fit(eta_per_channel=True)` needs model='cook-torrance', got {name!r}."
            )
        if name == "lambert":
            params = (ParamSpec("kd", True, "positive"),)
        elif name in ("phong", "blinn-phong"):
            params = (
                ParamSpec("kd", True, "positive"),
                ParamSpec("ks", True, "positive"),
                ParamSpec("shininess", False, "positive"),
            )
        elif coupled:
            params = (
                ParamSpec("ks", True, "unit"),
                ParamSpec("m", False, "positive"),
                ParamSpec("eta", eta_per_channel, "above_one"),
            )
        else:
            params = (
                ParamSpec("kd", True, "positive"),
                ParamSpec("ks", True, "positive"),
                ParamSpec("m", False, "positive"),
                ParamSpec("eta", eta_per_channel, "above_one"),
            )
        if name == "cook-torrance":
            options = {"distribution": "beckmann", "fresnel": "dielectric", **options}
        opts = tuple((k, str(options[k])) for k in allowed_opts if k in options)
        return ModelSpec(name, opts, bool(coupled), int(n_channels), params)

    # -- names and shapes -----------------------------------------------------
    @property
    def fitted_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    @property
    def reported_names(self) -> tuple[str, ...]:
        """Physical parameters in results: the model's fields (``kd`` is derived when coupled)."""
        return ("kd",) + self.fitted_names if self.coupled else self.fitted_names

    def param(self, name: str) -> ParamSpec:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)

    def shape(self, name: str) -> tuple[int, ...]:
        if name == "kd" and self.coupled:
            return (self.n_channels,)
        return (self.n_channels,) if self.param(name).per_channel else ()

    @property
    def n_params(self) -> int:
        return sum(math.prod(self.shape(n)) for n in self.fitted_names)

    @property
    def option_dict(self) -> dict:
        return dict(self.options)

    # -- mapping ---------------------------------------------------------------
    def physical(self, u: dict, fixed: dict | None = None) -> dict:
        """Unconstrained ``u`` (free names) and physical ``fixed`` -> all reported parameters."""
        fixed = fixed or {}
        out = {
            p.name: fixed[p.name] if p.name in fixed else to_physical(p.kind, u[p.name])
            for p in self.params
        }
        if self.coupled:
            out["kd"] = self.build(out).kd
        return out

    def build(self, phys: dict) -> AbstractBRDF:
        """The model object from physical parameters (``kd`` ignored when coupled)."""
        if self.coupled:
            ks = jnp.broadcast_to(phys["ks"], (self.n_channels,))
            return CookTorrance.coupled(ks, phys["m"], phys["eta"], **self.option_dict)
        cls = MODELS[self.name]
        return cls(**{n: phys[n] for n in self.fitted_names}, **self.option_dict)


def model_values(model: AbstractBRDF) -> dict[str, np.ndarray]:
    """The parameter values of a model object, as host arrays, by field name."""
    names = {
        "lambert": ("kd",),
        "phong": ("kd", "ks", "shininess"),
        "blinn-phong": ("kd", "ks", "shininess"),
        "cook-torrance": ("kd", "ks", "m", "eta"),
    }[model.name]
    return {n: np.asarray(getattr(model, n), np.float64) for n in names}


def model_options(model: AbstractBRDF) -> dict[str, str]:
    """The static options of a model object (e.g. ``fresnel``)."""
    return {k: getattr(model, k) for k in _OPTIONS.get(model.name, ())}
