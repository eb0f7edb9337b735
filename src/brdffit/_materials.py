"""Named real materials: per-channel F0 and eta from tabulated complex indices.

The shipped table ``data/materials.csv`` is computed by :func:`build_table` from
the refractiveindex.info pages in ``data/nk/`` (CC0; see ``data/nk/SOURCE.md``):

1. ``F0(lambda) = ((n-1)^2 + k^2) / ((n+1)^2 + k^2)`` at each tabulated wavelength.
2. Linear interpolation onto 380-780 nm in 5 nm steps, holding the end values
   where a page stops short (Johnson & Christy pages are sparse; dielectric pages
   span exactly 380-780 nm).
3. colour-science: ``sd_to_XYZ`` of F0 as a reflectance under CIE D65 with the
   CIE 1931 2° observer, then ``XYZ_to_RGB`` into linear sRGB.
4. Division by the RGB of the constant spectrum 1, so that a perfect reflector
   maps to exactly (1, 1, 1) (the raw value differs from 1 by about 1e-4 through
   the D65 white-point rounding).
5. Saturated metals fall outside the sRGB gamut (gold's red F0 is 1.053 before
   this step), so F0 is clipped to ``[0, F0_MAX]`` with ``F0_MAX = 0.995``; the
   unclipped value is kept as ``f0_unclipped``.
6. ``eta = eta_from_f0(F0)`` per channel (Cook & Torrance's trick for metals).
"""

from __future__ import annotations

import csv
import difflib
import functools
from dataclasses import dataclass
from importlib import resources

import numpy as np

#: Material name -> (refractiveindex.info page file, description).
SOURCES: dict[str, tuple[str, str]] = {
    "gold": ("main__Au__McPeak.csv", "Au, McPeak et al. 2015"),
    "silver": ("main__Ag__McPeak.csv", "Ag, McPeak et al. 2015"),
    "copper": ("main__Cu__McPeak.csv", "Cu, McPeak et al. 2015"),
    "aluminium": ("main__Al__Rakic.csv", "Al, Rakić 1995"),
    "iron": ("main__Fe__Johnson.csv", "Fe, Johnson & Christy 1974"),
    "titanium": ("main__Ti__Johnson.csv", "Ti, Johnson & Christy 1974"),
    "chromium": ("main__Cr__Johnson.csv", "Cr, Johnson & Christy 1974"),
    "nickel": ("main__Ni__Johnson.csv", "Ni, Johnson & Christy 1974"),
    "platinum": ("main__Pt__Werner.csv", "Pt, Werner et al. 2009"),
    "tungsten": ("main__W__Werner.csv", "W, Werner et al. 2009"),
    "brass": ("3d__metals__brass.csv", "brass (Cu-Zn), Querry 1987"),
    "water": ("main__H2O__Hale.csv", "H2O, Hale & Querry 1973"),
    "bk7": ("popular_glass__BK7__SCHOTT.csv", "N-BK7, SCHOTT dispersion formula"),
    "fused-silica": ("main__SiO2__Malitson.csv", "SiO2, Malitson 1965"),
    "pmma": ("3d__plastics__pmma.csv", "PMMA"),
    "polycarbonate": ("organic__polycarbonate__Sultanova.csv", "PC, Sultanova et al. 2009"),
    "polystyrene": ("organic__polystyrene__Sultanova.csv", "PS, Sultanova et al. 2009"),
    "tio2": ("main__TiO2__Devore-o.csv", "TiO2 (ordinary ray), Devore 1951"),
    "diamond": ("3d__crystals__diamond.csv", "C (diamond)"),
}

#: Accepted alternative spellings.
ALIASES = {"aluminum": "aluminium", "silica": "fused-silica", "sio2": "fused-silica"}

_WAVELENGTHS_NM = np.arange(380.0, 781.0, 5.0)

#: Largest F0 kept per channel; above it ``eta_from_f0`` runs off to infinity.
F0_MAX = 0.995


@dataclass(frozen=True)
class Material:
    """A named material: per-channel (linear sRGB r, g, b) ``f0`` and ``eta``."""

    name: str
    f0: np.ndarray
    eta: np.ndarray
    source: str
    f0_unclipped: np.ndarray


def read_nk(filename: str) -> np.ndarray:
    """The ``wavelength_um, n, k`` table of one shipped page, shape ``(N, 3)``."""
    text = resources.files("brdffit").joinpath("data", "nk", filename).read_text()
    rows = list(csv.reader(text.splitlines()))
    return np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=np.float64)


def f0_spectrum(nk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(wavelength_nm, F0)`` on 380-780 nm in 5 nm steps from an ``(N, 3)`` n,k table."""
    lam_nm = nk[:, 0] * 1000.0
    n, k = nk[:, 1], nk[:, 2]
    f0 = ((n - 1.0) ** 2 + k**2) / ((n + 1.0) ** 2 + k**2)
    order = np.argsort(lam_nm)
    return _WAVELENGTHS_NM, np.interp(_WAVELENGTHS_NM, lam_nm[order], f0[order])


def reflectance_to_srgb(wavelength_nm: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Linear sRGB of reflectance spectra under D65 (CIE 1931 2°); constant 1 -> (1, 1, 1).

    ``values`` has shape ``(..., W)`` at the wavelengths ``wavelength_nm``; the
    result has shape ``(..., 3)``. Colour conversion is colour-science's.
    """
    import colour  # heavy import, kept off the package import path

    wavelength_nm = np.asarray(wavelength_nm, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    shape = colour.SpectralShape(380, 780, 5)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape)
    illuminant = colour.SDS_ILLUMINANTS["D65"].copy().align(shape)
    # Resample every spectrum onto the 5 nm grid, holding end values.
    grid = shape.wavelengths
    flat = values.reshape(-1, values.shape[-1])
    flat = np.stack([np.interp(grid, wavelength_nm, row) for row in flat])
    flat = np.vstack([flat, np.ones_like(grid)])  # the last row: perfect reflector
    msds = colour.MultiSpectralDistributions(flat.T, grid)
    xyz = colour.msds_to_XYZ(msds, cmfs, illuminant, method="Integration") / 100.0
    xyz = np.asarray(xyz).reshape(-1, 3)
    whitepoint = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    rgb = colour.XYZ_to_RGB(xyz, colour.RGB_COLOURSPACES["sRGB"], illuminant=whitepoint)
    rgb = rgb[:-1] / rgb[-1]
    return rgb.reshape(values.shape[:-1] + (3,))


def build_table() -> list[Material]:
    """Recompute every material from the shipped n,k pages (see the module docstring)."""
    import jax

    from ._terms import eta_from_f0

    spectra = [f0_spectrum(read_nk(page))[1] for page, _ in SOURCES.values()]
    rgb = reflectance_to_srgb(_WAVELENGTHS_NM, np.stack(spectra))
    table = []
    for (name, (_, source)), raw in zip(SOURCES.items(), rgb, strict=True):
        f0 = np.clip(raw, 0.0, F0_MAX)
        with jax.enable_x64(True):
            eta = np.asarray(eta_from_f0(np.asarray(f0, np.float64)), np.float64)
        table.append(Material(name, f0, eta, source, raw))
    return table


@functools.cache
def _table() -> dict[str, Material]:
    text = resources.files("brdffit").joinpath("data", "materials.csv").read_text()
    out = {}
    for row in csv.DictReader(line for line in text.splitlines() if not line.startswith("#")):
        f0, eta, raw = (
            np.array([float(row[f"{k}_{c}"]) for c in "rgb"]) for k in ("f0", "eta", "raw")
        )
        out[row["name"]] = Material(row["name"], f0, eta, row["source"], raw)
    return out


def materials() -> list[str]:
    """Names accepted by :func:`material`."""
    return list(_table())


def material(name: str) -> Material:
    """The per-channel ``f0`` and ``eta`` (linear sRGB r, g, b) of a named real material.

    Raises:
        ValueError: for an unknown name, listing the close matches.
    """
    key = ALIASES.get(name.strip().lower(), name.strip().lower())
    table = _table()
    if key not in table:
        close = difflib.get_close_matches(key, list(table) + list(ALIASES), n=4, cutoff=0.5)
        hint = f" Did you mean {', '.join(map(repr, close))}?" if close else ""
        raise ValueError(
            f"`material(name)`: unknown material {name!r}.{hint} Known: {', '.join(table)}."
        )
    return table[key]


def write_table(path) -> None:
    """Write :func:`build_table` as the shipped CSV (regenerates ``data/materials.csv``).

    ``python -c "from brdffit._materials import write_table as w; w('materials.csv')"``
    """
    import io

    from ._atomic import atomic_open

    buf = io.StringIO()
    buf.write(
        "# brdffit material table: linear-sRGB F0 (clipped to [0, 0.995]) and eta per channel.\n"
        "# Computed by brdffit._materials.build_table() from refractiveindex.info (CC0) pages\n"
        "# in data/nk/; see data/nk/SOURCE.md for each page's original publication.\n"
    )
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["name", *(f"{k}_{c}" for k in ("f0", "eta", "raw") for c in "rgb"), "source"])
    for m in build_table():
        nums = [f"{x:.9g}" for x in (*m.f0, *m.eta, *m.f0_unclipped)]
        writer.writerow([m.name, *nums, m.source])
    with atomic_open(path, "w") as fh:
        fh.write(buf.getvalue())
