"""``render``: one call from a model to an image, choosing the shading mode and the mesh."""

from __future__ import annotations

import os

from ._mesh import Mesh, icosphere, load_obj, uv_sphere
from ._scene import Scene
from ._shading import SHADERS

__all__ = ["render", "build_mesh", "DEFAULT_TESSELLATION"]

#: Default tessellation per mesh kind: UV-sphere rings, icosphere subdivisions.
DEFAULT_TESSELLATION = {"uv-sphere": 32, "icosphere": 3}


def build_mesh(mesh: Mesh | str | os.PathLike | None = "uv-sphere", tessellation=None) -> Mesh:
    """A :class:`Mesh` from ``"uv-sphere"``, ``"icosphere"``, an OBJ path, or a Mesh (unchanged).

    ``tessellation`` is the UV-sphere ring count or the icosphere subdivision
    level (defaults in :data:`DEFAULT_TESSELLATION`); it is ignored for OBJ files.
    """
    if isinstance(mesh, Mesh):
        return mesh
    if mesh is None:
        mesh = "uv-sphere"
    name = os.fspath(mesh)
    if name in DEFAULT_TESSELLATION:
        k = DEFAULT_TESSELLATION[name] if tessellation is None else tessellation
        return uv_sphere(k) if name == "uv-sphere" else icosphere(k)
    if name.lower().endswith(".obj"):
        return load_obj(name)
    raise ValueError(
        f"`mesh` must be 'uv-sphere', 'icosphere', a path ending in .obj or a Mesh, got {name!r}."
    )


def render(
    model,
    shading: str = "phong",
    mesh: Mesh | str | os.PathLike | None = "uv-sphere",
    *,
    tessellation: int | None = None,
    size: int = 256,
    scene: Scene | None = None,
    dtype=None,
):
    """Render ``model`` on a mesh in the default (or given) scene; radiance ``(size, size, C)``.

    Args:
        model: any brdffit model (or a measured table called as ``model(wi, wo)``).
        shading: ``"flat"``, ``"gouraud"``, ``"phong"`` or ``"exact"``.
        mesh: ``"uv-sphere"``, ``"icosphere"``, an OBJ path, or a :class:`Mesh`.
        tessellation: rings (UV sphere) or subdivisions (icosphere).
        size: image side in pixels.
        scene: camera and lights; :func:`default_scene` when ``None``.
        dtype: float dtype of the computation.
    """
    if shading not in SHADERS:
        options = ", ".join(repr(s) for s in SHADERS)
        raise ValueError(f"`render(shading=...)` must be one of {options}, got {shading!r}.")
    return SHADERS[shading](model, build_mesh(mesh, tessellation), scene, size=size, dtype=dtype)
