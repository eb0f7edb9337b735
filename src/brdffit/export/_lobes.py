"""A model as renderer-neutral parts: a Lambertian term and microfacet lobes.

Every exporter reads a model through :func:`parts`, which knows the model classes by their
declared parameters and options (``kd``, ``ks``, ``distribution``, ...), not by name:

- :class:`Diffuse`: ``kd / pi``;
- :class:`Lobe`: ``scale F D G / (4 ci co)`` with the model's D, G, G1 and F options.

A model that is neither (Phong, Oren-Nayar with ``sigma > 0``, Ashikhmin-Shirley, ABC) raises
:class:`Unsupported` naming what no renderer here has.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class Unsupported(ValueError):
    """The model, or one of its lobes, has no equivalent in the target renderer."""


@dataclass(frozen=True)
class Diffuse:
    """``kd / pi`` per channel."""

    kd: np.ndarray  # (C,)


@dataclass(frozen=True)
class Lobe:
    """``scale F D G / (4 ci co)``; ``eta``, ``k`` and ``f0`` per channel where F uses them."""

    scale: np.ndarray  # (C,)
    distribution: str  # "ggx", "beckmann" or "phong"
    shadowing: str  # "vcavity", "smith-separable" or "smith-height-correlated"
    g1: str  # "exact" or "walter" (Beckmann and Phong only)
    fresnel: str  # "dielectric", "schlick" or "conductor"
    alpha: float
    eta: np.ndarray | None = None
    k: np.ndarray | None = None
    f0: np.ndarray | None = None

    def f0_value(self) -> np.ndarray:
        """The normal-incidence reflectance of F, per channel."""
        if self.fresnel == "schlick":
            return self.f0
        k = np.zeros_like(self.eta) if self.k is None else self.k
        return ((self.eta - 1.0) ** 2 + k * k) / ((self.eta + 1.0) ** 2 + k * k)


def _channels(values: dict[str, np.ndarray]) -> int:
    shapes = [np.shape(v) for v in values.values()]
    c = np.broadcast_shapes(*shapes) if shapes else ()
    return int(c[0]) if c else 1


def _vec(x, c: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(x, np.float64), (c,)).copy()


def parts(model) -> tuple[list, int]:
    """``(parts, C)``: the model as :class:`Diffuse` and :class:`Lobe` terms, C channels.

    Terms whose weights are 0 in every channel are dropped. Raises :class:`Unsupported`.
    """
    lobes = getattr(model, "lobes", None)
    if lobes is not None:  # a sum of lobes: the parts of each
        out, c = [], 1
        for lobe in lobes:
            p, cl = parts(lobe)
            out += p
            c = max(c, cl)
        if c > 1:
            out = [_broadcast(p, c) for p in out]
        return out, c
    values = model.values()
    c = _channels(values)
    options = model.options()
    name = model.name
    if name == "lambert":
        return _nonzero([Diffuse(_vec(values["kd"], c))]), c
    if name == "oren-nayar":
        if np.all(values["sigma"] == 0.0):  # sigma = 0 is Lambert exactly (REFERENCE §7.1)
            return _nonzero([Diffuse(_vec(values["kd"], c))]), c
        raise Unsupported(
            f"Oren-Nayar ({options.get('form', 'full')} form, sigma = {float(values['sigma']):g})"
            " has no equivalent: the renderer's diffuse BSDF is Lambert, which is Oren-Nayar "
            "only at sigma = 0"
        )
    if "distribution" not in options and not hasattr(type(model), "distribution"):
        raise Unsupported(
            f"model {name!r} has no equivalent: the exporters know Lambert and microfacet "
            "lobes (Cook-Torrance, GGX, ggx-conductor, microfacet) and sums of them"
        )
    return _nonzero(_microfacet_parts(model, values, c)), c


def _microfacet_parts(model, values, c: int) -> list:
    cls = type(model)
    distribution = getattr(model, "distribution", getattr(cls, "distribution", None))
    shadowing = getattr(model, "shadowing", getattr(cls, "shadowing", "vcavity"))
    g1 = getattr(model, "g1", getattr(cls, "g1", "exact"))
    fresnel = getattr(model, "fresnel", getattr(cls, "fresnel", "dielectric"))
    if "m" in values:  # Cook-Torrance's roughness is its Beckmann slope m
        alpha = float(values["m"])
    else:
        alpha = float(values["alpha"])
    eta = k = f0 = None
    if fresnel == "conductor":
        eta, k = _vec(values["eta"], c), _vec(values["k"], c)
    elif fresnel == "schlick":
        if "f0" in values:
            f0 = _vec(values["f0"], c)
        else:  # Cook-Torrance's Schlick option takes F0 from eta
            e = _vec(values["eta"], c)
            f0 = ((e - 1.0) / (e + 1.0)) ** 2
    else:
        eta = _vec(values["eta"], c)
    ks = values.get("ks")
    if ks is None:
        ks = 1.0
    kd = values.get("kd")
    if kd is None and getattr(model, "kd", None) is not None:  # derived (CoupledCookTorrance)
        kd = np.asarray(model.kd, np.float64)
    out = []
    if kd is not None:
        out.append(Diffuse(_vec(kd, c)))
    out.append(Lobe(_vec(ks, c), distribution, shadowing, g1, fresnel, alpha, eta, k, f0))
    return out


def _nonzero(ps: list) -> list:
    return [p for p in ps if np.any((p.kd if isinstance(p, Diffuse) else p.scale) != 0.0)]


def _broadcast(p, c: int):
    if isinstance(p, Diffuse):
        return Diffuse(_vec(p.kd, c))
    fields = {f: getattr(p, f) for f in ("scale", "eta", "k", "f0")}
    fields = {f: None if v is None else _vec(v, c) for f, v in fields.items()}
    return Lobe(
        distribution=p.distribution,
        shadowing=p.shadowing,
        g1=p.g1,
        fresnel=p.fresnel,
        alpha=p.alpha,
        **fields,
    )
