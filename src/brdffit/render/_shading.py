r"""Shading modes: flat, Gouraud, Phong and the exact ray-cast sphere.

All four share one signature,
``shader(model, mesh=None, scene=None, *, size=256, dtype=None) -> (size, size, C)``,
and return linear **radiance** images, rows top to bottom, background 0:

.. math::
    L = \sum_{lights} f(\omega_i, \omega_o)\, E\, \max(0, n\cdot\omega_i) \;[+\; I_a k_a]

``f`` is evaluated by ``model(wi_local, wo_local)`` only (any brdffit model, or a
measured table with the same call), after one conversion to the local frame of
the shading normal ``n`` by :func:`brdffit._frame.world_to_local` (Duff et al.
2017 tangent frame; the tangent choice does not matter for isotropic BRDFs).

- :func:`flat_shading`: one Newell normal and one colour per face, evaluated at
  the face centroid (the model runs once per face).
- :func:`gouraud_shading`: the colour is evaluated at each vertex (with its vertex
  normal) and interpolated (once per vertex).
- :func:`phong_shading`: the vertex normals and positions are interpolated,
  renormalised and shaded per pixel (once per pixel).
- :func:`exact`: the analytic sphere the mesh tessellates is ray-cast through
  every pixel centre with the exact normal ``n = (p - c)/r`` (once per pixel).
  It is the ground truth the other modes are measured against.

``mesh=None`` means the default scene's unit sphere (a 32-ring UV sphere for the
mesh modes). ``dtype`` is the float type of the computation (JAX's default float
when ``None``: float32 unless x64 is enabled). Every mode is jitted once per
shape and is differentiable with respect to the model's parameters. Where a
compilation cache folder is set (the CLI sets one), a mode's compiled program is also
kept on disk (:mod:`brdffit._aot`), so that a new process neither traces nor compiles it.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array, lax

from .. import _aot
from .._frame import dot, over_batch, world_to_local
from .._jit import filter_jit
from .._safe import safe_normalize, safe_sqrt
from ._mesh import Mesh, uv_sphere
from ._raster import Fragments, _gather_rows, interpolate, pixel_centers, rasterize
from ._scene import Scene, default_scene

__all__ = [
    "surface_radiance",
    "flat_shading",
    "gouraud_shading",
    "phong_shading",
    "exact",
    "SHADERS",
]


def surface_radiance(model, p: Array, n: Array, wo: Array, scene: Scene) -> Array:
    """Reflected radiance ``(..., C)`` at world points ``p`` with unit normals ``n``, viewer ``wo``.

    ``L = sum_lights f(wi, wo) E max(0, n.wi) (+ I_a k_a)``; ``f`` is the model's
    value (sr^-1, without the cosine), evaluated in the local frame of ``n``.
    """
    wo_local = world_to_local(wo, n)  # the single world-to-local conversion (_frame)
    total = None
    for light in scene.lights:
        wi, e = light.incident(p)
        cos_i = jnp.maximum(dot(n, wi), 0.0)
        f = model(world_to_local(wi, n), wo_local)
        term = f * e * cos_i[..., None]
        total = term if total is None else total + term
    if scene.ambient is not None:
        total = total + over_batch(scene.ambient.radiance(total.dtype), total)
    return total


def _check(api: str, model, mesh, scene, size, dtype, need_mesh: bool):
    if not callable(model):
        raise ValueError(f"`{api}(model)` must be a BRDF model (callable), got {type(model)}.")
    if isinstance(size, bool) or not isinstance(size, int | np.integer) or size <= 0:
        raise ValueError(f"`{api}(size)` must be a positive integer, got {size!r}.")
    if scene is None:
        scene = default_scene()
    if not isinstance(scene, Scene):
        raise ValueError(f"`{api}(scene)` must be a Scene or None, got {type(scene).__name__}.")
    if not scene.lights:
        raise ValueError(f"`{api}(scene)` has no lights.")
    dtype = np.dtype(dtype or jnp.result_type(float))
    if not np.issubdtype(dtype, np.floating):
        raise ValueError(f"`{api}(dtype)` must be a float dtype, got {dtype}.")
    if mesh is None:
        mesh = _default_mesh()
    if not isinstance(mesh, Mesh):
        raise ValueError(f"`{api}(mesh)` must be a Mesh or None, got {type(mesh).__name__}.")
    if not need_mesh and mesh.sphere is None:
        raise ValueError(
            f"`{api}` ray-casts an analytic sphere; `mesh` must come from uv_sphere/icosphere "
            "(mesh.sphere is None for a loaded OBJ)."
        )
    return mesh, scene, int(size), dtype


def _cached(mode: str, shader, *args):
    """``shader(*args)`` through a compiled program on disk (:mod:`brdffit._aot`).

    A fresh process then skips tracing, lowering and compiling the shader; the key covers the
    brdffit and equinox sources (the model classes and eqx.Module), the arguments'
    structure, shapes and dtypes, and the static size and dtype.
    """
    key = ("shader 1", _aot.fingerprint("equinox"))
    return _aot.cached_call(f"render.{mode}", key, shader, *args)


@functools.cache
def _default_mesh() -> Mesh:
    return uv_sphere(32)


def _cast(tree, dtype):
    """Floating leaves of a pytree (mesh, scene) in ``dtype``; integer leaves unchanged."""
    return _tree_map_float(tree, lambda x: x.astype(dtype))


def _tree_map_float(tree, fn):
    def f(x):
        if isinstance(x, Array | np.ndarray) and jnp.issubdtype(x.dtype, jnp.floating):
            return fn(jnp.asarray(x))
        return x

    return jax.tree_util.tree_map(f, tree)


def _fragments(mesh: Mesh, scene: Scene, size: int) -> Fragments:
    xy, z, w = scene.camera.project(mesh.vertices, size)
    return rasterize(xy, z, w, mesh.faces, size)


@filter_jit
def _flat(model, mesh, scene, size, dtype):
    mesh, scene = _cast(mesh, dtype), _cast(scene, dtype)
    frags = _fragments(mesh, scene, size)
    centroid = jnp.mean(mesh.vertices[mesh.faces], axis=1)  # (F, 3)
    n = mesh.face_normals
    colour = surface_radiance(model, centroid, n, scene.camera.view_dir(centroid), scene)
    colour = lax.optimization_barrier(colour)  # once per face, not once per pixel
    out = _gather_rows(colour, jnp.where(frags.mask, frags.face, 0))
    return jnp.where(frags.mask[..., None], out, 0.0)


@filter_jit
def _gouraud(model, mesh, scene, size, dtype):
    mesh, scene = _cast(mesh, dtype), _cast(scene, dtype)
    frags = _fragments(mesh, scene, size)
    p, n = mesh.vertices, mesh.normals
    colour = surface_radiance(model, p, n, scene.camera.view_dir(p), scene)  # (V, C)
    # Keep the per-vertex evaluation separate: fused into the per-pixel gather, XLA would
    # evaluate the BRDF three times per pixel instead of once per vertex.
    colour = lax.optimization_barrier(colour)
    return interpolate(frags, mesh.faces, colour)


@filter_jit
def _phong(model, mesh, scene, size, dtype):
    mesh, scene = _cast(mesh, dtype), _cast(scene, dtype)
    frags = _fragments(mesh, scene, size)
    n = safe_normalize(interpolate(frags, mesh.faces, mesh.normals))
    mask = frags.mask[..., None]
    n = jnp.where(mask, n, jnp.array([0.0, 0.0, 1.0], dtype))  # background: any unit vector
    p = interpolate(frags, mesh.faces, mesh.vertices)
    # Materialise the per-pixel geometry once: otherwise XLA fuses the gathers into
    # every use inside the BRDF and recomputes them (benchmarks/results/notes.md).
    n, p = lax.optimization_barrier((n, p))
    out = surface_radiance(model, p, n, scene.camera.view_dir(p), scene)
    return jnp.where(mask, out, 0.0)


@filter_jit
def _exact(model, sphere, scene, size, dtype):
    scene = _cast(scene, dtype)
    centre = jnp.asarray(sphere[0], dtype)
    radius = jnp.asarray(sphere[1], dtype)
    origin, d = scene.camera.rays(pixel_centers(size, dtype), size)
    centre = jnp.broadcast_to(centre, origin.shape)  # explicit, for strict rank promotion
    oc = origin - centre
    b = dot(d, oc)
    disc = b * b - (dot(oc, oc) - radius * radius)  # ray-sphere quadratic, |d| = 1
    t = -b - safe_sqrt(disc)
    hit = (disc >= 0) & (t > 0)
    p = origin + jnp.where(hit, t, 0.0)[..., None] * d
    up = jnp.broadcast_to(jnp.array([0.0, 0.0, 1.0], dtype), p.shape)
    n = jnp.where(hit[..., None], (p - centre) / radius, up)
    out = surface_radiance(model, p, n, scene.camera.view_dir(p), scene)
    return jnp.where(hit[..., None], out, 0.0)


def flat_shading(
    model, mesh: Mesh | None = None, scene: Scene | None = None, *, size=256, dtype=None
):
    """Flat shading: one Newell normal and one colour per face; radiance ``(size, size, C)``."""
    mesh, scene, size, dtype = _check("flat_shading", model, mesh, scene, size, dtype, True)
    return _cached("flat", _flat, model, mesh, scene, size, dtype)


def gouraud_shading(
    model, mesh: Mesh | None = None, scene: Scene | None = None, *, size=256, dtype=None
):
    """Gouraud shading: colours at the vertices, interpolated; ``(size, size, C)``."""
    mesh, scene, size, dtype = _check("gouraud_shading", model, mesh, scene, size, dtype, True)
    return _cached("gouraud", _gouraud, model, mesh, scene, size, dtype)


def phong_shading(
    model, mesh: Mesh | None = None, scene: Scene | None = None, *, size=256, dtype=None
):
    """Phong shading: normals interpolated and renormalised, BRDF per pixel. ``(size, size, C)``."""
    mesh, scene, size, dtype = _check("phong_shading", model, mesh, scene, size, dtype, True)
    return _cached("phong", _phong, model, mesh, scene, size, dtype)


def exact(model, mesh: Mesh | None = None, scene: Scene | None = None, *, size=256, dtype=None):
    """The analytic sphere behind ``mesh`` (``mesh.sphere``), ray-cast per pixel."""
    mesh, scene, size, dtype = _check("exact", model, mesh, scene, size, dtype, False)
    return _cached("exact", _exact, model, mesh.sphere, scene, size, dtype)


#: Shading mode name -> shader.
SHADERS = {
    "flat": flat_shading,
    "gouraud": gouraud_shading,
    "phong": phong_shading,
    "exact": exact,
}
