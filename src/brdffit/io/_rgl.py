r"""RGL-EPFL material database ``.bsdf`` files (Dupuy & Jakob, SIGGRAPH Asia 2018): read, evaluate.

**Container** (REFERENCE §9.1; little-endian). 12 bytes ``"tensor_file\0"``, the
version ``u8 1, u8 0``, a ``u32`` field count, then per field: ``u16`` name length,
the name, ``u16`` ndim, ``u8`` dtype code (1-8: u8, i8, u16, i16, u32, i32, u64,
i64; 9-11: f16, f32, f64), ``u64`` byte offset of the data and ndim ``u64`` sizes.
Each field's data is C-ordered at its offset; the reader seeks there and assumes
no layout. A malformed file raises :class:`FormatError` naming the byte offset
(magic, version, the field table, dtype codes, data extents, shapes, values).

**Fields** of the isotropic ``_rgb`` files: ``theta_i`` ``[T]`` and ``phi_i``
``[P]`` (radians; the parameter grids of the conditioned direction), ``ndf`` and
``sigma`` ``[2, 128]``, ``vndf`` ``[P, T, 128, 128]``, ``rgb`` ``[P, T, 3, N, N]``
(linear sRGB), ``jacobian`` ``u8[1]`` and a ``description`` text. The last axis
of a grid is ``u1``, the one before it ``u2``. ``luminance`` (for importance
sampling) and ``valid`` are not used.

**Evaluation** (REFERENCE §9.1 steps; Mitsuba 3 ``measured.cpp``, brdf-loader
``powitacq_rgb.inl``). With ``a`` the conditioned direction, ``b`` the other one
and ``m = normalize(a + b)``:

.. math::
    \theta(d) = 2\arcsin(|d - z|/2), \quad u(\theta) = \sqrt{2\theta/\pi}, \quad
    v(\phi) = (\phi + \pi) / (2\pi),

    u_a = (u(\theta_a), v(\phi_a)), \quad
    u_m = (u(\theta_m), \operatorname{frac} v(\phi_m - \phi_a)), \quad
    s = \mathrm{VNDF}^{-1}_{\phi_a, \theta_a}(u_m),

    f \cos\theta_b = \mathrm{rgb}_{\phi_a, \theta_a}(s)\,
        \frac{\mathrm{ndf}(u_m)}{4\,\sigma(u_a)}
    \quad (\text{the last factor only if } \mathtt{jacobian} = 1).

Grids are bilinear on ``[0, 1]^2``; the parameters ``phi_a`` and ``theta_a`` are
interpolated linearly with weights clamped to ``[0, 1]``. The VNDF is normalised
per ``(phi_i, theta_i)`` slice (trapezoid conditional and marginal CDFs, in cell
units) and inverted in closed form; neighbouring slices are blended after
normalisation. Negative interpolated ``rgb`` (out-of-gamut spectra) is clipped to
0, as brdf-loader and pbrt do (Mitsuba does not; ``RglTable(clip=False)``).

**Conditioning.** The tables are not reciprocal: which direction is conditioned
on matters (up to 20 % in ``f``). Like Mitsuba and pbrt, which condition on the
camera side, :class:`RglTable` conditions on the viewer, brdffit's ``wo``
(``a = wo``, ``b = wi``), and divides the table's ``f cos theta_i`` by
``cos theta_i``, so that ``table(wi, wo)`` is ``f`` without the cosine, like
every brdffit model.

**Numerics.** Masked pairs are evaluated at ``(+z, +z)`` and discarded (double
``where``); ``theta`` and ``phi`` use a NaN-free norm and ``atan2`` at the pole;
``cos theta_i <= eps`` counts as the horizon, which guards the division. See
:class:`RglTable` for the kinks of the gradient.

**Not supported** (a :class:`FormatError` says so): spectral files (``spectra``
and ``wavelengths`` instead of ``rgb``; use the ``_rgb`` version of the
material) and anisotropic files (more than 2 ``phi_i`` values).
"""

from __future__ import annotations

import logging
import math
import os
import struct
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

from .._frame import check_directions
from .._safe import cos_floor, float_dtype, safe_norm, safe_sqrt
from .._samples import SampleMeta, Samples
from ._errors import FormatError

log = logging.getLogger("brdffit.io")

MAGIC = b"tensor_file\0"
#: Bytes before the field table: magic, version (2), field count (u32).
HEADER_BYTES = 18
#: dtype code -> little-endian numpy dtype.
DTYPES = {
    1: "u1",
    2: "i1",
    3: "<u2",
    4: "<i2",
    5: "<u4",
    6: "<i4",
    7: "<u8",
    8: "<i8",
    9: "<f2",
    10: "<f4",
    11: "<f8",
}


class _Field:
    """One entry of the field table: where its header entry and its data are."""

    __slots__ = ("name", "entry", "shape_at", "dtype_at", "offset_at", "dtype", "offset", "shape")

    def __init__(self, name, entry, dtype_at, offset_at, shape_at, dtype, offset, shape):
        self.name = name
        self.entry = entry  # byte offset of the entry (its name length)
        self.dtype_at = dtype_at
        self.offset_at = offset_at
        self.shape_at = shape_at
        self.dtype = np.dtype(dtype)
        self.offset = offset
        self.shape = shape


def _extent(itemsize: int, shape: tuple[int, ...], limit: int) -> int:
    """Bytes of a field's data, or any number above ``limit`` once it is known to exceed it.

    Stops multiplying early, so that 65535 dimensions of 2^64 stay cheap.
    """
    if 0 in shape:
        return 0
    n = itemsize
    for k in shape:
        n *= k
        if n > limit:
            return limit + 1
    return n


def _read_table(path: str, raw: bytes) -> dict[str, _Field]:
    """Parse the header and the field table; check that every field's data lies in the file."""
    size = len(raw)
    if size < HEADER_BYTES:
        raise FormatError(
            path, f"truncated header: {size} bytes, a tensor file starts with 18", offset=size
        )
    if raw[:12] != MAGIC:
        k = next(i for i in range(12) if raw[i] != MAGIC[i])
        raise FormatError(
            path, f"not a tensor file: magic {raw[:12]!r}, expected {MAGIC!r}", offset=k
        )
    if raw[12:14] != b"\x01\x00":
        raise FormatError(
            path, f"tensor file version {raw[12]}.{raw[13]}, only 1.0 is known", offset=12
        )
    (nfields,) = struct.unpack_from("<I", raw, 14)
    fields: dict[str, _Field] = {}
    pos = HEADER_BYTES

    def need(n: int, what: str) -> None:
        if pos + n > size:
            raise FormatError(
                path,
                f"truncated field table: {what} of field {len(fields) + 1} of {nfields} "
                f"needs {n} bytes, the file ends at byte {size}",
                offset=pos,
            )

    for _ in range(nfields):
        entry = pos
        need(2, "the name length")
        (nlen,) = struct.unpack_from("<H", raw, pos)
        pos += 2
        need(nlen, "the name")
        try:
            name = raw[pos : pos + nlen].decode("ascii")
        except UnicodeDecodeError:
            raise FormatError(path, "field name is not ASCII text", offset=pos) from None
        if not name.isprintable():
            raise FormatError(path, f"field name {name!r} has control characters", offset=pos)
        if name in fields:
            raise FormatError(path, f"field {name!r} appears twice", offset=entry)
        pos += nlen
        need(11, f"the ndim, dtype and offset of {name!r}")
        ndim, code, offset = struct.unpack_from("<HBQ", raw, pos)
        dtype_at, offset_at = pos + 2, pos + 3
        pos += 11
        if code not in DTYPES:
            raise FormatError(
                path,
                f"field {name!r}: unknown dtype code {code} (1-11: u8, i8, u16, i16, u32, "
                "i32, u64, i64, f16, f32, f64)",
                offset=dtype_at,
            )
        need(8 * ndim, f"the {ndim} sizes of {name!r}")
        shape = struct.unpack_from(f"<{ndim}Q", raw, pos)
        shape_at = pos
        pos += 8 * ndim
        dtype = np.dtype(DTYPES[code])
        nbytes = _extent(dtype.itemsize, shape, size)
        if offset > size or nbytes > size - offset:
            shown = list(shape[:8]) + (["..."] if ndim > 8 else [])
            need_txt = f"{nbytes}" if nbytes <= size else f"more than {size}"
            raise FormatError(
                path,
                f"field {name!r} ({dtype.name} {shown}): {need_txt} bytes of data from byte "
                f"{offset} extend past the end of the file ({size} bytes)",
                offset=offset_at,
            )
        fields[name] = _Field(name, entry, dtype_at, offset_at, shape_at, dtype, offset, shape)
    return fields


def _array(path, raw: bytes, fld: _Field, *, floating: bool = True) -> np.ndarray:
    """A field's data as float64 (or its own integer dtype); non-finite values rejected."""
    if floating and fld.dtype.kind != "f":
        raise FormatError(
            path,
            f"field {fld.name!r} has dtype {fld.dtype.name}, expected floating point",
            offset=fld.dtype_at,
        )
    arr = np.frombuffer(raw, fld.dtype, math.prod(fld.shape), fld.offset)
    if floating:
        finite = np.isfinite(arr)
        if not finite.all():
            k = int(np.argmin(finite))
            raise FormatError(
                path,
                f"field {fld.name!r}: non-finite value {float(arr[k])!r} at flat index {k}",
                offset=fld.offset + fld.dtype.itemsize * k,
            )
        arr = arr.astype(np.float64)
    return arr.reshape(fld.shape)


def _shape_error(path, fld: _Field, want: str) -> FormatError:
    return FormatError(
        path,
        f"field {fld.name!r} has shape {list(fld.shape)}, expected {want}",
        offset=fld.shape_at,
    )


def _first(path, fld: _Field, bad: np.ndarray, what: str) -> None:
    """Raise at the first element where ``bad`` holds (flat C order)."""
    if bad.any():
        k = int(np.argmax(bad.reshape(-1)))
        raise FormatError(
            path,
            f"field {fld.name!r}: {what} at flat index {k}",
            offset=fld.offset + fld.dtype.itemsize * k,
        )


def read_rgl(path, *, clip: bool = True) -> RglTable:
    """Read an isotropic RGB RGL-EPFL ``.bsdf`` file as an :class:`RglTable`.

    Args:
        path: the file.
        clip: clip negative interpolated ``rgb`` to 0 (brdf-loader, pbrt); ``False``
            keeps them (Mitsuba).

    Raises:
        FormatError: naming the file and the byte offset, for a short or unknown
            header, a truncated field table, an unknown dtype code, data past the
            end of the file, a missing field or a wrong shape or dtype, a
            non-finite value, a non-increasing ``theta_i``/``phi_i`` grid, a
            negative ``ndf``/``vndf``, a VNDF slice with no mass, a ``sigma`` that
            is not positive; and for spectral or anisotropic files (unsupported).
    """
    path = os.fspath(path)
    with open(path, "rb") as fh:
        raw = fh.read()
    fields = _read_table(path, raw)

    if "rgb" not in fields and "spectra" in fields:
        raise FormatError(
            path,
            "spectral RGL files (field 'spectra') are not supported; use the material's "
            "_rgb.bsdf version",
            offset=fields["spectra"].entry,
        )
    for name in ("theta_i", "phi_i", "ndf", "sigma", "vndf", "rgb", "jacobian"):
        if name not in fields:
            raise FormatError(
                path,
                f"no field {name!r} among the {len(fields)} fields of the table "
                f"({', '.join(fields) or 'none'})",
                offset=14,
            )
    f = fields
    for name, nd in (("theta_i", 1), ("phi_i", 1), ("ndf", 2), ("sigma", 2), ("vndf", 4)):
        if len(f[name].shape) != nd:
            raise _shape_error(path, f[name], f"{nd} dimensions")
    n_phi, n_theta = f["phi_i"].shape[0], f["theta_i"].shape[0]
    if n_phi > 2:
        raise FormatError(
            path,
            f"anisotropic RGL files ({n_phi} phi_i values) are not supported; only "
            "isotropic ones (1 or 2)",
            offset=f["phi_i"].shape_at,
        )
    if n_phi < 1 or n_theta < 1:
        raise _shape_error(path, f["phi_i"] if n_phi < 1 else f["theta_i"], "at least 1 value")
    for name in ("ndf", "sigma"):
        if min(f[name].shape) < 2:
            raise _shape_error(path, f[name], "[ny >= 2, nx >= 2]")
    vs = f["vndf"].shape
    if vs[:2] != (n_phi, n_theta) or min(vs[2:]) < 2:
        raise _shape_error(path, f["vndf"], f"[{n_phi}, {n_theta}, ny >= 2, nx >= 2]")
    rs = f["rgb"].shape
    if len(rs) != 5 or rs[:3] != (n_phi, n_theta, 3) or min(rs[3:]) < 2:
        raise _shape_error(path, f["rgb"], f"[{n_phi}, {n_theta}, 3, ny >= 2, nx >= 2]")
    if f["jacobian"].shape != (1,):
        raise _shape_error(path, f["jacobian"], "[1]")

    theta_i = _array(path, raw, f["theta_i"])
    phi_i = _array(path, raw, f["phi_i"])
    for fld, grid in ((f["theta_i"], theta_i), (f["phi_i"], phi_i)):
        # index k + 1 is the first value not above its predecessor
        bad = np.concatenate([[False], np.diff(grid) <= 0])
        _first(path, fld, bad, "the grid is not strictly increasing")
    _first(
        path,
        f["theta_i"],
        (theta_i < 0) | (theta_i > np.pi / 2 + 1e-6),
        "an incidence angle outside [0, pi/2]",
    )
    ndf = _array(path, raw, f["ndf"])
    _first(path, f["ndf"], ndf < 0, "a negative NDF value")
    sigma = _array(path, raw, f["sigma"])
    _first(path, f["sigma"], sigma <= 0, "a projected area that is not positive")
    vndf = _array(path, raw, f["vndf"])
    _first(path, f["vndf"], vndf < 0, "a negative VNDF value")
    empty = np.zeros(vndf.shape, bool)
    empty[..., 0, 0] = ~(vndf.sum(axis=(2, 3)) > 0)
    _first(path, f["vndf"], empty, "a (phi_i, theta_i) slice with no mass starts")
    rgb = _array(path, raw, f["rgb"])
    if f["jacobian"].dtype.kind not in "ui":
        raise FormatError(
            path,
            f"field 'jacobian' has dtype {f['jacobian'].dtype.name}, expected an integer flag",
            offset=f["jacobian"].dtype_at,
        )
    jac = _array(path, raw, f["jacobian"], floating=False)
    description = ""
    if "description" in f and f["description"].dtype == np.uint8:
        text = _array(path, raw, f["description"], floating=False).tobytes()
        description = text.decode("utf-8", errors="replace").rstrip("\0").strip()
    return RglTable(
        theta_i,
        phi_i,
        ndf,
        sigma,
        vndf,
        rgb,
        jacobian=bool(jac[0]),
        clip=clip,
        description=description,
    )


# -- the interpolants ---------------------------------------------------------------------------
def _normalise_vndf(vndf: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-slice density, conditional CDF (along u1) and marginal CDF (over rows), float64.

    Trapezoid rule in cell units, then all three divided by the slice total.
    """
    d = np.asarray(vndf, np.float64)
    cond = np.zeros_like(d)
    cond[..., 1:] = np.cumsum(0.5 * (d[..., :-1] + d[..., 1:]), axis=-1)
    rows = cond[..., -1]
    marg = np.zeros_like(rows)
    marg[..., 1:] = np.cumsum(0.5 * (rows[..., :-1] + rows[..., 1:]), axis=-1)
    total = marg[..., -1]
    return d / total[..., None, None], cond / total[..., None, None], marg / total[..., None]


def _atan2(y: Array, x: Array) -> Array:
    """``atan2(y, x)``, 0 where ``x^2 + y^2 <= eps^2`` (the pole), with finite gradients there.

    Double where: ``jnp.arctan2``'s gradient is ``0/0`` at the origin.
    """
    r2 = x * x + y * y
    ok = r2 > cos_floor(x.dtype) ** 2
    return jnp.where(ok, jnp.arctan2(jnp.where(ok, y, 0.0), jnp.where(ok, x, 1.0)), 0.0)


def _elevation(d: Array) -> Array:
    """``theta = 2 asin(|d - z| / 2)``, accurate near the pole (Mitsuba's ``elevation``)."""
    dz = jnp.stack([d[..., 0], d[..., 1], d[..., 2] - 1.0], axis=-1)
    return 2.0 * jnp.arcsin(0.5 * safe_norm(dz))


def _param(grid: Array, x: Array) -> tuple[Array, Array]:
    """Linear interpolation along a parameter axis: indices and weights, shape ``x.shape + (k,)``.

    ``k = 2`` (the interval around ``x``, weights clamped to ``[0, 1]``, so constant
    beyond the grid), or ``k = 1`` for a grid of one value. The grid is strictly
    increasing (checked on reading).
    """
    n = grid.shape[0]
    if n == 1:
        return jnp.zeros(x.shape + (1,), jnp.uint32), jnp.ones(x.shape + (1,), x.dtype)
    # the last interior grid value <= x, i.e. clip(searchsorted(grid, x, "right") - 1, 0, n - 2)
    inner = jnp.reshape(grid[1:-1], (1,) * x.ndim + (n - 2,))  # ranks explicit
    i0 = jnp.sum(inner <= x[..., None], axis=-1, dtype=jnp.uint32)
    g0, g1 = grid[i0], grid[i0 + 1]
    w1 = jnp.clip((x - g0) / (g1 - g0), 0.0, 1.0)
    return jnp.stack([i0, i0 + 1], axis=-1), jnp.stack([1 - w1, w1], axis=-1)


def _cell(u: Array, n: int) -> tuple[Array, Array]:
    """Cell ``o = min(floor(u (n-1)), n-2)`` and the fraction within it, for ``u`` in [0, 1].

    Unsigned indices: JAX then skips its negative-index wrapping in every gather.
    """
    p = u * (n - 1)
    o = jnp.clip(jnp.floor(p), 0, n - 2)
    return o.astype(jnp.uint32), p - o


#: Offsets of the four corners of a cell, in the order 00, 01 (x + 1), 10 (y + 1), 11.
_DY = np.array([0, 0, 1, 1], np.uint32)
_DX = np.array([0, 1, 0, 1], np.uint32)


def _offsets(o: Array, d: np.ndarray) -> Array:
    """``o[..., None] + d``, with the ranks made equal (strict rank promotion)."""
    return o[..., None] + jnp.reshape(d, (1,) * o.ndim + d.shape)


def _corner_weights(x: Array, y: Array) -> Array:
    """Bilinear weights ``(..., 4)`` of the corners 00, 01, 10, 11 at fractions ``(x, y)``."""
    return jnp.stack([(1 - x) * (1 - y), x * (1 - y), (1 - x) * y, x * y], axis=-1)


def _bilinear(grid: Array, ux: Array, uy: Array) -> Array:
    """A ``(ny, nx)`` grid on [0, 1]^2 at ``(ux, uy)``: ``x`` along the last axis."""
    ny, nx = grid.shape
    ox, x = _cell(ux, nx)
    oy, y = _cell(uy, ny)
    corners = grid[_offsets(oy, _DY), _offsets(ox, _DX)]  # (..., 4), one gather
    return jnp.sum(_corner_weights(x, y) * corners, axis=-1)


def _blend(arr: Array, slices: tuple[Array, Array, Array], *idx: Array) -> Array:
    """``sum_k w_k arr[p_k, t_k, *idx]`` over the parameter slices ``(p, t, w)``, each ``(..., K)``.

    ``idx`` index the grid axes (shape ``(..., J)``); the result is ``(..., J) + arr``'s
    trailing axes, in one gather.
    """
    p, t, w = slices
    cell = tuple(i[..., None, :] for i in idx)
    vals = arr[(p[..., None], t[..., None]) + cell]  # (..., K, J) + rest
    rest = arr.ndim - 2 - len(idx)
    return jnp.sum(w[(...,) + (None,) * (1 + rest)] * vals, axis=-2 - rest)


class RglTable(eqx.Module):
    r"""A measured isotropic BRDF of the RGL-EPFL database, evaluated in JAX.

    Called like every brdffit model: ``table(wi, wo)`` with local-frame unit
    vectors ``(..., 3)`` (normal ``+z``, ``wi`` toward the light, ``wo`` toward the
    viewer) returns ``f`` in sr^-1, shape ``(..., 3)`` (linear sRGB), **without**
    the cosine factor:

    .. math::
        f(w_i, w_o) = \frac{T(w_o \to w_i)}{\cos\theta_i},

    where ``T`` is the table's ``f cos theta_i`` conditioned on the viewer ``wo``
    (see :mod:`brdffit.io._rgl` for the steps). ``f = 0`` where
    ``cos theta_o <= 0`` or ``cos theta_i <= eps`` (machine epsilon of the
    directions' dtype, which guards the division). Not reciprocal: the table is
    measured per viewing direction.

    Computes in the dtype of the directions (float32 or float64); jittable and
    vmappable. Values and gradients with respect to the directions are finite
    everywhere, including the normal, the horizon and ``wi = -wo`` (zero where
    ``f`` is masked). Kinks: the interpolant is piecewise bilinear in warped
    coordinates, so the gradient jumps across grid lines; ``u = sqrt(2 theta/pi)``
    has an infinite slope at ``theta = 0``, so the gradient is large (finite; zero
    exactly there) near the mirror direction (``theta_m -> 0``) and for a viewer
    near the normal. Toward grazing incidence ``f`` grows like ``1/cos theta_i``
    wherever the table's ``f cos theta_i`` does not vanish there.

    From a file: ``brdffit.load("x_rgb.bsdf", table=True)`` or :func:`read_rgl`.

    Args:
        theta_i, phi_i: the parameter grids ``[T]``, ``[P]`` (radians, strictly increasing).
        ndf, sigma: ``[ny, nx]`` grids of the NDF and the projected area.
        vndf: ``[P, T, ny, nx]`` visible NDF, unnormalised (normalised here).
        rgb: ``[P, T, 3, ny, nx]`` linear sRGB values.
        jacobian: apply the ``ndf / (4 sigma)`` factor (the file's ``jacobian``).
        clip: clip negative interpolated ``rgb`` to 0.
        description: the file's text.
    """

    theta_i: Array
    phi_i: Array
    ndf: Array
    sigma: Array
    vndf: Array  # [P, T, ny, nx, 2]: normalised density and conditional CDF along u1
    vndf_rows: Array  # [P, T, ny, 2]: normalised row totals and marginal CDF over rows
    rgb: Array  # [P, T, ny, nx, 3]: channel last, gathered in one lookup
    jacobian: bool = eqx.field(static=True)
    clip: bool = eqx.field(static=True)
    description: str = eqx.field(static=True)
    name: ClassVar[str] = "rgl-table"

    def __init__(
        self,
        theta_i: ArrayLike,
        phi_i: ArrayLike,
        ndf: ArrayLike,
        sigma: ArrayLike,
        vndf: ArrayLike,
        rgb: ArrayLike,
        *,
        jacobian: bool = True,
        clip: bool = True,
        description: str = "",
    ):
        theta_i, phi_i = np.asarray(theta_i, np.float64), np.asarray(phi_i, np.float64)
        ndf, sigma = np.asarray(ndf, np.float64), np.asarray(sigma, np.float64)
        vndf, rgb = np.asarray(vndf, np.float64), np.asarray(rgb, np.float64)
        p, t = phi_i.shape + theta_i.shape if phi_i.ndim == theta_i.ndim == 1 else (0, 0)
        if not (
            1 <= p <= 2
            and t >= 1
            and ndf.ndim == 2
            and sigma.ndim == 2
            and vndf.ndim == 4
            and vndf.shape[:2] == (p, t)
            and rgb.ndim == 5
            and rgb.shape[:3] == (p, t, 3)
            and min(ndf.shape + sigma.shape + vndf.shape[2:] + rgb.shape[3:]) >= 2
        ):
            raise ValueError(
                "`RglTable(...)`: expected theta_i [T], phi_i [P <= 2], ndf and sigma [ny, nx], "
                f"vndf [P, T, ny, nx] and rgb [P, T, 3, ny, nx], got {theta_i.shape}, "
                f"{phi_i.shape}, {ndf.shape}, {sigma.shape}, {vndf.shape}, {rgb.shape}."
            )
        if np.any(np.diff(theta_i) <= 0) or np.any(np.diff(phi_i) <= 0):
            raise ValueError("`RglTable(theta_i, phi_i)` must be strictly increasing.")
        if not (np.all(vndf >= 0) and np.all(vndf.sum(axis=(2, 3)) > 0) and np.all(sigma > 0)):
            raise ValueError(
                "`RglTable(vndf, sigma)`: vndf must be >= 0 with mass in every slice, sigma > 0."
            )
        d, cond, marg = _normalise_vndf(vndf)
        as_jnp = lambda a: jnp.asarray(a, jnp.result_type(float))  # noqa: E731
        self.theta_i, self.phi_i = as_jnp(theta_i), as_jnp(phi_i)
        self.ndf, self.sigma = as_jnp(ndf), as_jnp(sigma)
        self.vndf = as_jnp(np.stack([d, cond], axis=-1))
        self.vndf_rows = as_jnp(np.stack([cond[..., -1], marg], axis=-1))
        self.rgb = as_jnp(np.moveaxis(rgb, 2, -1))
        self.jacobian = bool(jacobian)
        self.clip = bool(clip)
        self.description = str(description)

    @property
    def channels(self) -> tuple[str, str, str]:
        return ("r", "g", "b")

    def __call__(self, wi: ArrayLike, wo: ArrayLike) -> Array:
        """``f(wi, wo)`` in sr^-1, shape ``(..., 3)``, without the cosine; conditioned on ``wo``."""
        check_directions("wi", wi)
        check_directions("wo", wo)
        dtype = float_dtype(wi, wo)
        wi, wo = jnp.broadcast_arrays(jnp.asarray(wi, dtype), jnp.asarray(wo, dtype))
        return _evaluate(self, wi, wo)  # compiled once per shape and dtype, also when eager

    def channels_first(self, wi: ArrayLike, wo: ArrayLike) -> Array:
        """``f(wi, wo)`` with the channel axis first, shape ``(3, ...)``."""
        return jnp.moveaxis(self(wi, wo), -1, 0)

    def _masked(self, wi: Array, wo: Array) -> Array:
        """``f`` of same-shape, same-dtype directions: the table over ``cos theta_i``, masked."""
        dtype = wi.dtype
        valid = (wo[..., 2] > 0) & (wi[..., 2] > cos_floor(dtype))
        # double where: masked pairs (including wi = -wo) are evaluated at (+z, +z)
        zhat = jnp.asarray([0.0, 0.0, 1.0], dtype)
        a = jnp.where(valid[..., None], wo, zhat)  # the conditioned direction (viewer)
        b = jnp.where(valid[..., None], wi, zhat)
        value = self._cos_weighted(a, b, dtype)
        f = value / b[..., 2:3]  # b.z > eps where valid, 1 elsewhere
        return jnp.where(valid[..., None], f, 0.0)

    def _cos_weighted(self, a: Array, b: Array, dtype) -> Array:
        """The table's value ``f cos theta_b`` conditioned on ``a``, both above the horizon."""
        cast = lambda x: x.astype(dtype)  # noqa: E731
        vndf, rows, rgb = cast(self.vndf), cast(self.vndf_rows), cast(self.rgb)

        # spherical coordinates of a and of the microfacet normal m; m.z > 0 here
        m = a + b
        m = m / safe_norm(m)[..., None]
        theta_a, phi_a = _elevation(a), _atan2(a[..., 1], a[..., 0])
        theta_m, phi_m = _elevation(m), _atan2(m[..., 1], m[..., 0])
        # unit-square coordinates: u(theta) = sqrt(2 theta / pi), v(phi) = (phi + pi) / 2 pi
        u_a = (safe_sqrt(theta_a * (2 / jnp.pi)), (phi_a + jnp.pi) / (2 * jnp.pi))
        v_m = (phi_m - phi_a + jnp.pi) / (2 * jnp.pi)
        u_m = (safe_sqrt(theta_m * (2 / jnp.pi)), v_m - jnp.floor(v_m))  # isotropic: relative

        # the (phi_i, theta_i) slices around a, K = 1, 2 or 4 of them, and their weights
        pk, pw = _param(cast(self.phi_i), phi_a)
        tk, tw = _param(cast(self.theta_i), theta_a)
        shape = pw.shape[:-1] + (pw.shape[-1] * tw.shape[-1],)
        slices = (
            jnp.broadcast_to(pk[..., :, None], shape[:-1] + (pk.shape[-1], tk.shape[-1])),
            jnp.broadcast_to(tk[..., None, :], shape[:-1] + (pk.shape[-1], tk.shape[-1])),
            pw[..., :, None] * tw[..., None, :],
        )
        slices = tuple(x.reshape(shape) for x in slices)

        # VNDF inversion at u_m on the blended, normalised slices (REFERENCE §9.1)
        ny, nx = vndf.shape[2:4]
        ox, x = _cell(u_m[0], nx)
        oy, y = _cell(u_m[1], ny)
        cell = _blend(vndf, slices, _offsets(oy, _DY), _offsets(ox, _DX))  # (..., 4, 2)
        d, cdf = cell[..., 0], cell[..., 1]
        row = _blend(rows, slices, _offsets(oy, _DY[1:3]))  # rows oy, oy + 1: (..., 2, 2)
        r0, r1, marg0 = row[..., 0, 0], row[..., 1, 0], row[..., 0, 1]
        c0 = (1 - y) * d[..., 0] + y * d[..., 2]
        c1 = (1 - y) * d[..., 1] + y * d[..., 3]
        num = x * (c0 + 0.5 * x * (c1 - c0)) + (1 - y) * cdf[..., 0] + y * cdf[..., 2]
        den = (1 - y) * r0 + y * r1
        ok = den > jnp.finfo(dtype).tiny  # two rows without mass: s1 = 0
        s1 = jnp.where(ok, num / jnp.where(ok, den, 1.0), 0.0)
        s2 = y * (r0 + 0.5 * y * (r1 - r0)) + marg0

        # rgb at s on the blended slices, all channels at once
        gy, gx = rgb.shape[2:4]
        sx, fx = _cell(s1, gx)
        sy, fy = _cell(s2, gy)
        corners = _blend(rgb, slices, _offsets(sy, _DY), _offsets(sx, _DX))  # (..., 4, 3)
        value = jnp.sum(_corner_weights(fx, fy)[..., None] * corners, axis=-2)
        if self.clip:
            value = jnp.maximum(value, 0.0)  # out-of-gamut spectra give small negatives
        if self.jacobian:
            # NDF over four times the projected area of the conditioned direction
            ratio = _bilinear(cast(self.ndf), *u_m) / (4 * _bilinear(cast(self.sigma), *u_a))
            value = value * ratio[..., None]
        return value


@eqx.filter_jit
def _evaluate(table: RglTable, wi: Array, wo: Array) -> Array:
    return table._masked(wi, wo)


def _uniform_hemisphere(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` directions uniform in solid angle on the upper hemisphere, ``cos theta`` in (0, 1]."""
    z = 1.0 - rng.random(n)
    phi = 2 * np.pi * rng.random(n)
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


def load_rgl(
    path, *, n: int = 20000, seed: int = 0, table: bool = False, clip: bool = True
) -> Samples | RglTable:
    """Read an RGL ``_rgb.bsdf`` file as :class:`Samples` drawn from its table (or the table).

    The ``n`` direction pairs are independent and uniform in solid angle: ``wi``
    and ``wo`` each uniform over the upper hemisphere (not stratified), drawn with
    ``numpy.random.default_rng(seed)``. Values are :class:`RglTable` evaluated
    there (``f`` in sr^-1, channels ``r, g, b``, conditioned on ``wo``), in JAX's
    default float dtype. A uniform design puts few samples in a narrow specular
    peak.

    Args:
        n: number of samples, at least 1.
        seed: the seed of the directions.
        table: return the :class:`RglTable` instead (``n`` and ``seed`` unused).
        clip: clip negative interpolated ``rgb`` to 0 (see :func:`read_rgl`).
    """
    tab = read_rgl(path, clip=clip)
    if table:
        return tab
    if not isinstance(n, int | np.integer) or isinstance(n, bool) or n < 1:
        raise ValueError(f"`load(n=...)` must be an integer >= 1, got {n!r}.")
    rng = np.random.default_rng(seed)
    dtype = jnp.result_type(float)
    wi = jnp.asarray(_uniform_hemisphere(rng, int(n)), dtype)
    wo = jnp.asarray(_uniform_hemisphere(rng, int(n)), dtype)
    values = jax.block_until_ready(tab(wi, wo))
    n_negative = int(np.sum(np.any(np.asarray(values) < 0, axis=-1)))
    notes = (
        ("description", tab.description),
        ("sampling", "uniform hemisphere pair"),
        ("conditioned_on", "wo"),
        ("n", str(n)),
        ("seed", str(seed)),
        ("clip", str(clip)),
    )
    meta = SampleMeta(source=os.fspath(path), format="rgl", n_negative=n_negative, notes=notes)
    log.info("%s: %d samples of %r", path, n, tab.description)
    return Samples(wi, wo, values, channels=("r", "g", "b"), meta=meta)


__all__ = ["RglTable", "load_rgl", "read_rgl"]
