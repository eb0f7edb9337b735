r"""pbrt-v4 materials: ``diffuse``, ``conductor`` and ``mix`` of them (REFERENCE §8.2).

pbrt-v4's definitions, transcribed in :func:`evaluate` (``f``, which in pbrt has no cosine):

- ``diffuse``: ``reflectance / pi``;
- ``conductor``: ``FrComplex(wo.h; eta + ik) D G / (4 ci co)``, Trowbridge-Reitz (GGX) D and
  the height-correlated Smith G, ``alpha = roughness`` with ``"bool remaproughness" false``
  (pbrt's default ``true`` would take ``alpha = sqrt(roughness)``); ``alpha < 1e-3`` is a
  mirror; ``k = 0`` is the dielectric F;
- ``mix``: ``materials[1]`` with probability ``amount``, else ``materials[0]``, chosen per
  shading point, so ``f = (1 - amount) f_0 + amount f_1`` in expectation.

A lobe's weight ``ks`` (one value for every channel: a conductor has no scale) becomes its
``mix`` amount, the diffuse term takes the rest with ``reflectance = kd / (1 - sum ks)``.
``coateddiffuse`` is not used: pbrt evaluates it by a random walk, with no closed form to
compare against, and ``dielectric`` transmits. pbrt renders spectrally: an ``rgb`` value is
turned into a smooth spectrum (RGBAlbedoSpectrum / RGBUnboundedSpectrum), so its RGB image
returns per-channel values only approximately; :func:`evaluate` is per channel.
"""

from __future__ import annotations

import numpy as np

from . import _measure as m
from ._lobes import Diffuse, Lobe, Unsupported, parts

#: pbrt-v4 treats ``alpha`` below this as a perfect mirror (``EffectivelySmooth``).
ALPHA_SMOOTH = 1e-3


def _rgb(v: np.ndarray) -> list[float]:
    v = np.asarray(v, np.float64)
    if v.shape[0] == 1:
        v = np.repeat(v, 3)
    if v.shape[0] != 3:
        raise Unsupported(f"pbrt's rgb values take 1 or 3 channels, the model has {len(v)}")
    return [float(x) for x in v]


def _conductor(lobe: Lobe) -> tuple[dict, list[str]]:
    if lobe.distribution != "ggx":
        raise Unsupported(
            f"pbrt-v4's only microfacet distribution is Trowbridge-Reitz (GGX); the model's "
            f"is {lobe.distribution.capitalize()}"
        )
    if lobe.alpha < ALPHA_SMOOTH:
        raise Unsupported(f"alpha = {lobe.alpha:.3g} < 1e-3: pbrt-v4 renders it as a mirror")
    diffs = []
    if lobe.shadowing == "vcavity":
        diffs.append("the V-cavity G is exported as pbrt's height-correlated Smith G")
    elif lobe.shadowing == "smith-separable":
        diffs.append("the separable Smith G is exported as pbrt's height-correlated Smith G")
    if lobe.fresnel == "conductor":
        eta, k = lobe.eta, lobe.k
    elif lobe.fresnel == "dielectric":
        eta, k = lobe.eta, np.zeros_like(lobe.eta)
    else:
        diffs.append("Schlick's F is exported as the exact dielectric F of the same F0")
        eta, k = m.eta_from_f0(np.minimum(lobe.f0, 0.999)), np.zeros_like(lobe.f0)
    d = {
        "type": "conductor",
        "roughness": float(lobe.alpha),
        "remaproughness": False,
        "eta": _rgb(eta),
        "k": _rgb(k),
    }
    return d, diffs


def _mix(kd, lobes, amounts, w_diffuse: float, diffuse_scale: float) -> tuple[dict, list[str]]:
    """The mix of a diffuse term (weight ``w_diffuse``, ``diffuse_scale * kd`` in all) and the
    conductors (mix amounts ``amounts``), the weights adding up to 1."""
    diffs: list[str] = []
    items: list[tuple[float, dict]] = []
    if w_diffuse > 1e-12:
        refl = np.minimum(diffuse_scale * kd / w_diffuse, 1.0)  # at most 1: rounding
        items.append((w_diffuse, {"type": "diffuse", "reflectance": _rgb(refl)}))
    for lobe, a in zip(lobes, amounts, strict=True):
        d, di = _conductor(lobe)
        items.append((a, d))
        diffs += [x for x in di if x not in diffs]
    out, acc = items[0][1], items[0][0]
    for w, d in items[1:]:
        acc += w
        out = {"type": "mix", "amount": float(w / acc) if acc > 0 else 1.0, "materials": [out, d]}
    return out, diffs


def candidates(model) -> list[tuple[dict, list[str]]]:
    """``[(material tree, differences), ...]``: the exact mix where the weights fit in one,
    else the candidates that :func:`brdffit.export.export` measures to pick the closest
    (every term scaled by ``1 / (max kd + sum ks)``, or the diffuse term shrunk to the
    weight the lobes leave). Raises :class:`Unsupported`."""
    ps, c = parts(model)
    kd = sum((p.kd for p in ps if isinstance(p, Diffuse)), np.zeros(c))
    lobes = [p for p in ps if isinstance(p, Lobe)]
    amounts = []
    for lobe in lobes:
        if not np.all(lobe.scale == lobe.scale[0]):
            raise Unsupported(
                f"pbrt-v4's conductor has no scale, so a lobe's weight must be one mix amount "
                f"for every channel; ks = {[float(x) for x in lobe.scale]}"
            )
        amounts.append(float(lobe.scale[0]))
    lobes_total = sum(amounts)
    peak = float(np.max(kd))
    total = peak + lobes_total
    if not lobes:
        if peak <= 1.0:
            return [_mix(kd, [], [], 1.0, 1.0)]
        why = f"kd reaches {peak:.6g} > 1, more than pbrt's reflectance (at most 1) holds"
        return [(_mix(kd, [], [], 1.0, 1.0 / peak)[0], [f"{why}: it is scaled by 1/{peak:.6g}"])]
    if total <= 1.0 + 1e-12:
        return [_mix(kd, lobes, amounts, max(1.0 - lobes_total, 0.0), 1.0)]
    why = (
        f"the largest kd and the lobes' weights ks add up to {total:.6g} > 1, more than a "
        "pbrt mix holds"
    )
    d, diffs = _mix(kd, lobes, [a / total for a in amounts], peak / total, 1.0 / total)
    out = [(d, [f"{why}: every term is scaled by 1/{total:.6g}", *diffs])]
    if lobes_total <= 1.0 + 1e-12:
        rest = max(1.0 - lobes_total, 0.0)
        d, diffs = _mix(kd, lobes, amounts, rest, rest / peak)
        what = f"the diffuse term is scaled by {rest / peak:.6g}" if rest > 1e-12 else (
            "the diffuse term is left out"
        )
        out.append((d, [f"{why}: {what}", *diffs]))
    return out


def material(model) -> tuple[dict, list[str]]:
    """``(material tree, differences)``: the first of :func:`candidates`."""
    return candidates(model)[0]


# -- pbrt's definitions, in numpy ------------------------------------------------------------


def evaluate(d: dict, wi: np.ndarray, wo: np.ndarray, c: int) -> np.ndarray:
    """``f`` of a material tree written by :func:`material`, ``(N, C)``; a 1-channel model
    is compared on pbrt's red channel."""
    kind = d["type"]
    if kind == "diffuse":
        refl = np.asarray(d["reflectance"], np.float64)[:c]
        return np.broadcast_to(refl / np.pi, (wi.shape[0], c))
    if kind == "mix":
        a = float(d["amount"])
        f0, f1 = (evaluate(x, wi, wo, c) for x in d["materials"])
        return (1.0 - a) * f0 + a * f1
    if kind == "conductor":
        alpha = float(d["roughness"])
        if d.get("remaproughness", True):
            alpha = np.sqrt(alpha)
        ch, cd = m.half_vector(wi, wo)
        ci, co = wi[:, 2], wo[:, 2]
        dist = m.d_ggx(ch, alpha)
        g = 1.0 / (1.0 + m.lambda_ggx(ci, alpha) + m.lambda_ggx(co, alpha))  # height-correlated
        eta = np.asarray(d["eta"], np.float64)[:c]
        k = np.asarray(d["k"], np.float64)[:c]
        return m.fresnel_conductor(cd, eta, k) * (dist * g / (4.0 * ci * co))[:, None]
    raise ValueError(f"not a material this module writes: {kind!r}")


# -- the scene-file text ---------------------------------------------------------------------


def _params(d: dict) -> str:
    kind = d["type"]
    if kind == "diffuse":
        return f'"rgb reflectance" [ {_nums(d["reflectance"])} ]'
    return (
        f'"float roughness" {d["roughness"]!r} "bool remaproughness" false '
        f'"rgb eta" [ {_nums(d["eta"])} ] "rgb k" [ {_nums(d["k"])} ]'
    )


def _nums(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def to_text(d: dict, comment: str = "", name: str = "brdffit") -> str:
    """pbrt-v4 scene-file lines: one ``Material`` line, or named materials and a ``mix``."""
    lines = [f"# {line}" for line in comment.splitlines()]
    lines.append(
        '# "float roughness" is the GGX alpha, with "bool remaproughness" false; with pbrt\'s '
        'default (true) pbrt takes alpha = sqrt(roughness), so write roughness = alpha^2.'
    )
    if d["type"] != "mix":
        lines.append(f'Material "{d["type"]}" {_params(d)}')
        return "\n".join(lines) + "\n"
    counter = [0]

    def emit(node: dict) -> str:
        if node["type"] == "mix":
            a, b = (emit(x) for x in node["materials"])
            counter[0] += 1
            label = f"{name}-mix{counter[0]}"
            lines.append(
                f'MakeNamedMaterial "{label}" "string type" "mix" '
                f'"string materials" [ "{a}" "{b}" ] "float amount" {node["amount"]!r}'
            )
            return label
        counter[0] += 1
        label = f"{name}-{node['type']}{counter[0]}"
        lines.append(f'MakeNamedMaterial "{label}" "string type" "{node["type"]}" {_params(node)}')
        return label

    top = emit(d)
    lines.append(f'NamedMaterial "{top}"')
    return "\n".join(lines) + "\n"
