"""Directional albedo by half-vector quadrature (brdffit.albedo), against independent values."""

import numpy as np
import pytest
from helpers import assert_allclose, hemisphere_grid

import brdffit as bf

THETA = np.radians([0.0, 30.0, 60.0, 75.0, 85.0])


def _albedo_over_wi(model, theta_o, n_theta=400, n_phi=800):
    """int f cos theta_i dw_i by the midpoint rule over wi (independent of brdffit.albedo)."""
    w, dw = hemisphere_grid(n_theta, n_phi)
    out = []
    for t in theta_o:
        wo = np.broadcast_to([np.sin(t), 0.0, np.cos(t)], w.shape)
        f = np.asarray(model(w, wo))
        out.append(np.sum(f * (w[:, 2] * dw)[:, None], axis=0))
    return np.stack(out)


def test_lambert_albedo_is_kd():
    a = np.asarray(bf.albedo(bf.Lambert(kd=np.array([0.2, 0.5, 0.9])), THETA))
    # 3e-4: the rule's nodes straddle the horizon of wi (the module docstring's bound)
    assert_allclose(a, np.broadcast_to([0.2, 0.5, 0.9], a.shape), rtol=3e-4)


@pytest.mark.parametrize(
    "model",
    [
        bf.CookTorrance(0.1, 1.0, 0.2, 1.5),
        bf.CookTorrance(0.0, 1.0, 0.5, 20.0, fresnel="schlick"),
        bf.Phong(0.2, 0.5, 30.0),
        bf.BlinnPhong(0.3, 0.4, 200.0),
    ],
    ids=["ct", "ct-rough", "phong", "blinn-phong"],
)
def test_albedo_against_a_quadrature_over_wi(model):
    a = np.asarray(bf.albedo(model, THETA))
    want = _albedo_over_wi(model, THETA)
    # 1e-3 absolute: both rules' errors (the wi midpoint rule resolves lobes this wide)
    assert_allclose(a, want, atol=1e-3)


def test_a_sharp_lobe_is_resolved():
    # roughness 0.005: a wi grid misses it, the half-vector rule's nodes crowd the normal;
    # Beckmann with F = 1 (eta huge) and G ~ 1 at normal view reflects nearly all light
    ct = bf.CookTorrance(0.0, 1.0, 0.005, 1e3)
    a = np.asarray(bf.albedo(ct, [0.0], n=64))[0, 0]
    fine = np.asarray(bf.albedo(ct, [0.0], n=256))[0, 0]
    assert abs(a - fine) < 5e-4
    assert 0.99 < fine < 1.0


@pytest.mark.parametrize("name", [*bf.model_names(), "lambert+ggx+ggx"])
def test_every_model_is_isotropic_and_half_the_rule_gives_the_whole_sum(name):
    # the half rule (phi_h in (0, pi), weighted twice) against every node of the rule: a
    # plain function carries no `isotropic` flag and gets the whole rule
    model = bf.model_class(name)()
    assert type(model).isotropic
    theta = np.asarray(THETA, np.float64)
    half = np.asarray(bf.albedo(model, theta, n=32))
    whole = np.asarray(bf.albedo(lambda wi, wo: model(wi, wo), theta, n=32))
    assert_allclose(half, whole, rtol=1e-11, atol=1e-14)


def _tilted(isotropic: bool):
    """``f = (1 + wi_y) / pi``, not mirror symmetric about the plane of incidence, with
    the class flag that :func:`brdffit.albedo` reads."""

    def call(self, wi, wo):
        return ((1.0 + wi[..., 1:2]) / np.pi) * np.ones_like(wo[..., :1])

    return type("Tilted", (), {"isotropic": isotropic, "__call__": call})()


def test_a_model_that_is_not_mirror_symmetric_gets_the_whole_rule():
    # the odd term wi_y integrates to 0: the albedo is 1 (the Lambertian rule's 3e-4)
    a = np.asarray(bf.albedo(_tilted(False), THETA))
    assert_allclose(a, np.ones_like(a), rtol=3e-4)
    # declared isotropic (wrongly), the half rule counts only wi_y > 0: not 1
    b = np.asarray(bf.albedo(_tilted(True), THETA))
    assert np.all(b > 1.1)
