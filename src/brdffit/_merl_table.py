r"""The MERL BRDF grid (Matusik et al. 2003) and :class:`MerlTable`, a tabulated BRDF.

This module is the single home of the MERL index mappings (REFERENCE §4, checked
against the public ``BRDFRead.cpp``); :mod:`brdffit.io` imports them from here.

The table is indexed by the Rusinkiewicz angles ``(theta_h, theta_d, phi_d)``
(``phi_h`` drops out for isotropic materials), 90 x 90 x 180 cells:

.. math::
    i_h = \lfloor 90 \sqrt{\theta_h / (\pi/2)} \rfloor, \quad
    i_d = \lfloor 90\, \theta_d / (\pi/2) \rfloor, \quad
    i_\phi = \lfloor 180\, \phi_d / \pi \rfloor \ (\phi_d \mathrel{+}= \pi \text{ if } \phi_d < 0),

each clamped to its range, with ``i_h = 0`` for ``theta_h <= 0``. The flat index
is ``i_phi + 180 i_d + 180*90 i_h``. Stored values times ``MERL_SCALE`` (R, G, B)
are ``f`` in sr^-1 (without the cosine). Negative values mark invalid cells.

**Cell centres.** A cell maps back to the angles at the middle of its index
interval: ``theta_h = ((i_h + 1/2)/90)^2 pi/2`` (the non-linear mapping inverted),
``theta_d = (i_d + 1/2)/90 pi/2``, ``phi_d = (i_phi + 1/2)/180 pi`` and
``phi_h = 0``. These angles map back to the same cell, so reading a table and
writing it again is exact.

**Cell measure.** The grid is far from uniform in directions: ``theta_h`` is sampled
on a square-root scale, so the cells crowd the specular peak. The measure of the
direction pairs ``(wi, wo)`` a cell stands for follows from the Jacobian of the
half/difference parametrisation, :math:`d\omega_i\, d\omega_o = 4 \cos\theta_d\,
d\omega_h\, d\omega_d` (for fixed ``h`` the map ``d -> wi`` is a rotation, and
``dw_o = 4 (wo.h) dw_h`` at fixed ``wi``), integrated over the cell's intervals, over
``phi_h`` (isotropy: ``2 pi``) and over both ``phi_d`` and ``phi_d + pi``
(reciprocity: 2):

.. math::
    \Omega = 16 \pi\, [\cos\theta_{h,0} - \cos\theta_{h,1}]\,
              \tfrac12 [\sin^2\theta_{d,1} - \sin^2\theta_{d,0}]\,
              \Delta\phi_d \quad (\text{sr}^2),

with ``theta_h`` at the cell's ends ``(i_h/90)^2 pi/2`` and ``((i_h + 1)/90)^2 pi/2``
(:func:`cell_solid_angle`). A sum over cells weighted by ``Omega`` approximates the
integral over ``(wi, wo)``: the cells of the last ``theta_h`` row stand for 1.8 million
times the measure of those of the first (an unweighted sum counts them alike).
"""

from __future__ import annotations

import functools
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

from ._frame import dirs_to_half_diff, half_diff_to_dirs
from ._jit import filter_jit
from ._models import directions

#: Cells along ``(theta_h, theta_d, phi_d)``.
MERL_SHAPE = (90, 90, 180)
#: Number of cells per channel, 1,458,000.
MERL_CELLS = 90 * 90 * 180
#: Stored value times this (R, G, B) gives f in sr^-1.
MERL_SCALE = (1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0)
#: The value written for cells below the horizon (any negative value is invalid).
MERL_INVALID = -1.0


def theta_h_index(theta_h: ArrayLike) -> Array:
    """Non-linear ``theta_h`` cell index: ``floor(90 sqrt(theta_h/(pi/2)))`` in ``[0, 89]``."""
    theta_h = jnp.asarray(theta_h)
    pos = theta_h > 0
    u = jnp.sqrt(jnp.where(pos, theta_h, 0.0) / (jnp.pi / 2))  # double where: sqrt(0) only
    i = jnp.clip(jnp.floor(u * MERL_SHAPE[0]), 0, MERL_SHAPE[0] - 1).astype(jnp.int32)
    return jnp.where(pos, i, 0)


def theta_d_index(theta_d: ArrayLike) -> Array:
    """Linear ``theta_d`` cell index: ``floor(90 theta_d/(pi/2))`` in ``[0, 89]``."""
    theta_d = jnp.asarray(theta_d)
    i = jnp.floor(theta_d / (jnp.pi / 2) * MERL_SHAPE[1])
    return jnp.clip(i, 0, MERL_SHAPE[1] - 1).astype(jnp.int32)


def phi_d_index(phi_d: ArrayLike) -> Array:
    """``phi_d`` cell index after folding by reciprocity (``+pi`` if negative), in ``[0, 179]``."""
    phi_d = jnp.asarray(phi_d)
    phi_d = jnp.where(phi_d < 0, phi_d + jnp.pi, phi_d)
    i = jnp.floor(phi_d / jnp.pi * MERL_SHAPE[2])
    return jnp.clip(i, 0, MERL_SHAPE[2] - 1).astype(jnp.int32)


def flat_index(theta_h: ArrayLike, theta_d: ArrayLike, phi_d: ArrayLike) -> Array:
    """Flat cell index ``i_phi + 180 i_d + 180*90 i_h`` of Rusinkiewicz angles (radians)."""
    nd, npd = MERL_SHAPE[1], MERL_SHAPE[2]
    return phi_d_index(phi_d) + npd * theta_d_index(theta_d) + npd * nd * theta_h_index(theta_h)


def dirs_to_index(wi: ArrayLike, wo: ArrayLike) -> Array:
    """Flat MERL cell index of direction pairs ``(..., 3)`` (local frame), shape ``(...)``.

    Uses :func:`brdffit._frame.dirs_to_half_diff`, which is finite at ``+z``
    (``atan2(0, 0) = 0``): no division by ``sin theta``, unlike some ports.
    """
    theta_h, _, theta_d, phi_d = dirs_to_half_diff(wi, wo)
    return flat_index(theta_h, theta_d, phi_d)


def cell_centre_angles(index: ArrayLike | None = None) -> tuple[np.ndarray, ...]:
    """``(theta_h, theta_d, phi_d)`` in radians (float64 numpy) at the centres of cells.

    ``index`` is an array of flat cell indices; ``None`` means all cells in flat order.
    """
    idx = np.arange(MERL_CELLS) if index is None else np.asarray(index, np.int64)
    nh, nd, npd = MERL_SHAPE
    ih, rest = np.divmod(idx, nd * npd)
    itd, ipd = np.divmod(rest, npd)
    theta_h = ((ih + 0.5) / nh) ** 2 * (np.pi / 2)  # inverse of the sqrt mapping
    theta_d = (itd + 0.5) / nd * (np.pi / 2)
    phi_d = (ipd + 0.5) / npd * np.pi
    return theta_h, theta_d, phi_d


@functools.cache
def _grid_dirs(dtype: np.dtype) -> tuple[np.ndarray, np.ndarray]:
    theta_h, theta_d, phi_d = (a.astype(dtype) for a in cell_centre_angles())
    wi, wo = jax.jit(half_diff_to_dirs)(theta_h, np.zeros_like(theta_h), theta_d, phi_d)
    wi, wo = np.asarray(wi), np.asarray(wo)
    wi.setflags(write=False)
    wo.setflags(write=False)
    return wi, wo


def cell_centre_dirs(index: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(wi, wo)`` unit vectors ``(N, 3)`` at the cell centres (``phi_h = 0``).

    Computed once per process for the whole grid (in JAX's default float dtype,
    by :func:`brdffit._frame.half_diff_to_dirs`) and indexed; read-only numpy arrays.
    """
    wi, wo = _grid_dirs(np.dtype(jnp.result_type(float)))
    if index is None:
        return wi, wo
    index = np.asarray(index, np.int64)
    return wi[index], wo[index]


def cell_solid_angle(index: ArrayLike | None = None) -> np.ndarray:
    """The measure ``Omega`` of the direction pairs each cell stands for, in sr^2.

    See the module docstring for the derivation; ``index`` as for
    :func:`cell_centre_angles` (``None``: every cell, in flat order). Float64 numpy.
    """
    idx = np.arange(MERL_CELLS) if index is None else np.asarray(index, np.int64)
    nh, nd, npd = MERL_SHAPE
    ih, rest = np.divmod(idx, nd * npd)
    itd, _ = np.divmod(rest, npd)
    h0, h1 = (ih / nh) ** 2 * (np.pi / 2), ((ih + 1) / nh) ** 2 * (np.pi / 2)
    d0, d1 = itd / nd * (np.pi / 2), (itd + 1) / nd * (np.pi / 2)
    d_phi = np.pi / npd
    return (
        16.0 * np.pi * (np.cos(h0) - np.cos(h1)) * 0.5 * (np.sin(d1) ** 2 - np.sin(d0) ** 2) * d_phi
    )


def above_horizon(index: ArrayLike | None = None) -> np.ndarray:
    """Boolean mask: both cell-centre directions are strictly above the horizon."""
    wi, wo = cell_centre_dirs(index)
    return (wi[:, 2] > 0) & (wo[:, 2] > 0)


@filter_jit
def _eval_model(model, wi, wo):
    return model(wi, wo)


def model_to_table(model, *, chunk: int = 1 << 18) -> np.ndarray:
    """Evaluate any model ``f(wi, wo)`` at every cell centre: ``(3, 90, 90, 180)`` in sr^-1.

    Cells whose centre lies below the horizon hold :data:`MERL_INVALID` (``-1``)
    divided by the channel scale, so that the stored value is exactly ``-1``.
    A model with one channel is broadcast to R, G and B. Evaluated in chunks of
    ``chunk`` cells (one compilation, the last chunk padded).
    """
    wi_all, wo_all = cell_centre_dirs()
    n = MERL_CELLS
    out = np.empty((n, 3), np.float64)
    for start in range(0, n, chunk):
        stop = min(start + chunk, n)
        wi, wo = wi_all[start:stop], wo_all[start:stop]
        pad = chunk - (stop - start)
        if pad:
            wi = np.concatenate([wi, np.broadcast_to(wi[:1], (pad, 3))])
            wo = np.concatenate([wo, np.broadcast_to(wo[:1], (pad, 3))])
        f = np.asarray(_eval_model(model, wi, wo))[: stop - start]
        if f.ndim != 2 or f.shape[1] not in (1, 3):
            raise ValueError(
                f"`model_to_table(model)`: a MERL table holds 1 or 3 channels; the model "
                f"returned shape {f.shape[1:]} per direction pair."
            )
        out[start:stop] = f
    if not np.all(np.isfinite(out)):
        raise ValueError("`model_to_table(model)`: the model returned non-finite values.")
    scale = np.asarray(MERL_SCALE)
    out = np.where(above_horizon()[:, None], out, MERL_INVALID * scale)
    return np.ascontiguousarray(out.T).reshape((3,) + MERL_SHAPE)


@jax.jit
def _lookup(table: Array, wi: Array, wo: Array) -> Array:
    """Nearest-cell values ``(..., 3)``; 0 below the horizon and in invalid cells."""
    wi, wo = jnp.broadcast_arrays(wi, wo)
    idx = jax.lax.stop_gradient(dirs_to_index(wi, wo))
    flat = table.reshape(3, MERL_CELLS)
    vals = jnp.moveaxis(jnp.take(flat, idx, axis=1), 0, -1).astype(wi.dtype)  # (..., 3)
    valid = jnp.all(vals >= 0, axis=-1) & (wi[..., 2] > 0) & (wo[..., 2] > 0)
    return jnp.where(valid[..., None], vals, 0.0)


class MerlTable(eqx.Module):
    """A measured BRDF on the MERL grid, evaluated by nearest-cell lookup in JAX.

    A measured table, not a model with parameters: called like every model,
    ``table(wi, wo)`` with local-frame unit vectors
    ``(..., 3)`` returns ``f`` in sr^-1, shape ``(..., 3)`` (R, G, B), without the
    cosine. ``f = 0`` where ``cos theta_i <= 0`` or ``cos theta_o <= 0`` and in
    invalid cells (any channel negative). Jittable and vmappable; piecewise
    constant, so its gradient with respect to the directions is zero.

    Args:
        table: ``(3, 90, 90, 180)`` array ``[channel, theta_h, theta_d, phi_d]``
            in sr^-1 (already scaled), negative where invalid. From a file:
            ``brdffit.load("x.binary", table=True)`` or
            ``MerlTable(brdffit.read_merl("x.binary"))``; from a model:
            :meth:`from_model`.
    """

    table: Array
    name: ClassVar[str] = "merl-table"

    def __init__(self, table: ArrayLike):
        arr = jnp.asarray(table)
        if arr.shape != (3,) + MERL_SHAPE:
            raise ValueError(
                f"`MerlTable(table)` must have shape (3, 90, 90, 180), got {arr.shape}."
            )
        if not jnp.issubdtype(arr.dtype, jnp.floating):
            raise ValueError(f"`MerlTable(table)` must be floating point, got {arr.dtype}.")
        self.table = arr

    @classmethod
    def from_model(cls, model) -> MerlTable:
        """Tabulate a model at the cell centres (see :func:`model_to_table`)."""
        return cls(model_to_table(model))

    @property
    def channels(self) -> tuple[str, str, str]:
        return ("r", "g", "b")

    def __call__(self, wi: ArrayLike, wo: ArrayLike) -> Array:
        """``f(wi, wo)`` in sr^-1, shape ``(..., 3)``, by nearest-cell lookup."""
        wi, wo = directions(wi, wo)
        return _lookup(self.table, wi, wo)


__all__ = [
    "MERL_CELLS",
    "MERL_INVALID",
    "MERL_SCALE",
    "MERL_SHAPE",
    "MerlTable",
    "above_horizon",
    "cell_centre_angles",
    "cell_centre_dirs",
    "cell_solid_angle",
    "dirs_to_index",
    "flat_index",
    "model_to_table",
    "phi_d_index",
    "theta_d_index",
    "theta_h_index",
]
