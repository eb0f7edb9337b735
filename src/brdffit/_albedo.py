r"""Directional albedo by quadrature over the half vector (any model, jittable).

.. math:: a(\omega_o) = \int_{H^2} f(\omega_i, \omega_o) \cos\theta_i \, d\omega_i
          = \int_{H^2} f(\omega_i(h), \omega_o) \cos\theta_i \; 4 (\omega_o\cdot h)\, d\omega_h,
          \qquad \omega_i(h) = 2 (\omega_o\cdot h) h - \omega_o .

The integral runs over the half vector ``h`` rather than over ``wi``: a specular lobe is
narrow in ``h`` around the normal, and the rule below puts its nodes there. ``theta_h``
is sampled on the square-root scale of the MERL grid (``theta_h = u^2 pi/2`` at the
midpoints ``u`` of ``n`` equal steps), ``phi_h`` at ``2n`` midpoints (``n`` on one side of
the plane of incidence, each counted twice, for an ``isotropic`` model: the same sum);
``dw_i = 4 (wo.h) dw_h`` is the Jacobian of reflection about ``h``. The nodes near the
horizon of ``wi`` straddle it, which bounds the accuracy: with ``n = 64``, about 3e-4 of
the albedo for a Lambertian surface and for Beckmann lobes down to roughness 0.005
(``tests/test_albedo.py``).

By reciprocity the same function gives the albedo for a fixed ``wi`` (swap the roles).
"""

from __future__ import annotations

import functools

import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike


@functools.cache
def _rule(n: int, half: bool) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``h (K, 3)`` and weights ``(K,)`` (sr) of the half-vector rule, float64.

    ``half``: only the nodes with ``phi_h`` in ``(0, pi)``, each weighted twice. The
    ``phi_h`` midpoints are symmetric about ``phi = 0``, so for a model that is mirror
    symmetric about the plane of incidence this is the same sum.
    """
    u = (np.arange(n) + 0.5) / n
    theta = u * u * (np.pi / 2)
    d_theta = np.pi * u / n  # d theta / du = pi u
    n_phi = n if half else 2 * n
    phi = (np.arange(n_phi) + 0.5) * (np.pi / n)
    tt, pp = np.meshgrid(theta, phi, indexing="ij")
    h = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1)
    w = (np.sin(theta) * d_theta)[:, None] * np.full(n_phi, (2 if half else 1) * np.pi / n)
    return h.reshape(-1, 3), w.reshape(-1)


def albedo(model, theta_o: ArrayLike, n: int = 64) -> Array:
    """Directional albedo ``(V, C)`` of ``model`` at view angles ``theta_o (V,)`` (radians).

    ``a(theta_o) = int f cos theta_i dw_i`` (see the module docstring): the fraction of
    the light arriving from ``wo`` that leaves in any direction, at most 1 for an
    energy-conserving material. Computed in the dtype of ``theta_o``; ``n`` sets the
    rule (``2 n^2`` nodes, or the ``n^2`` of one side of the plane of incidence for a
    model that declares itself ``isotropic``).
    """
    theta_o = jnp.atleast_1d(jnp.asarray(theta_o))
    dtype = theta_o.dtype if jnp.issubdtype(theta_o.dtype, jnp.floating) else jnp.float32
    theta_o = theta_o.astype(dtype)
    half = bool(getattr(type(model), "isotropic", False))
    h, w = (jnp.asarray(a, dtype) for a in _rule(int(n), half))
    zero = jnp.zeros_like(theta_o)
    wo = jnp.stack([jnp.sin(theta_o), zero, jnp.cos(theta_o)], -1)  # (V, 3)
    cos_d = jnp.einsum("vj,kj->vk", wo, h)  # wo.h (V, K)
    wi = 2.0 * cos_d[..., None] * h[None] - wo[:, None, :]  # (V, K, 3)
    f = model(wi, jnp.broadcast_to(wo[:, None, :], wi.shape))  # (V, K, C)
    jac = 4.0 * jnp.maximum(cos_d, 0.0) * w[None, :]  # dw_i per node
    weight = jnp.maximum(wi[..., 2], 0.0) * jac  # cos theta_i dw_i
    return jnp.einsum("vkc,vk->vc", f, weight)


__all__ = ["albedo"]
