"""Fitted models as renderer materials: Mitsuba 3, pbrt-v4 and glTF 2.0.

``export(model, to)`` returns an :class:`Exported`: the renderer's description of the material
and how it differs from the model. Only a renderer definition with the model's own formula is
exact (``Exported.exact``); otherwise the material is the closest equivalent and the
:class:`Exported` says what differs and by how much, as the RMS difference of
``f cos theta_i cos theta_o`` over the hemisphere measured against a numpy transcription of
the renderer's definition (:mod:`brdffit.export._measure`). A model with no equivalent
raises ``ValueError`` naming the difference. The exact cases (REFERENCE §8):

- Mitsuba 3: Lambert (``diffuse``); a GGX or Beckmann lobe with separable Smith G (Walter's G1
  for Beckmann) and a dielectric or conductor F, e.g. ``ggx-conductor`` (``roughconductor``);
  Lambert plus such lobes whose largest weights add up to at most 1 (``blendbsdf``; past 1,
  the closest blend scales a term down).
- pbrt-v4: Lambert (``diffuse``); GGX lobes with the height-correlated G and a dielectric or
  conductor F whose weight is one value for every channel (``conductor``, ``mix``), per
  wavelength (pbrt upsamples RGB values to spectra).
- glTF: a GGX lobe with height-correlated G and Schlick F with ``ks = 1`` and no diffuse term
  (``metallic = 1``).
"""

from __future__ import annotations

import json

import numpy as np

from . import _gltf, _measure, _mitsuba, _pbrt
from ._lobes import Unsupported
from ._material import Exported, ExportWarning
from ._measure import Difference, difference

#: The export targets, for ``export(to=...)`` and ``brdffit export --to``.
TARGETS = ("mitsuba", "pbrt", "gltf")

#: Each target's candidate materials, ``[(material, differences), ...]``.
_BUILD = {
    "mitsuba": _mitsuba.candidates,
    "pbrt": _pbrt.candidates,
    "gltf": lambda model: [_gltf.document(model)],
}
_EVALUATE = {"mitsuba": _mitsuba.evaluate, "pbrt": _pbrt.evaluate, "gltf": _gltf.evaluate}
_NAMES = {"mitsuba": "Mitsuba 3", "pbrt": "pbrt-v4", "gltf": "glTF 2.0"}


def export(model, to: str) -> Exported:
    """The model as a material of the renderer ``to`` (one of :data:`TARGETS`).

    Where the renderer's material cannot hold the model exactly and there are several
    closest equivalents (the weights of a blend, for one), each is measured and the one
    with the smallest mean relative difference is returned. Raises ``ValueError`` for an
    unknown target, or when the renderer has no equivalent (the message names the
    difference).
    """
    if to not in TARGETS:
        raise ValueError(f"unknown export target {to!r}; known: {', '.join(TARGETS)}.")
    try:
        options = _BUILD[to](model)
    except Unsupported as err:
        raise ValueError(f"model {model.name!r} has no {_NAMES[to]} equivalent: {err}.") from None
    scored = []
    for material, diffs in options:  # one, or several approximations: keep the closest
        measured = measure(model, to, material)
        scored.append((float(np.mean(measured.relative)), material, diffs, measured))
    _, material, diffs, measured = min(scored, key=lambda t: t[0])
    notes = ()
    if to == "pbrt":
        notes = ("pbrt-v4 renders spectrally and turns rgb values into smooth spectra",)
    if not diffs and not measured.exact:  # the transcription disagrees: never claim exact
        diffs = ["the renderer's definition differs from the model's"]
    return Exported(to, material, tuple(diffs), measured, notes)


def measure(model, to: str, material, n: int = _measure.N_PAIRS) -> Difference:
    """The RMS difference of ``f ci co`` between ``model`` and the ``to`` material on ``n``
    pairs (:mod:`brdffit.export._measure`)."""
    wi, wo = _measure.pairs(n)
    cosines = (wi[:, 2] * wo[:, 2])[:, None]
    f_model = _measure.model_f(model, wi, wo)
    f_export = _EVALUATE[to](material, wi, wo, f_model.shape[-1])
    return difference(f_model * cosines, f_export * cosines)


def evaluate(exported: Exported, wi: np.ndarray, wo: np.ndarray, channels: int) -> np.ndarray:
    """``f`` of an export by the numpy transcription of its renderer's definition, ``(N, C)``
    (directions above the horizon, float64)."""
    return _EVALUATE[exported.target](exported.material, wi, wo, channels)


def to_mitsuba(model) -> dict:
    """The model's Mitsuba 3 BSDF as a ``mitsuba.load_dict`` dict.

    An approximate export warns (:class:`ExportWarning`) with the measured difference.
    """
    import warnings

    out = export(model, "mitsuba")
    if not out.exact:
        warnings.warn(out.warning(), ExportWarning, stacklevel=2)
    return out.material


def text(exported: Exported, fmt: str | None = None, title: str = "") -> str:
    """The file content: Mitsuba ``fmt="xml"`` (default) or ``"json"``; pbrt's lines; glTF
    JSON. ``title`` goes into a comment where the format has comments."""
    status = "exact" if exported.exact else "approximate: " + exported.warning()
    comment = f"{title} ({_NAMES[exported.target]}; {status})".strip()
    if exported.target == "mitsuba":
        if (fmt or "xml") == "xml":
            return _mitsuba.to_xml(exported.material, comment=comment)
        if fmt == "json":
            return _mitsuba.to_json(exported.material)
        raise ValueError(f"Mitsuba export format must be 'xml' or 'json', got {fmt!r}.")
    if fmt not in (None, "pbrt" if exported.target == "pbrt" else "json"):
        raise ValueError(f"{exported.target} export has one format, got {fmt!r}.")
    if exported.target == "pbrt":
        return _pbrt.to_text(exported.material, comment=comment)
    doc = dict(exported.material)
    doc["asset"] = {**doc["asset"], "extras": {"brdffit": comment}}
    return json.dumps(doc, indent=2) + "\n"


__all__ = [
    "TARGETS",
    "Difference",
    "ExportWarning",
    "Exported",
    "Unsupported",
    "difference",
    "evaluate",
    "export",
    "measure",
    "text",
    "to_mitsuba",
]
