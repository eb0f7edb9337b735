"""Bad input raises ValueError naming the argument and what was received."""

from __future__ import annotations

import re

import numpy as np
import pytest

import brdffit as bf


def test_unknown_distribution():
    with pytest.raises(ValueError, match=r"distribution.*'beckmann' or 'phong'.*'ggz'"):
        bf.CookTorrance(0.1, 0.5, 0.3, 1.5, distribution="ggz")


def test_unknown_fresnel():
    with pytest.raises(ValueError, match=r"fresnel.*'dielectric' or 'schlick'.*'x'"):
        bf.CookTorrance(0.1, 0.5, 0.3, 1.5, fresnel="x")


def test_unknown_option_in_coupled():
    with pytest.raises(ValueError, match="distribution"):
        bf.CookTorrance.coupled(0.5, 0.3, 1.5, distribution="ggx")


@pytest.mark.parametrize("m", [0.0, -0.1, np.array(-1.0)])
def test_nonpositive_roughness(m):
    with pytest.raises(ValueError, match=r"CookTorrance\(m\).*> 0.*got"):
        bf.CookTorrance(0.1, 0.5, m, 1.5)


def test_nonpositive_eta():
    with pytest.raises(ValueError, match=r"CookTorrance\(eta\).*> 0.*-1"):
        bf.CookTorrance(0.1, 0.5, 0.3, np.array([1.5, -1.0, 2.0]))


@pytest.mark.parametrize(
    "make, api",
    [
        (lambda kd: bf.Lambert(kd), "Lambert"),
        (lambda kd: bf.Phong(kd, 0.5, 10.0), "Phong"),
        (lambda kd: bf.BlinnPhong(kd, 0.5, 10.0), "BlinnPhong"),
        (lambda kd: bf.CookTorrance(kd, 0.5, 0.3, 1.5), "CookTorrance"),
    ],
)
def test_negative_kd(make, api):
    with pytest.raises(ValueError, match=re.escape(f"{api}(kd)") + r".*>= 0.*-0\.2"):
        make(np.array([0.1, -0.2, 0.3]))


def test_negative_ks_and_shininess():
    with pytest.raises(ValueError, match=r"Phong\(ks\)"):
        bf.Phong(0.1, -0.5, 10.0)
    with pytest.raises(ValueError, match=r"BlinnPhong\(shininess\)"):
        bf.BlinnPhong(0.1, 0.5, -1.0)


def test_nonfinite_parameter():
    with pytest.raises(ValueError, match=r"CookTorrance\(ks\).*finite"):
        bf.CookTorrance(0.1, np.nan, 0.3, 1.5)


def test_parameter_with_too_many_dimensions():
    with pytest.raises(ValueError, match=r"Lambert\(kd\).*\(C,\).*\(2, 3\)"):
        bf.Lambert(np.ones((2, 3)))


def test_roughness_and_shininess_must_be_scalar():
    with pytest.raises(ValueError, match=r"CookTorrance\(m\).*scalar.*\[0.1, 0.2, 0.3\]"):
        bf.CookTorrance(0.1, 0.5, np.array([0.1, 0.2, 0.3]), 1.5)
    with pytest.raises(ValueError, match=r"Phong\(shininess\).*scalar.*\[10, 20\]"):
        bf.Phong(0.1, 0.5, np.array([10.0, 20.0]))


@pytest.mark.parametrize("shape", [(5, 2), (5, 4), (3, 1), ()])
def test_directions_last_axis_not_three(shape):
    good = np.tile([0.0, 0.0, 1.0], (5, 1))
    bad = np.zeros(shape)
    model = bf.CookTorrance(0.1, 0.5, 0.3, 1.5)
    with pytest.raises(ValueError, match=r"`wi`.*\(\.\.\., 3\).*" + re.escape(str(shape))):
        model(bad, good)
    with pytest.raises(ValueError, match=r"`wo`.*\(\.\.\., 3\).*" + re.escape(str(shape))):
        model(good, bad)
