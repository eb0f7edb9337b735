"""The terms a model is made of, read from its lobes, parameters and options, and what
a cheaper model leaves out, said in words ("Schlick suffices", "the second lobe is not
needed")."""

from __future__ import annotations

import numpy as np

__all__ = ["dropped_terms", "model_terms"]

#: Parameters that make a lobe specular (a microfacet or empirical highlight).
_SPECULAR = frozenset({"ks", "rs", "alpha", "m", "shininess", "a"})


def model_terms(model) -> dict:
    """``{"diffuse", "rough_diffuse", "lobes", "fresnel", "eta_per_channel"}`` of a model.

    ``lobes`` counts specular lobes; ``fresnel`` is ``None``, ``"schlick"``, ``"full"``
    (the dielectric Fresnel equations) or ``"conductor"`` (complex index, ``eta`` and
    ``k`` per channel), the richest among the lobes.
    """
    rank = {None: 0, "schlick": 1, "full": 2, "conductor": 3}
    out = {"diffuse": False, "rough_diffuse": False, "lobes": 0, "fresnel": None,
           "eta_per_channel": False}  # fmt: skip
    for lobe in getattr(model, "lobes", (model,)):
        values = lobe.values()
        names = set(values)
        if names & {"kd", "rd"} and any(np.any(np.asarray(values[n]) != 0) for n in names
                                        & {"kd", "rd"}):  # fmt: skip
            out["diffuse"] = True
        if "sigma" in names:
            out["diffuse"] = out["rough_diffuse"] = True
        fresnel = getattr(lobe, "fresnel", None)
        if "k" in names and "eta" in names:
            fresnel = "conductor"
        elif fresnel == "dielectric" or (fresnel is None and names & {"eta", "ior"}):
            fresnel = "full"
        elif fresnel not in ("schlick", "conductor"):
            fresnel = None
        if names & _SPECULAR or fresnel == "conductor":
            out["lobes"] += 1
            if rank[fresnel] > rank[out["fresnel"]]:
                out["fresnel"] = fresnel
            for n in ("eta", "ior"):
                if n in names and fresnel != "conductor" and np.size(values[n]) > 1:
                    out["eta_per_channel"] = True
    return out


def dropped_terms(chosen: dict, richest: dict) -> list[str]:
    """What the ``chosen`` model's terms (:func:`model_terms`) leave out of ``richest``'s."""
    out = []
    if richest["diffuse"] and not chosen["diffuse"]:
        out.append("no diffuse term is needed")
    elif richest["rough_diffuse"] and not chosen["rough_diffuse"]:
        out.append("Lambertian diffuse suffices (no Oren-Nayar roughness)")
    if richest["lobes"] and not chosen["lobes"]:
        out.append("no specular lobe is needed")
        return out
    if richest["lobes"] >= 2 and chosen["lobes"] < 2:
        out.append("the second lobe is not needed")
    rf, cf = richest["fresnel"], chosen["fresnel"]
    if rf == "conductor" and cf != "conductor":
        out.append("a dielectric Fresnel suffices (no conductor k)")
    if rf in ("full", "conductor") and cf == "schlick":
        out.append("Schlick suffices")
    elif rf is not None and cf is None:
        out.append("no Fresnel term is needed")
    if richest["eta_per_channel"] and not chosen["eta_per_channel"] and cf in ("schlick", "full"):
        out.append("a shared eta suffices")
    return out


def union_terms(terms: list[dict]) -> dict:
    """The richest of each term over several models' :func:`model_terms`."""
    rank = {None: 0, "schlick": 1, "full": 2, "conductor": 3}
    out = {"diffuse": False, "rough_diffuse": False, "lobes": 0, "fresnel": None,
           "eta_per_channel": False}  # fmt: skip
    for t in terms:
        out["diffuse"] |= t["diffuse"]
        out["rough_diffuse"] |= t["rough_diffuse"]
        out["lobes"] = max(out["lobes"], t["lobes"])
        out["eta_per_channel"] |= t["eta_per_channel"]
        if rank[t["fresnel"]] > rank[out["fresnel"]]:
            out["fresnel"] = t["fresnel"]
    return out
