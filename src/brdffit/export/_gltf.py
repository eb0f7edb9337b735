r"""glTF 2.0 materials: ``pbrMetallicRoughness``, ``KHR_materials_ior``, ``KHR_materials_specular``.

glTF's definition (Appendix B; REFERENCE §8.3; the KHR_materials_specular implementation
section), transcribed in :func:`evaluate`, with ``w = (1 - |wo.h|)^5``, ``alpha = r^2``
(``r`` the roughness factor) and ``Vis = G2 / (4 ci co)`` of GGX's height-correlated G:

    f0d = ((ior - 1)/(ior + 1))^2 s c          F90d = s          (s specularFactor, c its colour)
    F0 = mix(f0d, baseColor, metallic);        F90 = mix(F90d, 1, metallic)
    F = F0 + (F90 - F0) w
    f = F Vis D + (1 - metallic) (1 - (f0d + (F90d - f0d) w)) baseColor / pi

The conversion from a Lambert plus one GGX lobe ``kd/pi + ks F_b D G / (4 ci co)``:

- ``roughnessFactor = sqrt(alpha)`` (at most 1);
- no diffuse term and ``ks = 1``: ``metallic = 1``, ``baseColor = F0`` of the model's F; this
  is exact for Schlick F with the height-correlated G;
- otherwise ``metallic = 0``: ``s = max ks``, ``ior`` from ``f0d = max(ks F0)/s`` and the
  colour ``c = ks F0 / (s f0d)``, so that ``s c f0d = ks F0`` at normal incidence, and
  ``baseColor = kd / (1 - ks F0)`` (at most 1), so that the diffuse term matches at normal
  incidence. glTF weights its diffuse term by ``1 - F``, brdffit's does not: this export is
  never exact with a diffuse term, and the measured difference says by how much.
"""

from __future__ import annotations

import numpy as np

from . import _measure as m
from ._lobes import Diffuse, Lobe, Unsupported, parts

MATERIAL_NAME = "brdffit"


def _rgb(v: np.ndarray) -> list[float]:
    v = np.asarray(v, np.float64)
    if v.shape[0] == 1:
        v = np.repeat(v, 3)
    if v.shape[0] != 3:
        raise Unsupported(f"glTF's colours take 1 or 3 channels, the model has {len(v)}")
    return [float(x) for x in v]


def document(model) -> tuple[dict, list[str]]:
    """``(glTF document with one material, differences)``; raises :class:`Unsupported`."""
    ps, c = parts(model)
    kd = sum((p.kd for p in ps if isinstance(p, Diffuse)), np.zeros(c))
    lobes = [p for p in ps if isinstance(p, Lobe)]
    if len(lobes) > 1:
        raise Unsupported(f"glTF's material has one specular lobe, the model has {len(lobes)}")
    diffs: list[str] = []
    pbr: dict = {}
    ext: dict = {}
    if not lobes:  # a Lambertian: a dielectric with no specular reflection
        pbr = {"baseColorFactor": _rgb(kd) + [1.0], "metallicFactor": 0.0}
        ext["KHR_materials_specular"] = {"specularFactor": 0.0}
        return _wrap(pbr, ext), diffs
    lobe = lobes[0]
    if lobe.distribution != "ggx":
        raise Unsupported(
            f"glTF's D is GGX (Trowbridge-Reitz); the model's is {lobe.distribution.capitalize()}"
        )
    if lobe.shadowing == "vcavity":
        diffs.append("the V-cavity G is exported as glTF's height-correlated Smith G")
    elif lobe.shadowing == "smith-separable":
        diffs.append("the separable Smith G is exported as glTF's height-correlated Smith G")
    if lobe.fresnel != "schlick":
        diffs.append(f"the {lobe.fresnel} F is exported as glTF's Schlick F of the same F0")
    alpha = lobe.alpha
    if alpha > 1.0:
        diffs.append(f"alpha = {alpha:.4g} is clamped to glTF's largest, 1 (roughness 1)")
        alpha = 1.0
    f0 = np.clip(lobe.f0_value(), 0.0, 1.0)
    pbr["roughnessFactor"] = float(np.sqrt(alpha))
    ks = lobe.scale
    if not np.any(kd > 0.0) and np.all(ks == 1.0):
        pbr.update(baseColorFactor=_rgb(f0) + [1.0], metallicFactor=1.0)
        return _wrap(pbr, ext), diffs
    s = float(np.max(ks))
    if s > 1.0:
        diffs.append(f"ks = {s:.4g} is clamped to glTF's largest specularFactor, 1")
        s = 1.0
    if not np.all(ks == ks[0]):
        diffs.append("a per-channel ks scales glTF's F0 only, not its F90")
    spec0 = np.minimum(ks * f0, s)  # the model's normal-incidence specular reflectance
    f0d = float(np.max(spec0)) / s if s > 0 else 0.0
    f0d = min(f0d, 0.999)
    colour = spec0 / (s * f0d) if s * f0d > 0 else np.ones(c)
    ior = (1.0 + np.sqrt(f0d)) / (1.0 - np.sqrt(f0d))
    base = np.minimum(kd / (1.0 - spec0), 1.0)
    if np.any(kd > 0.0):
        diffs.append("glTF weights its diffuse term by 1 - F, brdffit's Lambert term is not")
    pbr.update(baseColorFactor=_rgb(base) + [1.0], metallicFactor=0.0)
    ext["KHR_materials_ior"] = {"ior": float(ior)}
    ext["KHR_materials_specular"] = {"specularFactor": s, "specularColorFactor": _rgb(colour)}
    return _wrap(pbr, ext), diffs


def _wrap(pbr: dict, ext: dict) -> dict:
    mat: dict = {"name": MATERIAL_NAME, "pbrMetallicRoughness": pbr}
    doc: dict = {"asset": {"version": "2.0", "generator": "brdffit export"}}
    if ext:
        mat["extensions"] = ext
        doc["extensionsUsed"] = sorted(ext)
    doc["materials"] = [mat]
    return doc


# -- glTF's definition, in numpy -------------------------------------------------------------


def evaluate(doc: dict, wi: np.ndarray, wo: np.ndarray, c: int) -> np.ndarray:
    """``f`` of the document's first material, ``(N, C)`` (a 1-channel model: red)."""
    mat = doc["materials"][0]
    pbr = mat.get("pbrMetallicRoughness", {})
    ext = mat.get("extensions", {})
    base = np.asarray(pbr.get("baseColorFactor", [1.0, 1.0, 1.0, 1.0])[:3], np.float64)[:c]
    metallic = float(pbr.get("metallicFactor", 1.0))
    r = float(pbr.get("roughnessFactor", 1.0))
    ior = float(ext.get("KHR_materials_ior", {}).get("ior", 1.5))
    spec = ext.get("KHR_materials_specular", {})
    s = float(spec.get("specularFactor", 1.0))
    colour = np.asarray(spec.get("specularColorFactor", [1.0, 1.0, 1.0]), np.float64)[:c]
    alpha = r * r
    ch, cd = m.half_vector(wi, wo)
    ci, co = wi[:, 2], wo[:, 2]
    a2 = alpha * alpha
    vis = 0.5 / (co * np.sqrt(a2 + (1 - a2) * ci * ci) + ci * np.sqrt(a2 + (1 - a2) * co * co))
    d = m.d_ggx(ch, alpha)
    w = ((1.0 - np.abs(cd)) ** 5)[:, None]
    f0d = np.minimum(((ior - 1.0) / (ior + 1.0)) ** 2 * colour, 1.0) * s
    f90d = s
    f0 = (1.0 - metallic) * f0d + metallic * base
    f90 = (1.0 - metallic) * f90d + metallic * 1.0
    fr = f0 + (f90 - f0) * w
    f_diel = f0d + (f90d - f0d) * w
    return fr * (vis * d)[:, None] + (1.0 - metallic) * (1.0 - f_diel) * base / np.pi
