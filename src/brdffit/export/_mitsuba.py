r"""Mitsuba 3 BSDFs: ``diffuse``, ``roughconductor`` and ``blendbsdf`` (REFERENCE §8.1).

Mitsuba's definitions, transcribed in :func:`evaluate` (``f``, without the cosine that
``bsdf.eval`` multiplies in):

- ``diffuse``: ``reflectance / pi``;
- ``roughconductor``: ``specular_reflectance F_cond(wo.h; eta, k) D G1(wi) G1(wo) /
  (4 ci co)`` with ``alpha`` clamped at ``1e-4``, GGX's exact G1 or Beckmann's rational
  (Walter et al. 2007) G1; ``k = 0`` is the dielectric F exactly;
- ``blendbsdf``: ``(1 - weight) f(bsdf_0) + weight f(bsdf_1)``.

A model's terms (:func:`~brdffit.export._lobes.parts`) ``t_j`` with largest channel weight
``m_j`` (``kd`` or ``ks``) become a blend with weights ``w_j = m_j / M`` (``M = sum m_j``)
and reflectances ``weight_j / w_j``, nested two at a time; reflectances must stay at most 1,
so ``M <= 1`` (a single term needs only its own weight at most 1). Lambert, and a GGX or
Beckmann lobe with separable Smith G (Walter's G1 for Beckmann) and a dielectric or conductor
F, are exact. ``roughplastic`` is not used: its diffuse term is Fresnel-weighted and
tabulated (REFERENCE §8.1), so it is further from every brdffit model than this blend (for
``GGX(kd=(0.5, 0.4, 0.3), ks=0.5, alpha=0.1, eta=1.5)``, measured with Mitsuba: 10-11% for
``roughplastic`` against 0.3-0.4% for the blend, whose only difference is G).
"""

from __future__ import annotations

import json

import numpy as np

from . import _measure as m
from ._lobes import Diffuse, Lobe, Unsupported, parts

#: Mitsuba clamps ``alpha`` at this value when a BSDF is built.
ALPHA_MIN = 1e-4


def _value(v: np.ndarray):
    """A float when every channel agrees, an ``rgb`` texture for three channels."""
    v = np.asarray(v, np.float64)
    if np.all(v == v[0]):
        return float(v[0])
    if v.shape[0] != 3:
        raise Unsupported(f"Mitsuba's rgb variants take 1 or 3 channels, the model has {len(v)}")
    return {"type": "rgb", "value": [float(x) for x in v]}


def _lobe(lobe: Lobe, reflectance: np.ndarray) -> tuple[dict, list[str]]:
    diffs = []
    distribution = lobe.distribution
    if distribution == "phong":
        diffs.append(
            "the Phong D (shininess 2/alpha^2 - 2) is exported as Mitsuba's Beckmann D of "
            "the same alpha"
        )
        distribution = "beckmann"
    if lobe.shadowing == "vcavity":
        diffs.append("the V-cavity G is exported as Mitsuba's separable Smith G")
    elif lobe.shadowing == "smith-height-correlated":
        diffs.append(
            "the height-correlated Smith G is exported as Mitsuba's separable G1(wi) G1(wo)"
        )
    if distribution == "beckmann" and lobe.g1 == "exact" and lobe.shadowing != "vcavity":
        diffs.append(
            "Beckmann's exact Smith G1 is exported as Mitsuba's rational (Walter et al.) G1"
        )
    if lobe.fresnel == "conductor":
        eta, k = lobe.eta, lobe.k
    elif lobe.fresnel == "dielectric":
        eta, k = lobe.eta, np.zeros_like(lobe.eta)  # k = 0: the dielectric F exactly
    else:
        diffs.append("Schlick's F is exported as the exact dielectric F of the same F0")
        eta, k = m.eta_from_f0(np.minimum(lobe.f0, 0.999)), np.zeros_like(lobe.f0)
    d = {
        "type": "roughconductor",
        "distribution": distribution,
        "alpha": float(max(lobe.alpha, ALPHA_MIN)),
        "eta": _value(eta),
        "k": _value(k),
    }
    if np.any(reflectance != 1.0):
        d["specular_reflectance"] = _value(reflectance)
    return d, diffs


def _weight(p) -> np.ndarray:
    return p.kd if isinstance(p, Diffuse) else p.scale


def _kind(p) -> str:
    return "diffuse term" if isinstance(p, Diffuse) else f"{p.distribution} lobe"


def _tree(ps, w: np.ndarray, scales: np.ndarray) -> tuple[dict, list[str]]:
    """The blend of the terms ``ps`` with weights ``w`` (adding up to 1), term ``j`` scaled
    by ``scales[j]``: its reflectance is ``scales[j] * weight_j / w[j]`` (at most 1)."""
    diffs: list[str] = []
    items = []
    for p, wj, sj in zip(ps, w, scales, strict=True):
        if wj <= 0.0:
            continue
        refl = np.minimum(sj * _weight(p) / wj, 1.0)  # at most 1: the rounding of w = m/M
        if isinstance(p, Diffuse):
            items.append((wj, {"type": "diffuse", "reflectance": _value(refl)}))
        else:
            d, di = _lobe(p, refl)
            items.append((wj, d))
            diffs += [x for x in di if x not in diffs]
    (acc, out), rest = items[0], items[1:]
    for wj, d in rest:
        acc += wj
        out = {"type": "blendbsdf", "weight": float(wj / acc), "bsdf_0": out, "bsdf_1": d}
    return out, diffs


def candidates(model) -> list[tuple[dict, list[str]]]:
    """``[(load_dict dict, differences), ...]``: the exact blend where the terms fit in one,
    else the candidates that :func:`brdffit.export.export` measures to pick the closest.

    A blend holds terms whose largest weights ``m_j`` add up to ``M <= 1``. Past that the
    candidates scale every term by ``1/M``, or one term ``j`` by ``(1 - sum of the others)
    / m_j`` (dropping it at 0) with the others exact. Raises :class:`Unsupported`.
    """
    ps, c = parts(model)
    if not ps:
        return [({"type": "diffuse", "reflectance": 0.0}, [])]
    peaks = np.array([float(np.max(_weight(p))) for p in ps])
    total = float(np.sum(peaks))
    ones = np.ones(len(ps))
    if len(ps) == 1 and peaks[0] <= 1.0:
        return [_tree(ps, ones, ones)]
    if len(ps) > 1 and total <= 1.0 + 1e-12:
        return [_tree(ps, peaks / total, ones)]
    why = (
        f"its weight reaches {total:.6g} > 1, more than Mitsuba's reflectances (at most 1) hold"
        if len(ps) == 1
        else f"its terms' largest weights (kd, ks) add up to {total:.6g} > 1, more than a "
        "blendbsdf of reflectances at most 1 holds"
    )
    d, diffs = _tree(ps, peaks / total, ones / total)
    out = [(d, [f"{why}: every term is scaled by 1/{total:.6g}", *diffs])]
    for j, p in enumerate(ps):
        others = total - peaks[j]
        if len(ps) == 1 or others > 1.0 + 1e-12:
            continue
        w = peaks.copy()
        w[j] = max(1.0 - others, 0.0)
        scales = ones.copy()
        scales[j] = w[j] / peaks[j]
        d, diffs = _tree(ps, w, scales)
        what = f"the {_kind(p)} is scaled by {scales[j]:.6g}" if w[j] > 0 else (
            f"the {_kind(p)} is left out"
        )
        out.append((d, [f"{why}: {what}", *diffs]))
    return out


def bsdf(model) -> tuple[dict, list[str]]:
    """``(load_dict dict, differences)``: the first of :func:`candidates` (``export`` picks
    the closest)."""
    return candidates(model)[0]


# -- Mitsuba's definitions, in numpy ---------------------------------------------------------


def _read(v, c: int) -> np.ndarray:
    if isinstance(v, dict):
        return np.broadcast_to(np.asarray(v["value"], np.float64), (c,))
    return np.full(c, float(v))


def evaluate(d: dict, wi: np.ndarray, wo: np.ndarray, c: int) -> np.ndarray:
    """``f`` of a Mitsuba BSDF dict written by :func:`bsdf`, ``(N, C)`` (pairs above the
    horizon, never opposite)."""
    kind = d["type"]
    if kind == "diffuse":
        return np.broadcast_to(_read(d.get("reflectance", 0.5), c) / np.pi, (wi.shape[0], c))
    if kind == "blendbsdf":
        w = float(d["weight"])
        return (1.0 - w) * evaluate(d["bsdf_0"], wi, wo, c) + w * evaluate(
            d["bsdf_1"], wi, wo, c
        )
    if kind == "roughconductor":
        alpha = max(float(d.get("alpha", 0.1)), ALPHA_MIN)
        ch, cd = m.half_vector(wi, wo)
        ci, co = wi[:, 2], wo[:, 2]
        if d.get("distribution", "beckmann") == "ggx":
            dist = m.d_ggx(ch, alpha)
            g = m.g1_ggx(ci, alpha) * m.g1_ggx(co, alpha)
        else:
            dist = m.d_beckmann(ch, alpha)
            g = m.g1_beckmann_walter(ci, alpha) * m.g1_beckmann_walter(co, alpha)
        fr = m.fresnel_conductor(cd, _read(d.get("eta", 0.0), c), _read(d.get("k", 1.0), c))
        spec = _read(d.get("specular_reflectance", 1.0), c)
        return spec * fr * (dist * g / (4.0 * ci * co))[:, None]
    raise ValueError(f"not a BSDF this module writes: {kind!r}")


# -- files -----------------------------------------------------------------------------------


def _fmt(x: float) -> str:
    return repr(float(x))


def _xml(d: dict, name: str | None, indent: int, lines: list[str], root_id: str | None) -> None:
    pad = "    " * indent
    attrs = f' type="{d["type"]}"'
    if name is not None:
        attrs += f' name="{name}"'
    if root_id is not None:
        attrs += f' id="{root_id}"'
    lines.append(f"{pad}<bsdf{attrs}>")
    for key, v in d.items():
        if key == "type":
            continue
        inner = pad + "    "
        if isinstance(v, dict) and v.get("type") == "rgb":
            vals = ", ".join(_fmt(x) for x in v["value"])
            lines.append(f'{inner}<rgb name="{key}" value="{vals}"/>')
        elif isinstance(v, dict):
            _xml(v, key, indent + 1, lines, None)
        elif isinstance(v, str):
            lines.append(f'{inner}<string name="{key}" value="{v}"/>')
        else:
            lines.append(f'{inner}<float name="{key}" value="{_fmt(v)}"/>')
    lines.append(f"{pad}</bsdf>")


def to_xml(d: dict, comment: str = "", id: str = "material") -> str:
    """A Mitsuba 3 scene-file ``<bsdf>`` element of a :func:`bsdf` dict (with ``id``)."""
    lines = []
    if comment:
        text = comment.replace("--", "- -")  # '--' may not appear inside an XML comment
        lines.append(f"<!-- {text} -->")
    _xml(d, None, 0, lines, id)
    return "\n".join(lines) + "\n"


def to_json(d: dict) -> str:
    """The :func:`bsdf` dict as JSON, for ``mitsuba.load_dict(json.load(fh))``."""
    return json.dumps(d, indent=2) + "\n"
