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
        assert mat.source


def test_shipped_csv_equals_build_table():
    # The shipped CSV is written with 9 significant digits.
    rebuilt = {m.name: m for m in build_table()}
    assert sorted(rebuilt) == sorted(bf.materials())
    for name, m in rebuilt.items():
        shipped = bf.material(name)
        assert_allclose(shipped.f0, m.f0, rtol=1e-8, err_msg=name)
        assert_allclose(shipped.eta, m.eta, rtol=1e-8, err_msg=name)
        assert_allclose(shipped.f0_unclipped, m.f0_unclipped, rtol=1e-8, err_msg=name)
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
