"""Shared test helpers: tolerant comparison that also rejects NaN, finite differences."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np


def assert_finite(*xs) -> None:
    """Every leaf of every argument is finite (no NaN, no Inf)."""
    for x in xs:
        for leaf in jax.tree_util.tree_leaves(x):
            arr = np.asarray(leaf)
            assert np.all(np.isfinite(arr)), f"non-finite values: {arr[~np.isfinite(arr)][:5]}"


def assert_allclose(actual, desired, rtol=1e-7, atol=0.0, err_msg="") -> None:
    """``np.testing.assert_allclose`` that first asserts both sides are NaN-free."""
    actual, desired = np.asarray(actual), np.asarray(desired)
    assert not np.any(np.isnan(actual)), f"NaN in actual {err_msg}"
    assert not np.any(np.isnan(desired)), f"NaN in desired {err_msg}"
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=atol, err_msg=err_msg)


def central_difference(f, x, h=1e-6):
    """Central finite-difference Jacobian of ``f`` (array -> array) at the float64 vector ``x``."""
    x = np.asarray(x, np.float64)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e.flat[i] = h
        cols.append(
            (np.asarray(f(jnp.asarray(x + e))) - np.asarray(f(jnp.asarray(x - e)))) / (2 * h)
        )
    return np.stack(cols, axis=-1)


def hemisphere_grid(n_theta: int, n_phi: int):
    """Midpoint quadrature over the upper hemisphere in (theta, phi).

    Returns ``(w, dw)``: directions ``(n_theta*n_phi, 3)`` and solid-angle weights
    ``sin(theta) dtheta dphi`` that sum to 2 pi.
    """
    t = (np.arange(n_theta) + 0.5) * (np.pi / 2) / n_theta
    p = (np.arange(n_phi) + 0.5) * (2 * np.pi) / n_phi
    tt, pp = np.meshgrid(t, p, indexing="ij")
    w = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1).reshape(-1, 3)
    dw = (np.sin(tt) * (np.pi / 2 / n_theta) * (2 * np.pi / n_phi)).reshape(-1)
    return w, dw
