"""Published Cook-Torrance fits of 86 MERL materials (Ngan, Durand & Matusik 2005).

The bbm model is ``albedo/pi + albedo_s F_schlick(F0) D_beckmann(m) G / (pi cos_i cos_o)``
per channel. This package's Cook-Torrance is ``kd/pi + ks F D G / (4 cos_i cos_o)``, so
(REFERENCE §2):

- ``kd = albedo`` per channel;
- ``ks = (4/pi) albedo_s`` per channel;
- ``m = roughness``;
- ``eta = eta_from_f0(f0)`` (bbm's field named ``eta`` holds F0), shared by the channels.

With ``fresnel="schlick"`` the converted model reproduces the published one exactly;
``fresnel="dielectric"`` swaps in the full Fresnel term.
"""

from __future__ import annotations

import csv
import functools
from importlib import resources

import numpy as np

from ._models import CookTorrance
from ._terms import eta_from_f0


@functools.cache
def _rows() -> tuple[dict[str, str], ...]:
    text = resources.files("brdffit").joinpath("data", "ngan2005_cooktorrance.csv").read_text()
    return tuple(csv.DictReader(text.splitlines()))


def ngan2005(fresnel: str = "schlick") -> dict[str, CookTorrance]:
    """The 86 published Ngan 2005 fits as :class:`CookTorrance` models, by MERL name.

    Args:
        fresnel: ``"schlick"`` (the published model, default) or ``"dielectric"``.
    """
    out = {}
    for row in _rows():
        kd = np.array([float(row[f"diffuse_albedo_{c}"]) for c in "rgb"])
        albedo_s = np.array([float(row[f"specular_albedo_{c}"]) for c in "rgb"])
        f0 = float(row["f0"])
        out[row["material"]] = CookTorrance(
            kd=kd,
            ks=4.0 / np.pi * albedo_s,
            m=float(row["roughness"]),
            eta=eta_from_f0(np.float64(f0)),
            fresnel=fresnel,
        )
    return out
