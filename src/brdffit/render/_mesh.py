r"""Triangle meshes: spheres, Newell face normals, Gouraud vertex normals.

A :class:`Mesh` holds world-space ``vertices (V, 3)``, triangle indices
``faces (F, 3)`` (counter-clockwise seen from outside), per-vertex unit
``normals (V, 3)`` and per-face unit ``face_normals (F, 3)``. Meshes made by
:func:`uv_sphere` and :func:`icosphere` remember the analytic sphere they
approximate (``mesh.sphere = (centre, radius)``), which the ``exact`` shading
mode ray-casts.

Face normals come from Newell's method,

.. math::
    n_x = \sum_i (y_i - y_{i+1})(z_i + z_{i+1}),\quad
    n_y = \sum_i (z_i - z_{i+1})(x_i + x_{i+1}),\quad
    n_z = \sum_i (x_i - x_{i+1})(y_i + y_{i+1}),

which is exact for planar polygons and gives a robust average plane for
non-planar ones. Vertex normals are Gouraud's normalised average of the unit
normals of the adjacent faces, ``n = (n_1 + ... + n_k) / |n_1 + ... + n_k|``;
for a sphere the analytic choice ``n = (p - c) / r`` is also offered. OBJ files
are read by :func:`brdffit.io.load_obj`, which builds its mesh with :func:`make_mesh`.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jaxtyping import Float, Int

__all__ = [
    "Mesh",
    "newell_normal",
    "face_normals",
    "vertex_normals",
    "make_mesh",
    "uv_sphere",
    "icosphere",
]


class Mesh(eqx.Module):
    """A triangle mesh with per-vertex and per-face unit normals (world space).

    Attributes:
        vertices: ``(V, 3)`` positions.
        faces: ``(F, 3)`` int32 vertex indices, counter-clockwise seen from outside.
        normals: ``(V, 3)`` unit vertex normals (Gouraud average or analytic).
        face_normals: ``(F, 3)`` unit face normals (Newell's method).
        sphere: ``((cx, cy, cz), r)`` of the analytic sphere this mesh
            tessellates, or ``None`` (static).
    """

    vertices: Float[Array, "v 3"]
    faces: Int[Array, "f 3"]
    normals: Float[Array, "v 3"]
    face_normals: Float[Array, "f 3"]
    sphere: tuple | None = eqx.field(static=True, default=None)

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])


def newell_normal(polygon) -> Float[np.ndarray, "*batch 3"]:
    """Unnormalised Newell normal of polygons ``(..., N, 3)`` (vertices in order).

    Its length is twice the area of the polygon's projection onto its best plane;
    for a triangle it equals the cross product ``(p1 - p0) x (p2 - p0)``.
    """
    p = np.asarray(polygon, np.float64)
    q = np.roll(p, -1, axis=-2)  # the next vertex, cyclically
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    xn, yn, zn = q[..., 0], q[..., 1], q[..., 2]
    return np.stack(
        [
            np.sum((y - yn) * (z + zn), axis=-1),
            np.sum((z - zn) * (x + xn), axis=-1),
            np.sum((x - xn) * (y + yn), axis=-1),
        ],
        axis=-1,
    )


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def face_normals(vertices, faces) -> Float[np.ndarray, "f 3"]:
    """Unit Newell normals of the triangles, ``(F, 3)``."""
    v, f = np.asarray(vertices, np.float64), np.asarray(faces)
    return _unit(newell_normal(v[f]))


def vertex_normals(vertices, faces) -> Float[np.ndarray, "v 3"]:
    """Gouraud vertex normals: normalised sum of the unit normals of adjacent faces, ``(V, 3)``."""
    v, f = np.asarray(vertices, np.float64), np.asarray(faces)
    fn = face_normals(v, f)
    acc = np.zeros_like(v)
    for k in range(3):
        np.add.at(acc, f[:, k], fn)
    norm = np.linalg.norm(acc, axis=-1, keepdims=True)
    # An unused vertex (no adjacent face) keeps a zero normal instead of NaN.
    return np.where(norm > 0, acc / np.where(norm > 0, norm, 1.0), 0.0)


def _check_mesh(vertices: np.ndarray, faces: np.ndarray, where: str) -> None:
    """Raise ``ValueError`` for NaN vertices, bad indices or degenerate faces."""
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
        raise ValueError(
            f"{where}: `vertices` must have shape (V, 3), V > 0, got {vertices.shape}."
        )
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise ValueError(f"{where}: `faces` must have shape (F, 3), F > 0, got {faces.shape}.")
    bad_v = np.flatnonzero(~np.all(np.isfinite(vertices), axis=1))
    if bad_v.size:
        raise ValueError(
            f"{where}: vertex {bad_v[0]} is not finite ({vertices[bad_v[0]].tolist()}); "
            f"{bad_v.size} non-finite vertices in all."
        )
    bad_f = np.flatnonzero(np.any((faces < 0) | (faces >= len(vertices)), axis=1))
    if bad_f.size:
        raise ValueError(
            f"{where}: face {bad_f[0]} has vertex indices {faces[bad_f[0]].tolist()} out of "
            f"range [0, {len(vertices)}); {bad_f.size} such faces in all."
        )
    area2 = np.linalg.norm(newell_normal(vertices[faces]), axis=-1)
    scale = np.max(np.abs(vertices)) or 1.0
    degenerate = np.flatnonzero(area2 <= 1e-12 * scale * scale)
    if degenerate.size:
        raise ValueError(
            f"{where}: face {degenerate[0]} (vertices {faces[degenerate[0]].tolist()}) is "
            f"degenerate (zero area); {degenerate.size} degenerate faces in all."
        )


def make_mesh(vertices, faces, normals=None, *, sphere=None, dtype=None, where="make_mesh") -> Mesh:
    """Validate and build a :class:`Mesh`; normals default to Gouraud's average.

    Args:
        vertices: ``(V, 3)`` finite positions.
        faces: ``(F, 3)`` indices into ``vertices``; no zero-area face.
        normals: optional ``(V, 3)`` vertex normals (normalised here).
        sphere: optional ``((cx, cy, cz), r)`` the mesh approximates.
        dtype: float dtype of the arrays (JAX's default float when ``None``).
    """
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces)
    if not np.issubdtype(f.dtype, np.integer):
        if f.size and not np.all(np.isfinite(f)):
            raise ValueError(f"{where}: `faces` must be integer indices, got non-finite values.")
        if f.size and np.any(f != np.round(f)):
            raise ValueError(f"{where}: `faces` must be integer indices, got {f.dtype}.")
    f = f.astype(np.int64)
    _check_mesh(v, f, where)
    if normals is None:
        vn = vertex_normals(v, f)
    else:
        vn = np.asarray(normals, np.float64)
        if vn.shape != v.shape or not np.all(np.isfinite(vn)):
            raise ValueError(f"{where}: `normals` must be finite with shape {v.shape}.")
        vn = _unit(vn)
    dtype = dtype or jnp.result_type(float)
    # converted on the host and put on the device: jnp.asarray compiles a staging program
    # per shape and dtype (loaded from the disk cache in every process)
    return Mesh(
        vertices=jax.device_put(np.asarray(v, dtype)),
        faces=jax.device_put(f.astype(np.int32)),
        normals=jax.device_put(np.asarray(vn, dtype)),
        face_normals=jax.device_put(np.asarray(face_normals(v, f), dtype)),
        sphere=sphere,
    )


def _sphere_args(center, radius, where):
    c = np.asarray(center, np.float64)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ValueError(f"`{where}(center)` must be a finite 3-vector, got {center!r}.")
    if not (np.isfinite(radius) and radius > 0):
        raise ValueError(f"`{where}(radius)` must be > 0, got {radius!r}.")
    return c, float(radius)


def _finish_sphere(unit_p, faces, center, radius, normals, where, dtype) -> Mesh:
    if normals not in ("analytic", "average"):
        raise ValueError(
            f"`{where}(normals=...)` must be 'analytic' or 'average', got {normals!r}."
        )
    p = center + radius * unit_p
    n = unit_p if normals == "analytic" else None  # n = (p - c)/r for a sphere
    sphere = (tuple(float(x) for x in center), radius)
    return make_mesh(p, faces, n, sphere=sphere, dtype=dtype, where=where)


def uv_sphere(
    tessellation: int = 16,
    *,
    center=(0.0, 0.0, 0.0),
    radius: float = 1.0,
    normals: str = "average",
    dtype=None,
) -> Mesh:
    """A latitude/longitude sphere with ``K = tessellation`` rings and ``2K`` segments.

    The poles lie on the ``±y`` axis (a globe seen by the default camera). Faces:
    ``2K`` pole triangles at each pole plus ``2 * 2K * (K - 2)`` band triangles,
    ``4K(K-1)`` in all. ``normals`` is ``"average"`` (Gouraud's average of the
    adjacent face normals, the default) or ``"analytic"`` (``n = (p - c)/r``).
    """
    if int(tessellation) != tessellation or tessellation < 2:
        raise ValueError(
            f"`uv_sphere(tessellation)` must be an integer >= 2, got {tessellation!r}."
        )
    c, r = _sphere_args(center, radius, "uv_sphere")
    k = int(tessellation)
    seg = 2 * k
    theta = np.arange(1, k) * np.pi / k  # polar angle from +y of the interior rings
    phi = np.arange(seg) * 2 * np.pi / seg
    tt, pp = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(tt) * np.sin(pp), np.cos(tt), np.sin(tt) * np.cos(pp)], -1)
    pts = np.concatenate([[[0.0, 1.0, 0.0]], ring.reshape(-1, 3), [[0.0, -1.0, 0.0]]])
    south = len(pts) - 1

    def vid(i, j):  # ring i (0..k-2), segment j
        return 1 + i * seg + (j % seg)

    faces = []
    for j in range(seg):  # north cap (counter-clockwise seen from outside)
        faces.append((0, vid(0, j), vid(0, j + 1)))
    for i in range(k - 2):
        for j in range(seg):
            a, b = vid(i, j), vid(i, j + 1)
            c2, d = vid(i + 1, j), vid(i + 1, j + 1)
            faces.append((a, c2, d))
            faces.append((a, d, b))
    for j in range(seg):
        faces.append((south, vid(k - 2, j + 1), vid(k - 2, j)))
    return _finish_sphere(pts, np.array(faces), c, r, normals, "uv_sphere", dtype)


def icosphere(
    tessellation: int = 2,
    *,
    center=(0.0, 0.0, 0.0),
    radius: float = 1.0,
    normals: str = "average",
    dtype=None,
) -> Mesh:
    """An icosahedron subdivided ``tessellation`` times (each face into 4), on the sphere.

    ``20 * 4**tessellation`` faces. ``normals`` as in :func:`uv_sphere`.
    """
    if int(tessellation) != tessellation or tessellation < 0:
        raise ValueError(
            f"`icosphere(tessellation)` must be an integer >= 0, got {tessellation!r}."
        )
    c, r = _sphere_args(center, radius, "icosphere")
    t = (1.0 + np.sqrt(5.0)) / 2.0
    verts = [
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0),
        (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
        (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1),
    ]  # fmt: skip
    faces = [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
        (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
        (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
        (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ]  # fmt: skip
    pts = [np.asarray(v, np.float64) / np.linalg.norm(v) for v in verts]
    for _ in range(int(tessellation)):
        cache: dict[tuple[int, int], int] = {}

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = pts[a] + pts[b]
                pts.append(m / np.linalg.norm(m))
                cache[key] = len(pts) - 1
            return cache[key]

        new = []
        for a, b, cc in faces:
            ab, bc, ca = mid(a, b), mid(b, cc), mid(cc, a)
            new += [(a, ab, ca), (b, bc, ab), (cc, ca, bc), (ab, bc, ca)]
        faces = new
    return _finish_sphere(np.array(pts), np.array(faces), c, r, normals, "icosphere", dtype)
