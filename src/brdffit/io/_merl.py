"""MERL BRDF database ``.binary`` files (Matusik et al. 2003), read and write.

Layout (REFERENCE §4): three little-endian ``int32`` dimensions ``90, 90, 180``
(``theta_h, theta_d, phi_d``), then ``3 * 1,458,000`` little-endian ``float64``
values, all red, then all green, then all blue; 34,992,012 bytes. Stored values
times ``(1/1500, 1.15/1500, 1.66/1500)`` are ``f`` in sr^-1. Negative values mark
invalid cells. The index mappings and cell centres live in
:mod:`brdffit._merl_table`, shared with :class:`brdffit.MerlTable`.
"""

from __future__ import annotations

import logging
import os

import jax
import numpy as np

from .._atomic import atomic_open
from .._merl_table import (
    MERL_CELLS,
    MERL_SCALE,
    MERL_SHAPE,
    MerlTable,
    above_horizon,
    cell_centre_dirs,
    cell_solid_angle,
    model_to_table,
)
from .._samples import SampleMeta, Samples
from ._errors import FormatError

log = logging.getLogger("brdffit.io")

HEADER_BYTES = 12
FILE_BYTES = HEADER_BYTES + 3 * MERL_CELLS * 8  # 34,992,012


def _scale() -> np.ndarray:
    return np.asarray(MERL_SCALE, np.float64)[:, None, None, None]


def read_merl(path) -> np.ndarray:
    """The table of a MERL file: ``(3, 90, 90, 180)`` float64 ``[channel, theta_h, theta_d,
    phi_d]`` in sr^-1 (scaled), negative where the file marks a cell invalid.

    Raises:
        FormatError: naming the file and the byte offset, for a short header,
            dimensions other than ``90, 90, 180``, a truncated or over-long data
            block, or a NaN/infinite value.
    """
    path = os.fspath(path)
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        if size < HEADER_BYTES:
            raise FormatError(
                path,
                f"truncated header: {size} bytes, a MERL file starts with 3 int32",
                offset=size,
            )
        dims = np.frombuffer(fh.read(HEADER_BYTES), "<i4")
        for k, (got, want) in enumerate(zip(dims.tolist(), MERL_SHAPE)):
            if got != want:
                raise FormatError(
                    path,
                    f"dimensions {tuple(dims.tolist())}, expected {MERL_SHAPE} "
                    "(theta_h, theta_d, phi_d)",
                    offset=4 * k,
                )
        if size < FILE_BYTES:
            raise FormatError(
                path,
                f"truncated: the data ends at byte {size}; a 90x90x180 table needs "
                f"{FILE_BYTES:,} bytes",
                offset=size,
            )
        if size > FILE_BYTES:
            raise FormatError(
                path,
                f"{size - FILE_BYTES} bytes of trailing data after the table",
                offset=FILE_BYTES,
            )
        raw = np.frombuffer(fh.read(FILE_BYTES - HEADER_BYTES), "<f8")
    if raw.size != 3 * MERL_CELLS:  # the file changed under us
        raise FormatError(path, "truncated while reading", offset=HEADER_BYTES + 8 * raw.size)
    finite = np.isfinite(raw)
    if not finite.all():
        k = int(np.argmin(finite))
        raise FormatError(path, f"non-finite value {float(raw[k])!r}", offset=HEADER_BYTES + 8 * k)
    return raw.reshape((3,) + MERL_SHAPE) * _scale()


def write_merl(table, path) -> None:
    """Write a ``(3, 90, 90, 180)`` table in sr^-1 as a MERL file, atomically.

    Values are divided by the channel scales; negative entries stay negative
    (invalid cells).
    """
    arr = np.asarray(table, np.float64)
    if arr.shape != (3,) + MERL_SHAPE:
        raise ValueError(f"`write_merl(table)` must have shape (3, 90, 90, 180), got {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError("`write_merl(table)` must be finite (mark invalid cells negative).")
    raw = (arr / _scale()).astype("<f8")
    with atomic_open(path) as fh:
        fh.write(np.asarray(MERL_SHAPE, "<i4").tobytes())
        fh.write(raw.tobytes())


def save_merl(obj, path) -> None:
    """Write a model, a :class:`MerlTable` or a table array as a MERL file.

    A model is evaluated at every cell centre (:func:`brdffit._merl_table.model_to_table`);
    cells whose centre is below the horizon are written as ``-1``.
    """
    if isinstance(obj, MerlTable):
        table = np.asarray(obj.table)
    elif isinstance(obj, Samples):
        raise ValueError(
            "`save(samples, '.binary')`: a MERL file is a full grid; save a model or a MerlTable "
            "there, and samples as .csv or .npz."
        )
    elif callable(obj):  # any model, or another measured table
        table = model_to_table(obj)
    else:
        table = obj
    write_merl(table, path)


#: ``load(..., weights=...)`` for MERL files.
WEIGHTS = ("solid-angle", "none")


def load_merl(
    path,
    *,
    stride: int = 1,
    n: int | None = None,
    seed: int = 0,
    table: bool = False,
    weights: str = "solid-angle",
) -> Samples | MerlTable:
    """Read a MERL file as :class:`Samples` of its valid cells (or as a :class:`MerlTable`).

    Each kept cell becomes one sample at the cell centre (``phi_h = 0``; see
    :mod:`brdffit._merl_table`), values ``f`` in sr^-1, channels ``r, g, b``.
    Cells with a negative value in any channel (invalid), and cells whose centre
    has ``wi`` or ``wo`` at or below the horizon, are dropped and counted in
    ``meta.n_dropped`` (split in ``meta.notes``).

    Args:
        stride: keep every ``stride``-th cell in flat index order (before
            dropping invalid ones), so the geometry does not depend on the material.
        n: then keep a random subset of ``n`` valid cells, without replacement.
        seed: the seed of that subset (``numpy.random.default_rng``).
        table: return a :class:`MerlTable` of the whole file instead.
        weights: ``"solid-angle"`` (default): each sample carries the measure ``Omega``
            of the direction pairs its cell stands for
            (:func:`brdffit.merl.cell_solid_angle`), as ``weight = sqrt(Omega / mean
            Omega)``: the weight multiplies the residual, so a fit's sum of squares
            approximates the integral over ``(wi, wo)`` instead of counting the cells,
            which crowd the specular peak. ``"none"``: no weights.
    """
    if weights not in WEIGHTS:
        raise ValueError(f"`load(weights=...)` must be one of {WEIGHTS}, got {weights!r}.")
    tab = read_merl(path)
    if table:
        return MerlTable(tab)
    if not isinstance(stride, int | np.integer) or stride < 1:
        raise ValueError(f"`load(stride=...)` must be an integer >= 1, got {stride!r}.")
    flat = tab.reshape(3, MERL_CELLS)
    idx = np.arange(0, MERL_CELLS, int(stride))
    valid = np.all(flat[:, idx] >= 0, axis=0)
    above = above_horizon(idx)
    keep = idx[valid & above]
    n_invalid = int(np.sum(~valid))
    n_below = int(np.sum(valid & ~above))
    if n is not None:
        if not isinstance(n, int | np.integer) or not 1 <= n <= keep.size:
            raise ValueError(
                f"`load(n=...)` must be an integer in [1, {keep.size}] (the valid cells), "
                f"got {n!r}."
            )
        rng = np.random.default_rng(seed)
        keep = np.sort(rng.choice(keep, size=int(n), replace=False))
    wi, wo = cell_centre_dirs(keep)
    notes = (
        ("cells", str(idx.size)),
        ("invalid", str(n_invalid)),
        ("below_horizon", str(n_below)),
        ("stride", str(stride)),
    )
    if n is not None:
        notes += (("n", str(n)), ("seed", str(seed)))
    meta = SampleMeta(
        source=os.fspath(path), format="merl", n_dropped=n_invalid + n_below, notes=notes
    )
    log.info("%s: dropped %d invalid and %d below-horizon cells", path, n_invalid, n_below)
    # host arrays put on the device (jnp.asarray compiles a staging program per shape)
    values = jax.device_put(flat[:, keep].T)
    weight = None
    if weights == "solid-angle":
        omega = cell_solid_angle(keep)
        weight = jax.device_put(np.sqrt(omega / omega.mean()))
    return Samples(
        jax.device_put(wi), jax.device_put(wo), values, weight, channels=("r", "g", "b"), meta=meta
    )


__all__ = ["read_merl", "write_merl", "save_merl", "load_merl", "FILE_BYTES"]
