r"""Orthographic and perspective cameras.

A camera maps world points to pixel coordinates and gives, for every image
point, the direction ``wo`` toward the viewer. The view basis is
``forward = normalize(target - eye)``, ``right = normalize(forward x up)``,
``up' = right x forward``. Pixel coordinates run from ``(0, 0)`` at the top-left
corner of the image to ``(size, size)`` at the bottom-right; the centre of pixel
``(row j, column i)`` is at ``(x, y) = (i + 0.5, j + 0.5)``.

Orthographic, image half-width ``h`` in world units:

.. math:: x_{pix} = (x_v + h)\,\frac{size}{2h},\quad y_{pix} = (h - y_v)\,\frac{size}{2h}

Perspective, vertical field of view ``fov``, ``t = tan(fov/2)``:

.. math:: x_{pix} = (x_v / (z_v t) + 1)\,\frac{size}{2},\quad
          y_{pix} = (1 - y_v / (z_v t))\,\frac{size}{2}

where ``(x_v, y_v, z_v)`` are the point's coordinates along ``right, up', forward``.
``z_v`` (the depth) is what perspective-correct interpolation divides by.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike
from jaxtyping import Float

from .._frame import dot, over_batch
from .._safe import safe_normalize

__all__ = ["OrthographicCamera", "PerspectiveCamera"]


def _basis(eye, target, up, api: str):
    eye = np.asarray(eye, np.float64)
    target = np.asarray(target, np.float64)
    up = np.asarray(up, np.float64)
    for name, v in (("eye", eye), ("target", target), ("up", up)):
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise ValueError(f"`{api}({name})` must be a finite 3-vector, got {v.tolist()}.")
    fwd = target - eye
    if np.linalg.norm(fwd) == 0:
        raise ValueError(f"`{api}`: `eye` and `target` coincide ({eye.tolist()}).")
    fwd = fwd / np.linalg.norm(fwd)
    right = np.cross(fwd, up)
    if np.linalg.norm(right) < 1e-9:
        raise ValueError(f"`{api}(up)` must not be parallel to the view direction, got {up}.")
    right = right / np.linalg.norm(right)
    true_up = np.cross(right, fwd)
    return eye, right, true_up, fwd


def _over(v: Array, like: Array) -> Array:
    """The 3-vector ``v`` in ``like``'s dtype, shaped ``(1, ..., 1, 3)`` to broadcast over it."""
    return over_batch(v.astype(like.dtype), like)


class _Camera(eqx.Module):
    eye: Float[Array, "3"]
    right: Float[Array, "3"]
    up: Float[Array, "3"]
    forward: Float[Array, "3"]

    def to_view(self, p: Float[ArrayLike, "*batch 3"]) -> Float[Array, "*batch 3"]:
        """World points ``(..., 3)`` -> view coordinates ``(x_v, y_v, z_v)`` (``z_v`` = depth)."""
        p = jnp.asarray(p)
        d = p - _over(self.eye, p)
        r, u, f = (a.astype(p.dtype) for a in (self.right, self.up, self.forward))
        return jnp.stack([dot(d, r), dot(d, u), dot(d, f)], axis=-1)

    def _world(self, v: Float[Array, "*batch 3"]) -> Float[Array, "*batch 3"]:
        """View-space direction -> world direction."""
        r, u, f = (_over(a, v) for a in (self.right, self.up, self.forward))
        return v[..., :1] * r + v[..., 1:2] * u + v[..., 2:3] * f


class OrthographicCamera(_Camera):
    """Parallel projection along ``forward``; the image covers ``[-h, h]^2`` in view x, y.

    Args:
        half_width: ``h``, half the side of the square image in world units.
        eye, target, up: the view basis (see the module docstring).

    ``wo = -forward`` at every pixel.
    """

    half_width: Float[Array, ""]

    def __init__(self, half_width=1.1, eye=(0.0, 0.0, 10.0), target=(0.0, 0.0, 0.0), up=(0, 1, 0)):
        if not (np.isfinite(half_width) and half_width > 0):
            raise ValueError(f"`OrthographicCamera(half_width)` must be > 0, got {half_width!r}.")
        eye, right, up_, fwd = _basis(eye, target, up, "OrthographicCamera")
        # host float64 data to the device in JAX's default float, with device_put:
        # jnp.asarray compiles a staging program per shape (loaded in every process)
        self.eye, self.right, self.up, self.forward = jax.device_put((eye, right, up_, fwd))
        self.half_width = jax.device_put(np.asarray(half_width, np.float64))

    def project(
        self, p: Float[ArrayLike, "*batch 3"], size: int
    ) -> tuple[Float[Array, "*batch 2"], Float[Array, "*batch"], Float[Array, "*batch"]]:
        """Pixel coordinates ``(x_pix, y_pix)``, depth ``z_v`` and ``w = 1`` of world points."""
        v = self.to_view(p)
        h = self.half_width.astype(v.dtype)
        s = size / (2.0 * h)
        xy = jnp.stack([(v[..., 0] + h) * s, (h - v[..., 1]) * s], axis=-1)
        return xy, v[..., 2], jnp.ones_like(v[..., 2])

    def rays(
        self, xy_pix: Float[Array, "*batch 2"], size: int
    ) -> tuple[Float[Array, "*batch 3"], Float[Array, "*batch 3"]]:
        """Ray origins and unit directions (world) through pixel coordinates ``(..., 2)``."""
        h = self.half_width.astype(xy_pix.dtype)
        xv = xy_pix[..., 0] * (2.0 * h / size) - h
        yv = h - xy_pix[..., 1] * (2.0 * h / size)
        v = jnp.stack([xv, yv, jnp.zeros_like(xv)], axis=-1)
        world = self._world(v)
        origin = _over(self.eye, world) + world
        d = jnp.broadcast_to(self.forward.astype(xy_pix.dtype), origin.shape)
        return origin, d

    def view_dir(self, p: Float[ArrayLike, "*batch 3"]) -> Float[Array, "*batch 3"]:
        """``wo``: unit world direction from points ``p`` toward the viewer, ``-forward``."""
        return jnp.broadcast_to(-self.forward.astype(jnp.result_type(p)), jnp.shape(p))


class PerspectiveCamera(_Camera):
    """Pinhole projection from ``eye``; ``fov_deg`` is the full field of view of the square image.

    ``wo = normalize(eye - p)`` per point.
    """

    tan_half_fov: Float[Array, ""]

    def __init__(self, fov_deg=30.0, eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), up=(0, 1, 0)):
        if not (np.isfinite(fov_deg) and 0 < fov_deg < 180):
            raise ValueError(f"`PerspectiveCamera(fov_deg)` must be in (0, 180), got {fov_deg!r}.")
        eye, right, up_, fwd = _basis(eye, target, up, "PerspectiveCamera")
        self.eye, self.right, self.up, self.forward = map(jnp.asarray, (eye, right, up_, fwd))
        self.tan_half_fov = jnp.asarray(np.tan(np.radians(float(fov_deg)) / 2))

    def project(
        self, p: Float[ArrayLike, "*batch 3"], size: int
    ) -> tuple[Float[Array, "*batch 2"], Float[Array, "*batch"], Float[Array, "*batch"]]:
        """Pixel coordinates, depth ``z_v`` and ``w = z_v`` (for perspective-correct weights)."""
        v = self.to_view(p)
        t = self.tan_half_fov.astype(v.dtype)
        z = v[..., 2]
        zs = jnp.where(z > 0, z, 1.0)  # points behind the eye are culled by the rasterizer
        xy = jnp.stack(
            [(v[..., 0] / (zs * t) + 1.0) * (size / 2), (1.0 - v[..., 1] / (zs * t)) * (size / 2)],
            axis=-1,
        )
        return xy, z, z

    def rays(
        self, xy_pix: Float[Array, "*batch 2"], size: int
    ) -> tuple[Float[Array, "*batch 3"], Float[Array, "*batch 3"]]:
        """Ray origins (the eye) and unit directions (world) through pixel coordinates."""
        t = self.tan_half_fov.astype(xy_pix.dtype)
        xv = (xy_pix[..., 0] * (2.0 / size) - 1.0) * t
        yv = (1.0 - xy_pix[..., 1] * (2.0 / size)) * t
        v = jnp.stack([xv, yv, jnp.ones_like(xv)], axis=-1)
        d = safe_normalize(self._world(v))
        return jnp.broadcast_to(self.eye.astype(xy_pix.dtype), d.shape), d

    def view_dir(self, p: Float[ArrayLike, "*batch 3"]) -> Float[Array, "*batch 3"]:
        """``wo = normalize(eye - p)``."""
        p = jnp.asarray(p)
        return safe_normalize(_over(self.eye, p) - p)
