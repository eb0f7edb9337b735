r"""Light sources: directional (by irradiance), point (inverse-square), ambient.

Every light answers :meth:`incident` at world points ``p (..., 3)`` with the unit
world direction ``wi`` toward the light and the irradiance ``E`` it delivers on a
surface **perpendicular** to ``wi`` (W m^-2, or any consistent unit). The
reflected radiance is then ``L = f(wi, wo) E max(0, n.wi)``.

- :class:`DirectionalLight`: constant ``wi`` and ``E``.
- :class:`PointLight`: ``wi = normalize(q - p)``, ``E = I / |q - p|^2`` for radiant
  intensity ``I`` (W sr^-1).
- :class:`AmbientLight`: the lecture's ``I_a k_a`` term, added to every surface
  pixel regardless of geometry (not physically based; off by default).

``E``, ``I``, ``ia`` and ``ka`` are scalars or per-channel ``(C,)`` vectors.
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
from .._safe import safe_div, safe_normalize

__all__ = ["DirectionalLight", "PointLight", "AmbientLight"]


def _power(api: str, name: str, value) -> Array:
    arr = np.asarray(value, np.float64)
    if arr.ndim > 1 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(
            f"`{api}({name})` must be a finite scalar or (C,) vector >= 0, got {value!r}."
        )
    return jax.device_put(arr)  # in JAX's default float; jnp.asarray compiles a program


def _vec3(api: str, name: str, value) -> np.ndarray:
    arr = np.asarray(value, np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"`{api}({name})` must be a finite 3-vector, got {value!r}.")
    return arr


class DirectionalLight(eqx.Module):
    """A light at infinity in unit direction ``direction`` (toward the light), irradiance ``E``."""

    direction: Float[Array, "3"]
    irradiance: Float[Array, "*channels"]

    def __init__(self, direction=(1.0, 1.0, 2.0), irradiance=np.pi):
        d = _vec3("DirectionalLight", "direction", direction)
        norm = np.linalg.norm(d)
        if not norm > 0:
            raise ValueError(f"`DirectionalLight(direction)` must be non-zero, got {d.tolist()}.")
        self.direction = jax.device_put(d / norm)
        self.irradiance = _power("DirectionalLight", "irradiance", irradiance)

    def incident(
        self, p: Float[ArrayLike, "*batch 3"]
    ) -> tuple[Float[Array, "*batch 3"], Float[Array, "*batch c"]]:
        """``(wi (..., 3), E (..., C'))`` at points ``p``; ``C'`` is 1 or C."""
        dtype = jnp.result_type(p)
        wi = jnp.broadcast_to(self.direction.astype(dtype), jnp.shape(p))
        e = jnp.atleast_1d(self.irradiance.astype(dtype))
        return wi, jnp.broadcast_to(e, jnp.shape(p)[:-1] + e.shape)


class PointLight(eqx.Module):
    """An isotropic point light at ``position`` of radiant intensity ``intensity`` (per sr).

    ``E = I / d^2`` at distance ``d``.
    """

    position: Float[Array, "3"]
    intensity: Float[Array, "*channels"]

    def __init__(self, position=(2.0, 2.0, 4.0), intensity=1.0):
        self.position = jax.device_put(_vec3("PointLight", "position", position))
        self.intensity = _power("PointLight", "intensity", intensity)

    def incident(
        self, p: Float[ArrayLike, "*batch 3"]
    ) -> tuple[Float[Array, "*batch 3"], Float[Array, "*batch c"]]:
        """``(wi, E)`` with ``E = I / |q - p|^2`` (inverse-square falloff)."""
        p = jnp.asarray(p)
        d = over_batch(self.position.astype(p.dtype), p) - p
        e = jnp.atleast_1d(self.intensity.astype(p.dtype))
        falloff = safe_div(1.0, dot(d, d))  # 1 / |q - p|^2
        return safe_normalize(d), over_batch(e, p) * falloff[..., None]


class AmbientLight(eqx.Module):
    """The lecture's ambient term ``I_a k_a`` (radiance added at every surface pixel)."""

    ia: Float[Array, "*channels"]
    ka: Float[Array, "*channels"]

    def __init__(self, ia=0.1, ka=1.0):
        self.ia = _power("AmbientLight", "ia", ia)
        self.ka = _power("AmbientLight", "ka", ka)

    def radiance(self, dtype) -> Float[Array, " c"]:  # " c": a shape, not a name (F821)
        """``I_a k_a`` as a channel vector ``(C',)``."""
        return jnp.atleast_1d((self.ia * self.ka).astype(dtype))
