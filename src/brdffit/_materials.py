"""Named real materials: per-channel F0, eta and complex index (n, k) from tabulated indices.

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
7. A per-channel complex index ``(n, k)`` for :func:`~brdffit._terms.fresnel_conductor`
   (:func:`nk_per_channel`):

   - **The target** is each channel's spectrally integrated Fresnel curve: the
     exact spectral ``F(mu; n(lambda), k(lambda))`` at ``mu = cos theta``, taken
     through steps 2-4 like F0 and clipped to ``[0, 1]``, at 64 Gauss-Legendre
     nodes in ``mu``.
   - **The reduction.** Per channel, ``(n, k)`` is the point of the curve of
     constant normal-incidence reflectance ``F0(n, k) = f0`` (``k`` from ``n``,
     ``n`` between Gulbrandsen's ``n_min = (1-f0)/(1+f0)`` and the dielectric
     ``n_max = (1+sqrt f0)/(1-sqrt f0)``) that minimises the hemispherical error
     ``int_0^1 (F(mu; n, k) - F_c(mu))^2 2 mu dmu``: a 1-D search, on a grid of
     ``log n`` refined by golden sections.
   - **Why.** ``F(1) = f0`` exactly keeps ``f0``, ``eta`` and ``(n, k)`` in
     agreement at normal incidence, so that a conductor lobe differs from Cook and
     Torrance's ``eta`` only in its angular shape, which the second condition fits
     in the measure that weights ``F`` as it enters the albedo under uniform light.
     A linear reduction of the ``n`` and ``k`` spectra with the sRGB matching
     functions (what Mitsuba 3 does in its RGB variants) was measured and rejected:
     the red channel's matching function is negative over 440-540 nm, which gives
     copper a red ``n`` of -0.13; with the positive part of the weights alone,
     gold's red curve falls up to 0.09 below the spectral one.
   - **Dielectrics** (a page whose ``k`` stays below ``DIELECTRIC_K = 1e-6`` over
     380-780 nm) get ``n = eta, k = 0``. The search would return ``k`` of 1e-3 to
     2e-2 there, fitting the dispersion within a channel: it lowers the RMS error
     above from at most 4e-6 to 1e-6.
   - **Accuracy**, the largest ``|fresnel_conductor(mu, n, k) - F_c(mu)|`` at 0, 30,
     45, 60, 70, 75, 80, 85 and 89 degrees (tested): below 1.5e-5 for the 8
     dielectrics; for the 33 metal channels at most 0.0014 on 25 of them, and 0.0016
     to 0.0039 on tungsten's three, platinum's blue and gold's blue, 0.0065 on
     brass's red. Gold's and copper's red lie outside sRGB (step 5): clipped, their
     red curve is flat at 0.995-1, met within 0.005 only at the end of the family,
     ``n = n_min = 0.0025, k = 1.00``, a nearly perfect reflector. Those two red pairs
     are an artefact of the gamut, not gold's or copper's index at any wavelength
     (gold at 610 nm: n = 0.17, k = 3.4), and they miss the unclipped curve (1.053
     at normal incidence for gold) by 0.058.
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


#: A page whose ``k`` stays below this over 380-780 nm is a dielectric (step 7: ``k = 0``).
DIELECTRIC_K = 1e-6

#: Gauss-Legendre nodes in ``mu = cos theta`` for the Fresnel curves of step 7.
_MU_NODES = 64

#: Step 7's search: grid points in ``log n``, then golden-section steps around the best.
_N_GRID = 1001
_GOLDEN_STEPS = 60


@dataclass(frozen=True)
class Material:
    """A named material, per channel (linear sRGB r, g, b).

    Attributes:
        name: the key :func:`material` accepts.
        f0: normal-incidence reflectance, clipped to ``[0, F0_MAX]``.
        eta: real index with ``f0_from_eta(eta) = f0`` (Cook & Torrance's trick).
        source: the publication of the spectral data.
        f0_unclipped: ``f0`` before clipping (above 1 outside the sRGB gamut).
        n: real part of the complex index, with ``f0_from_nk(n, k) = f0``.
        k: extinction coefficient (0 for a dielectric). ``fresnel_conductor(c, n, k)``
            follows the spectrally integrated Fresnel curve (module docstring, step 7).
    """

    name: str
    f0: np.ndarray
    eta: np.ndarray
    source: str
    f0_unclipped: np.ndarray
    n: np.ndarray
    k: np.ndarray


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


def nk_spectrum(nk: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(wavelength_nm, n, k)`` on 380-780 nm in 5 nm steps, interpolated as in step 2."""
    lam_nm = nk[:, 0] * 1000.0
    order = np.argsort(lam_nm)
    n = np.interp(_WAVELENGTHS_NM, lam_nm[order], nk[order, 1])
    k = np.interp(_WAVELENGTHS_NM, lam_nm[order], nk[order, 2])
    return _WAVELENGTHS_NM, n, k


def mu_nodes() -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes ``mu`` in ``(0, 1)`` and weights of ``int_0^1 g(mu) dmu``."""
    x, w = np.polynomial.legendre.leggauss(_MU_NODES)
    return 0.5 * (x + 1.0), 0.5 * w


@functools.cache
def _fresnel_conductor_jit():
    import jax

    from ._terms import fresnel_conductor

    return jax.jit(fresnel_conductor)


def _fresnel64(c, n, k) -> np.ndarray:
    """:func:`~brdffit._terms.fresnel_conductor` in float64, compiled once per shape."""
    import jax

    with jax.enable_x64(True):
        args = (np.asarray(x, np.float64) for x in (c, n, k))
        return np.asarray(_fresnel_conductor_jit()(*args))


def fresnel_curve_srgb(wavelength_nm, n, k, mu) -> np.ndarray:
    """Spectrally integrated Fresnel curves: linear sRGB of ``F(mu; n(lambda), k(lambda))``.

    ``n`` and ``k`` have shape ``(..., W)`` at ``wavelength_nm``; ``mu`` has shape
    ``(M,)``. Returns ``(..., M, 3)``, the spectral reflectance at each ``mu``
    taken through :func:`reflectance_to_srgb` (steps 3-4), not clipped.
    """
    n, k = np.asarray(n, np.float64), np.asarray(k, np.float64)
    mu = np.asarray(mu, np.float64)
    spectral = _fresnel64(mu[:, None], n[..., None, :], k[..., None, :])
    return reflectance_to_srgb(wavelength_nm, spectral)


def _nk_on_f0_curve(f0: np.ndarray, log_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(n, k)`` with ``F0(n, k) = f0``: ``k^2 = (f0 (n+1)^2 - (n-1)^2)/(1 - f0)``."""
    n = np.exp(log_n)
    k2 = (f0 * (n + 1.0) ** 2 - (n - 1.0) ** 2) / (1.0 - f0)
    return n, np.sqrt(np.maximum(k2, 0.0))


def nk_per_channel(f0: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Step 7: per channel, the ``(n, k)`` of F0 ``f0`` whose Fresnel curve is nearest ``target``.

    Args:
        f0: normal-incidence reflectance per channel, shape ``(C,)``, in ``[0, 1)``.
        target: the Fresnel curve per channel at :func:`mu_nodes`, shape ``(C, M)``.

    Returns:
        ``(n, k)``, each ``(C,)``: the minimiser of ``sum_j w_j 2 mu_j (F(mu_j; n, k) -
        target_j)^2`` along the curve ``F0(n, k) = f0`` with ``n`` in
        ``[(1-f0)/(1+f0), (1+sqrt f0)/(1-sqrt f0)]``; ``n = 1, k = 0`` where ``f0 = 0``.
    """
    f0 = np.asarray(f0, np.float64)[:, None]
    mu, w = mu_nodes()
    weight = 2.0 * mu * w
    target = np.asarray(target, np.float64)
    lo = np.log((1.0 - f0) / (1.0 + f0))
    hi = np.log((1.0 + np.sqrt(f0)) / (1.0 - np.sqrt(f0)))

    def cost(log_n):  # (C, G) -> (C, G)
        n, k = _nk_on_f0_curve(f0, log_n)
        f = _fresnel64(mu, n[..., None], k[..., None])
        return np.sum(weight * (f - target[:, None, :]) ** 2, axis=-1)

    # a grid in log n (both ends included), then golden sections around the best node
    grid = lo + (hi - lo) * np.linspace(0.0, 1.0, _N_GRID)[None, :]
    costs = cost(grid)
    best = np.argmin(costs, axis=1)
    rows = np.arange(f0.shape[0])
    a = grid[rows, np.maximum(best - 1, 0)]
    b = grid[rows, np.minimum(best + 1, _N_GRID - 1)]
    inv_phi = (np.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = b - inv_phi * (b - a), a + inv_phi * (b - a)
    c1, c2 = cost(np.stack([x1, x2], 1)).T
    for _ in range(_GOLDEN_STEPS):
        left = c1 < c2  # the minimum lies in [a, x2]
        a, b = np.where(left, a, x1), np.where(left, x2, b)
        x1, x2 = b - inv_phi * (b - a), a + inv_phi * (b - a)
        c1, c2 = cost(np.stack([x1, x2], 1)).T
    refined = 0.5 * (a + b)
    # keep the grid's best node (an end of the range, e.g. a dielectric's k = 0) if it wins
    candidates = np.stack([refined, grid[rows, best]], 1)
    pick = np.argmin(cost(candidates), axis=1)
    n, k = _nk_on_f0_curve(f0[:, 0], candidates[rows, pick])
    flat = f0[:, 0] <= 0.0
    return np.where(flat, 1.0, n), np.where(flat, 0.0, k)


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

    spectra = [nk_spectrum(read_nk(page)) for page, _ in SOURCES.values()]
    f0_spectra = [f0_spectrum(read_nk(page))[1] for page, _ in SOURCES.values()]
    rgb = reflectance_to_srgb(_WAVELENGTHS_NM, np.stack(f0_spectra))
    mu, _ = mu_nodes()
    n_spec = np.stack([n for _, n, _ in spectra])
    k_spec = np.stack([k for _, _, k in spectra])
    curves = np.clip(fresnel_curve_srgb(_WAVELENGTHS_NM, n_spec, k_spec, mu), 0.0, 1.0)
    f0 = np.clip(rgb, 0.0, F0_MAX)
    # every channel of every material in one search: (materials * 3, M)
    n, k = nk_per_channel(f0.reshape(-1), np.swapaxes(curves, 1, 2).reshape(-1, mu.size))
    n, k = n.reshape(-1, 3), k.reshape(-1, 3)
    table = []
    for i, (name, (_, source)) in enumerate(SOURCES.items()):
        with jax.enable_x64(True):
            eta = np.asarray(eta_from_f0(np.asarray(f0[i], np.float64)), np.float64)
        if np.max(k_spec[i]) < DIELECTRIC_K:  # a dielectric: its own eta, k = 0
            n[i], k[i] = eta, 0.0
        table.append(Material(name, f0[i], eta, source, rgb[i], n[i], k[i]))
    return table


@functools.cache
def _table() -> dict[str, Material]:
    text = resources.files("brdffit").joinpath("data", "materials.csv").read_text()
    out = {}
    for row in csv.DictReader(line for line in text.splitlines() if not line.startswith("#")):
        f0, eta, raw, n, k = (
            np.array([float(row[f"{key}_{c}"]) for c in "rgb"])
            for key in ("f0", "eta", "raw", "n", "k")
        )
        out[row["name"]] = Material(row["name"], f0, eta, row["source"], raw, n, k)
    return out


def materials() -> list[str]:
    """Names accepted by :func:`material`."""
    return list(_table())


def material(name: str) -> Material:
    """The per-channel ``f0``, ``eta`` and ``(n, k)`` (linear sRGB r, g, b) of a named material.

    ``material("gold").n`` and ``.k`` are the complex index for a conductor Fresnel
    term; ``.eta`` the real index for the dielectric one (module docstring).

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
        "# brdffit material table: linear-sRGB F0 (clipped to [0, 0.995]), eta and the complex\n"
        "# index n + ik per channel (n, k: the conductor Fresnel closest to the spectral one).\n"
        "# Computed by brdffit._materials.build_table() from refractiveindex.info (CC0) pages\n"
        "# in data/nk/; see data/nk/SOURCE.md for each page's original publication.\n"
    )
    writer = csv.writer(buf, lineterminator="\n")
    keys = ("f0", "eta", "raw", "n", "k")
    writer.writerow(["name", *(f"{key}_{c}" for key in keys for c in "rgb"), "source"])
    for m in build_table():
        nums = [f"{x:.9g}" for x in (*m.f0, *m.eta, *m.f0_unclipped, *m.n, *m.k)]
        writer.writerow([m.name, *nums, m.source])
    with atomic_open(path, "w") as fh:
        fh.write(buf.getvalue())
