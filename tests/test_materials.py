"""The shipped material table: complete, up to date, and physically right."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import assert_allclose

import brdffit as bf
from brdffit._materials import build_table, reflectance_to_srgb

ISSUE_NAMES = [
    "gold", "silver", "copper", "aluminium", "iron", "titanium", "chromium", "nickel",
    "platinum", "tungsten", "brass", "water", "bk7", "fused-silica", "pmma",
    "polycarbonate", "polystyrene", "tio2", "diamond",
]  # fmt: skip


def test_table_has_every_name_of_the_issue():
    names = bf.materials()
    assert len(ISSUE_NAMES) == 19
    for name in ISSUE_NAMES:
        assert name in names
        mat = bf.material(name)
        assert mat.f0.shape == (3,) and mat.eta.shape == (3,)
        assert mat.n.shape == (3,) and mat.k.shape == (3,)
        assert np.all(mat.n > 0) and np.all(mat.k >= 0)
        assert mat.source


def test_shipped_csv_equals_build_table():
    # The shipped CSV is written with 9 significant digits. (n, k) is the minimiser of a
    # smooth cost, found by comparing costs that near it differ by rounding: it is fixed
    # only to about sqrt(eps) = 1.5e-8 of float64, and moves that much with numpy's kernels.
    rebuilt = {m.name: m for m in build_table()}
    assert sorted(rebuilt) == sorted(bf.materials())
    for name, m in rebuilt.items():
        shipped = bf.material(name)
        assert_allclose(shipped.f0, m.f0, rtol=1e-8, err_msg=name)
        assert_allclose(shipped.eta, m.eta, rtol=1e-8, err_msg=name)
        assert_allclose(shipped.f0_unclipped, m.f0_unclipped, rtol=1e-8, err_msg=name)
        assert_allclose(shipped.n, m.n, rtol=1e-7, err_msg=name)
        assert_allclose(shipped.k, m.k, rtol=1e-7, atol=1e-12, err_msg=name)
        assert shipped.source == m.source


def test_bk7_f0_from_its_index():
    # N-BK7 n_d = 1.5168 (SCHOTT datasheet, 587.6 nm): F0 = (0.5168 / 2.5168)^2 = 0.04216
    f0 = ((1.5168 - 1) / (1.5168 + 1)) ** 2
    # 1%: the table integrates F0 over the spectrum (weighted by the green primary),
    # not at the single d line
    assert_allclose(bf.material("bk7").f0[1], f0, rtol=0.01)


def test_water_f0():
    # n = 1.333: F0 = (0.333 / 2.333)^2 = 0.0204
    # 3%: dispersion of water across the visible
    assert_allclose(bf.material("water").f0, np.full(3, 0.0204), rtol=0.03)


def test_metal_colours():
    assert np.all(bf.material("aluminium").f0 > 0.85)
    gold = bf.material("gold").f0
    assert gold[0] > gold[1] > gold[2]
    copper = bf.material("copper").f0
    assert copper[0] > copper[2]
    silver = bf.material("silver").f0
    assert np.all(silver > 0.95) and np.ptp(silver) < 0.02  # nearly neutral


def test_gold_red_is_clipped_and_kept():
    gold = bf.material("gold")
    assert gold.f0_unclipped[0] > 1.0  # out of the sRGB gamut
    assert gold.f0[0] <= 0.995
    assert_allclose(gold.f0[1:], gold.f0_unclipped[1:])


def test_dielectrics_are_nearly_grey_and_small():
    for name in ("bk7", "fused-silica", "pmma", "polycarbonate", "polystyrene", "water"):
        f0 = bf.material(name).f0
        assert np.all((0.015 < f0) & (f0 < 0.06)), name
    # diamond n = 2.42: F0 = (1.42 / 3.42)^2 = 0.1724
    # 2%: dispersion across the visible
    assert_allclose(bf.material("diamond").f0[1], (1.42 / 3.42) ** 2, rtol=0.02)


def test_constant_spectrum_maps_to_white():
    wl = np.arange(360.0, 831.0, 10.0)
    assert_allclose(reflectance_to_srgb(wl, np.ones_like(wl)), np.ones(3), rtol=1e-12)
    half = reflectance_to_srgb(wl, np.full((2, wl.size), 0.5))
    assert half.shape == (2, 3)
    assert_allclose(half, np.full((2, 3), 0.5), rtol=1e-12)


def test_red_spectrum_is_red():
    wl = np.arange(380.0, 781.0, 5.0)
    rgb = reflectance_to_srgb(wl, (wl > 600).astype(float))
    assert rgb[0] > 0.5 and rgb[2] < 0.1


def test_eta_round_trip():
    for name in bf.materials():
        mat = bf.material(name)
        s = np.sqrt(mat.f0)
        assert_allclose(mat.eta, (1 + s) / (1 - s), rtol=1e-7, err_msg=name)  # 9 digits stored
        assert_allclose(bf.f0_from_eta(mat.eta), mat.f0, rtol=1e-7, err_msg=name)


def test_eta_drives_fresnel_to_f0():
    # Cook & Torrance's trick: the dielectric F at normal incidence gives back F0.
    mat = bf.material("copper")
    assert_allclose(bf.fresnel_dielectric(1.0, mat.eta), mat.f0, rtol=1e-7)


def test_aliases_and_case():
    assert bf.material("Aluminum").name == "aluminium"
    assert bf.material(" BK7 ").name == "bk7"


def test_unknown_name_lists_close_matches():
    with pytest.raises(ValueError, match=r"unknown material 'gol'.*'gold'"):
        bf.material("gol")
    with pytest.raises(ValueError, match=r"'coper'.*'copper'"):
        bf.material("coper")
    with pytest.raises(ValueError, match="Known:"):
        bf.material("unobtainium")


def test_f0_from_nk_formula():
    # A single wavelength with n = 0.2, k = 3.0 (a metal): F0 = (0.64 + 9)/(1.44 + 9)
    from brdffit._materials import f0_spectrum

    wl, f0 = f0_spectrum(np.array([[0.38, 0.2, 3.0], [0.78, 0.2, 3.0]]))
    assert_allclose(f0, np.full(wl.size, 9.64 / 10.44), rtol=1e-12)
    assert math.isclose(wl[0], 380.0) and math.isclose(wl[-1], 780.0)


# ---------------------------------------------------------------- complex index (n, k)

_ANGLES_DEG = np.array([0.0, 30.0, 45.0, 60.0, 70.0, 75.0, 80.0, 85.0, 89.0])
DIELECTRICS = ["water", "bk7", "fused-silica", "pmma", "polycarbonate", "polystyrene", "tio2",
               "diamond"]  # fmt: skip


def _fresnel_complex(c, n, k):
    """Unpolarised Fresnel reflectance by complex arithmetic (Snell's law, eta = n + ik)."""
    eta = np.asarray(n) + 1j * np.asarray(k)
    c = np.asarray(c, np.complex128)
    cos_t = np.sqrt(1 - (1 - c * c) / (eta * eta))
    rs = (c - eta * cos_t) / (c + eta * cos_t)
    rp = (eta * c - cos_t) / (eta * c + cos_t)
    return (np.abs(rs) ** 2 + np.abs(rp) ** 2) / 2


def _srgb_of_reflectances(wl_nm, values):
    """Linear sRGB of reflectance spectra (rows) under D65, white -> (1, 1, 1), via colour."""
    import colour

    shape = colour.SpectralShape(380, 780, 5)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape)
    d65 = colour.SDS_ILLUMINANTS["D65"].copy().align(shape)
    colourspace = colour.RGB_COLOURSPACES["sRGB"]
    white_xy = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]

    def rgb(v):
        sd = colour.SpectralDistribution(dict(zip(wl_nm, v, strict=True)))
        xyz = colour.sd_to_XYZ(sd, cmfs, d65, method="Integration") / 100
        return colour.XYZ_to_RGB(xyz, colourspace, illuminant=white_xy)

    white = rgb(np.ones(len(wl_nm)))
    return np.array([rgb(v) / white for v in values])


def _gold_target(mu):
    """Gold's spectrally integrated Fresnel curve per channel, from the raw page: (M, 3)."""
    from importlib import resources

    text = resources.files("brdffit").joinpath("data", "nk", "main__Au__McPeak.csv").read_text()
    rows = np.array([[float(x) for x in line.split(",")] for line in text.split()[1:]])
    wl = np.arange(380.0, 781.0, 5.0)
    n = np.interp(wl, rows[:, 0] * 1000, rows[:, 1])
    k = np.interp(wl, rows[:, 0] * 1000, rows[:, 2])
    spectral = _fresnel_complex(mu[:, None], n[None, :], k[None, :])
    return np.clip(_srgb_of_reflectances(wl, spectral), 0.0, 1.0)


def test_gold_nk_against_an_independent_reduction():
    # The documented reduction, redone with numpy and colour-science from the raw page:
    # per channel, along F0(n, k) = f0, the n that minimises the hemispherical
    # (2 mu dmu, 64-point Gauss-Legendre) error against the spectral curve.
    gold = bf.material("gold")
    x, w = np.polynomial.legendre.leggauss(64)
    mu, w = (x + 1) / 2, w / 2
    target = _gold_target(mu)
    for ch in range(3):
        f0 = gold.f0[ch]
        n_lo, n_hi = (1 - f0) / (1 + f0), (1 + math.sqrt(f0)) / (1 - math.sqrt(f0))
        n = np.geomspace(n_lo, n_hi, 20001)
        k = np.sqrt(np.maximum(0, (f0 * (n + 1) ** 2 - (n - 1) ** 2) / (1 - f0)))
        weight = (2 * mu * w)[:, None]
        cost = np.sum(
            weight * (_fresnel_complex(mu[:, None], n, k) - target[:, ch : ch + 1]) ** 2, 0
        )
        best = np.argmin(cost)
        mine = np.sum(
            2 * mu * w * (_fresnel_complex(mu, gold.n[ch], gold.k[ch]) - target[:, ch]) ** 2
        )
        # the table's pair is at least as good as the best of 20001 points of the curve ...
        assert mine <= cost[best] * (1 + 1e-6) + 1e-15, ch
        # ... and lies next to it (a grid step in log n is 6e-4)
        assert abs(math.log(gold.n[ch] / n[best])) < 1.5e-3, ch
        assert_allclose(gold.k[ch], k[best], rtol=2e-3)
        # F0 is the table's f0 (9 digits stored)
        assert_allclose(_fresnel_complex(1.0, gold.n[ch], gold.k[ch]), f0, rtol=1e-8)
    # the red channel lies outside sRGB: its curve, clipped, is met at the family's end
    assert_allclose(gold.n[0], (1 - 0.995) / 1.995, rtol=1e-8)
    assert gold.n[1] < 1 < gold.k[1] and gold.n[2] > gold.n[1]  # a metal; blue least metallic


def test_gold_curve_accuracy_as_documented():
    gold = bf.material("gold")
    mu = np.cos(np.radians(_ANGLES_DEG))
    target = _gold_target(mu)
    got = _fresnel_complex(mu[:, None], gold.n, gold.k)
    err = np.max(np.abs(got - target), axis=0)
    # module docstring: red 0.005 (clipped curve), green 0.0014, blue 0.0027
    assert np.all(err <= [0.00501, 0.0014, 0.0027]), err
    assert_allclose(got[0], gold.f0, rtol=1e-8)  # normal incidence


def test_every_material_curve_accuracy_as_documented():
    from brdffit._materials import SOURCES, nk_spectrum, read_nk

    mu = np.cos(np.radians(_ANGLES_DEG))
    metal_errors = []
    for name, (page, _) in SOURCES.items():
        wl, n, k = nk_spectrum(read_nk(page))
        spectral = _fresnel_complex(mu[:, None], n[None, :], k[None, :])
        target = np.clip(reflectance_to_srgb(wl, spectral), 0.0, 1.0)
        mat = bf.material(name)
        err = np.max(np.abs(_fresnel_complex(mu[:, None], mat.n, mat.k) - target), axis=0)
        if name in DIELECTRICS:
            assert np.all(err < 1.5e-5), (name, err)
        else:
            metal_errors.extend(err)
    metal_errors = np.array(metal_errors)
    assert metal_errors.size == 33
    assert np.sum(metal_errors <= 0.0014) == 25
    assert metal_errors.max() <= 0.0065


def test_dielectrics_have_their_eta_and_no_extinction():
    for name in DIELECTRICS:
        mat = bf.material(name)
        assert_allclose(mat.k, np.zeros(3), err_msg=name)
        assert_allclose(mat.n, mat.eta, rtol=1e-8, err_msg=name)
    assert np.all(bf.material("aluminium").k > 5)


def test_nk_per_channel_recovers_a_known_index():
    # A material with one (n, k) at every wavelength: its curve is that pair's curve,
    # so the reduction must give the pair back.
    from brdffit._materials import mu_nodes, nk_per_channel

    mu, _ = mu_nodes()
    n0 = np.array([0.2, 1.1, 2.9, 1.5])
    k0 = np.array([3.5, 2.0, 3.1, 0.0])
    f0 = ((n0 - 1) ** 2 + k0**2) / ((n0 + 1) ** 2 + k0**2)
    n, k = nk_per_channel(f0, _fresnel_complex(mu[None, :], n0[:, None], k0[:, None]))
    assert_allclose(n, n0, rtol=1e-6)
    assert_allclose(k, k0, rtol=1e-6, atol=1e-6)
