"""``load_obj``: Wavefront OBJ meshes for the renderer.

Only ``v``, ``vn`` and ``f`` records are read; the mesh itself (validation, Newell
face normals, Gouraud vertex normals) is built by :func:`brdffit.render.make_mesh`.
"""

from __future__ import annotations

import os

import numpy as np

from ..render import Mesh, make_mesh, newell_normal, vertex_normals
from ._errors import FormatError

__all__ = ["load_obj"]


def _obj_index(token: str, n: int, path: str, lineno: int) -> int:
    """One OBJ index (1-based, negative = relative to the end) -> 0-based."""
    try:
        i = int(token)
    except ValueError:
        raise FormatError(path, f"bad index {token!r} in face.", line=lineno) from None
    if i == 0 or i > n or i < -n:
        raise FormatError(path, f"index {i} out of range (1..{n} defined so far).", line=lineno)
    return i - 1 if i > 0 else n + i


def load_obj(path, *, dtype=None) -> Mesh:
    """Read a Wavefront OBJ file into a :class:`brdffit.Mesh`.

    Faces may be ``f a b c``, ``f a/t b/t c/t``, ``f a//n ...`` or ``f a/t/n ...``
    with 1-based or negative indices; polygons are split into a fan of triangles.
    When every face vertex names a ``vn`` normal, those normals are used (the last
    one seen per position); otherwise vertex normals are Gouraud's average. Other
    records are ignored. ``dtype`` is the float dtype of the mesh's arrays.

    Raises:
        FormatError: a malformed record, an index out of range, a non-finite
            number or a zero-area face; it names the file and the line.
        OSError: the file cannot be opened.
    """
    path = os.fspath(path)
    verts: list[tuple[float, float, float]] = []
    vnorms: list[tuple[float, float, float]] = []
    faces: list[tuple[int, int, int]] = []
    face_lines: list[int] = []
    normal_of: dict[int, int] = {}
    all_have_normals = True
    with open(path, encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, 1):
            parts = line.split("#", 1)[0].split()
            if not parts:
                continue
            key, args = parts[0], parts[1:]
            if key in ("v", "vn"):
                if len(args) < 3:
                    raise FormatError(path, f"'{key}' needs 3 numbers, got {args}.", line=lineno)
                try:
                    xyz = tuple(float(a) for a in args[:3])
                except ValueError:
                    raise FormatError(
                        path, f"bad number in {line.strip()!r}.", line=lineno
                    ) from None
                if not all(np.isfinite(xyz)):
                    raise FormatError(path, f"non-finite value in {line.strip()!r}.", line=lineno)
                (verts if key == "v" else vnorms).append(xyz)
            elif key == "f":
                if len(args) < 3:
                    raise FormatError(path, f"a face needs >= 3 vertices, got {args}.", line=lineno)
                poly = []
                for tok in args:
                    fields = tok.split("/")
                    vi = _obj_index(fields[0], len(verts), path, lineno)
                    poly.append(vi)
                    if len(fields) >= 3 and fields[2]:
                        normal_of[vi] = _obj_index(fields[2], len(vnorms), path, lineno)
                    else:
                        all_have_normals = False
                for k in range(1, len(poly) - 1):  # fan triangulation
                    faces.append((poly[0], poly[k], poly[k + 1]))
                    face_lines.append(lineno)
    if not verts or not faces:
        raise FormatError(path, "no vertices or no faces found.")
    v = np.asarray(verts, np.float64)
    f = np.asarray(faces, np.int64)
    # the same zero-area test as make_mesh, here so that the message can name the line
    area2 = np.linalg.norm(newell_normal(v[f]), axis=-1)
    scale = np.max(np.abs(v)) or 1.0
    bad = np.flatnonzero(area2 <= 1e-12 * scale * scale)
    if bad.size:
        raise FormatError(
            path,
            f"degenerate face (zero area), vertices {(f[bad[0]] + 1).tolist()}; "
            f"{bad.size} degenerate faces in all.",
            line=face_lines[bad[0]],
        )
    normals = None
    if all_have_normals and vnorms and len(normal_of) == len(set(f.ravel().tolist())):
        vn = vertex_normals(v, f)  # fallback for vertices no face references
        for vi, ni in normal_of.items():
            vn[vi] = vnorms[ni]
        if np.all(np.linalg.norm(vn, axis=-1) > 0):
            normals = vn
    try:
        return make_mesh(v, f, normals, dtype=dtype, where="mesh")
    except ValueError as err:  # whatever make_mesh still refuses is a fault of the file
        raise FormatError(path, str(err)) from None
