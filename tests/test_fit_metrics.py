"""Residual metrics and parameter transforms of the fitter, against hand-computed values."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_allclose, assert_finite

from brdffit.fit import METRICS, residual, signed_cbrt

F = np.array([[0.5, 2.0], [0.01, 0.0]])
REF = np.array([[0.25, 3.0], [-0.004, 0.02]])  # a small negative value, as measured tables hold
COS = np.array([0.8, 0.1])


def test_l2_is_plain_difference():
    assert_allclose(residual("l2", F, REF, COS), F - REF)


def test_cosine_weighted_multiplies_by_cos_theta_i():
    want = np.array([[0.25 * 0.8, -1.0 * 0.8], [0.014 * 0.1, -0.02 * 0.1]])
    assert_allclose(residual("cosine-weighted", F, REF, COS), want, rtol=1e-12)


def test_log_metric_hand_values():
    # log(1 + f cos_i) - log(1 + f_ref cos_i), element by element
    want = np.array(
        [
            [np.log(1.4) - np.log(1.2), np.log(2.6) - np.log(3.4)],
            [np.log(1.001) - np.log(1 - 0.0004), 0.0 - np.log(1.002)],
        ]
    )
    assert_allclose(residual("log", F, REF, COS), want, rtol=1e-12)


def test_cube_root_is_sign_preserving():
    want = np.cbrt(F) - np.cbrt(REF)  # numpy's cbrt is the real, odd cube root
    assert_allclose(residual("cube-root", F, REF, COS), want, rtol=1e-12)
    assert float(signed_cbrt(-8.0)) == pytest.approx(-2.0, rel=1e-15)


@pytest.mark.parametrize("metric", METRICS)
def test_weights_multiply_every_metric(metric):
    w = np.array([2.0, 0.5])
    assert_allclose(
        residual(metric, F, REF, COS, w), residual(metric, F, REF, COS) * w[:, None], rtol=1e-14
    )


@pytest.mark.parametrize("metric", METRICS)
def test_channel_axis_first(metric):
    # channels first: (C, N) in and out; the per-sample cos and weight run along N
    w = np.array([2.0, 0.5])
    got = residual(metric, F.T, REF.T, COS, w, channel_axis=0)
    assert_allclose(got, residual(metric, F, REF, COS, w).T, rtol=1e-15)
    if metric == "cosine-weighted":  # and against the hand values
        want = np.array([[0.25 * 0.8 * 2, 0.014 * 0.1 * 0.5], [-1.0 * 0.8 * 2, -0.02 * 0.1 * 0.5]])
        assert_allclose(got, want, rtol=1e-12)


@pytest.mark.parametrize("metric", METRICS)
def test_metrics_finite_gradient_at_zero_and_negative(metric):
    # gradient w.r.t. the model value where the model value is exactly 0 and the data negative
    g = jax.grad(lambda f: jnp.sum(residual(metric, f, REF, COS) ** 2))(jnp.asarray(F))
    assert_finite(g)


def test_signed_cbrt_gradient_finite_at_zero():
    g = jax.grad(signed_cbrt)(0.0)
    assert np.isfinite(float(g)) and float(g) > 0


def test_lightness_is_the_cube_root_of_the_radiance():
    f, ref, cos = np.array([[0.8], [27.0]]), np.array([[0.1], [8.0]]), np.array([0.125, 1.0])
    want = np.array([[np.cbrt(0.1) - np.cbrt(0.0125)], [3.0 - 2.0]])  # f cos = 0.1, 27
    assert_allclose(residual("lightness", f, ref, cos), want, rtol=1e-12)
    # a scale of the radiance (an exposure) scales every residual alike
    r1 = np.asarray(residual("lightness", 8.0 * f, 8.0 * ref, cos))
    assert_allclose(r1, 2.0 * want, rtol=1e-12)
