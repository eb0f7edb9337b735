"""The local shading frame: the surface normal is ``+z``.

``wi`` points from the surface toward the light, ``wo`` toward the viewer; both
are unit vectors in the local frame, shape ``(..., 3)``. Spherical angles are in
radians: theta from ``+z``, phi counter-clockwise from ``+x``. Rusinkiewicz's
half/difference angles follow REFERENCE §4 (and the MERL reader, BRDFRead.cpp).

Every function here computes with separate x, y, z components
(structure-of-arrays), which XLA fuses into one elementwise loop. Shapes are
jaxtyping annotations, checked in the tests: ``*#batch`` arguments broadcast
against each other and the result has their broadcast shape ``*batch``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike
from jaxtyping import Float

from ._safe import safe_normalize, safe_sqrt


def check_directions(name: str, w) -> None:
    """Raise ``ValueError`` unless ``w`` has a last axis of size 3."""
    shape = jnp.shape(w)
    if len(shape) == 0 or shape[-1] != 3:
        raise ValueError(f"`{name}` must have shape (..., 3) (unit vectors), got shape {shape}.")


def over_batch(v: ArrayLike, like: ArrayLike) -> Array:
    """``v`` (trailing axes only: a 3-vector, or channels) as ``(1, ..., 1, *v.shape)``, with
    a one for each batch axis of ``like`` (all but its last).

    Explicit broadcasting, so that the renderer runs under ``jax_numpy_rank_promotion="raise"``.
    """
    v = jnp.asarray(v)
    return jnp.reshape(v, (1,) * (jnp.ndim(like) - 1) + v.shape)


def cos_theta(w: Float[ArrayLike, "*batch 3"]) -> Float[Array, "*batch"]:
    """``cos theta = w.z`` in the local frame."""
    return jnp.asarray(w)[..., 2]


def dot(
    a: Float[ArrayLike, "*#batch 3"], b: Float[ArrayLike, "*#batch 3"]
) -> Float[Array, "*batch"]:
    """Dot product over the last axis, written out per component."""
    a, b = jnp.asarray(a), jnp.asarray(b)
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def spherical_to_dir(
    theta: Float[ArrayLike, "*#batch"], phi: Float[ArrayLike, "*#batch"]
) -> Float[Array, "*batch 3"]:
    """Unit vector at polar angle ``theta`` and azimuth ``phi`` (radians), shape ``(..., 3)``.

    NumPy angles (a reader's, say) are converted on the host and the result put on the
    device: JAX outside ``jit`` would compile a program for each operation and shape.
    """
    xp = np if isinstance(theta, np.ndarray) and isinstance(phi, np.ndarray) else jnp
    theta, phi = xp.asarray(theta), xp.asarray(phi)
    st = xp.sin(theta)
    w = xp.stack([st * xp.cos(phi), st * xp.sin(phi), xp.cos(theta)], axis=-1)
    return jax.device_put(w) if xp is np else w


def dir_to_spherical(
    w: Float[ArrayLike, "*batch 3"],
) -> tuple[Float[Array, "*batch"], Float[Array, "*batch"]]:
    """``(theta, phi)`` in radians of unit vectors ``w``; phi in ``(-pi, pi]``, 0 at the pole."""
    w = jnp.asarray(w)
    theta = jnp.arccos(jnp.clip(w[..., 2], -1.0, 1.0))
    phi = jnp.arctan2(w[..., 1], w[..., 0])
    return theta, phi


def _rot_z(v: Array, angle: Array) -> Array:
    c, s = jnp.cos(angle), jnp.sin(angle)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return jnp.stack([c * x - s * y, s * x + c * y, z], axis=-1)


def _rot_y(v: Array, angle: Array) -> Array:
    c, s = jnp.cos(angle), jnp.sin(angle)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return jnp.stack([c * x + s * z, y, -s * x + c * z], axis=-1)


def half_vector(
    wi: Float[ArrayLike, "*#batch 3"], wo: Float[ArrayLike, "*#batch 3"]
) -> Float[Array, "*batch 3"]:
    """``h = normalize(wi + wo)``; the zero vector when ``wi = -wo``."""
    return safe_normalize(jnp.asarray(wi) + jnp.asarray(wo))


def dirs_to_half_diff(
    wi: Float[ArrayLike, "*#batch 3"], wo: Float[ArrayLike, "*#batch 3"]
) -> tuple[
    Float[Array, "*batch"], Float[Array, "*batch"], Float[Array, "*batch"], Float[Array, "*batch"]
]:
    """Rusinkiewicz angles ``(theta_h, phi_h, theta_d, phi_d)`` of direction pairs.

    ``h = normalize(wi + wo)``; ``d`` is ``wi`` rotated by ``-phi_h`` about z and
    then by ``-theta_h`` about y (REFERENCE §4). phi values lie in ``(-pi, pi]``.
    """
    h = half_vector(wi, wo)
    theta_h, phi_h = dir_to_spherical(h)
    d = _rot_y(_rot_z(jnp.asarray(wi), -phi_h), -theta_h)
    theta_d, phi_d = dir_to_spherical(d)
    return theta_h, phi_h, theta_d, phi_d


def half_diff_to_dirs(
    theta_h: Float[ArrayLike, "*#batch"],
    phi_h: Float[ArrayLike, "*#batch"],
    theta_d: Float[ArrayLike, "*#batch"],
    phi_d: Float[ArrayLike, "*#batch"],
) -> tuple[Float[Array, "*batch 3"], Float[Array, "*batch 3"]]:
    """Inverse of :func:`dirs_to_half_diff`: ``(wi, wo)`` from Rusinkiewicz angles."""
    theta_h, phi_h = jnp.asarray(theta_h), jnp.asarray(phi_h)
    d = spherical_to_dir(theta_d, phi_d)
    wi = _rot_z(_rot_y(d, theta_h), phi_h)
    h = spherical_to_dir(theta_h, phi_h)
    wo = 2.0 * dot(wi, h)[..., None] * h - wi
    return wi, wo


def tangent_frame(
    n: Float[ArrayLike, "*batch 3"],
) -> tuple[Float[Array, "*batch 3"], Float[Array, "*batch 3"]]:
    """An orthonormal tangent pair ``(t, b)`` with ``t x b = n`` for unit normals ``n``.

    Duff et al. 2017 ("Building an orthonormal basis, revisited"), branch-free and
    continuous except across ``n.z = 0`` sign changes. The tangent choice does not
    matter for isotropic BRDFs.
    """
    n = jnp.asarray(n)
    x, y, z = n[..., 0], n[..., 1], n[..., 2]
    sign = jnp.where(z >= 0, 1.0, -1.0)
    a = -1.0 / (sign + z)
    b = x * y * a
    t = jnp.stack([1.0 + sign * x * x * a, sign * b, -sign * x], axis=-1)
    bt = jnp.stack([b, sign + y * y * a, -y], axis=-1)
    return t, bt


def world_to_local(
    v: Float[ArrayLike, "*#batch 3"], n: Float[ArrayLike, "*#batch 3"]
) -> Float[Array, "*batch 3"]:
    """Express world-space vectors ``v`` in the local frame of unit normals ``n`` (``n -> +z``).

    This is the single world-to-local conversion of the package; the renderer
    calls it and nothing else.
    """
    v, n = jnp.asarray(v), jnp.asarray(n)
    t, b = tangent_frame(n)
    return jnp.stack([dot(v, t), dot(v, b), dot(v, n)], axis=-1)


def sin_from_cos(c: Float[ArrayLike, "*batch"]) -> Float[Array, "*batch"]:
    """``sqrt(1 - c^2)`` with a finite gradient at ``|c| = 1``."""
    c = jnp.asarray(c)
    return safe_sqrt((1.0 - c) * (1.0 + c))
