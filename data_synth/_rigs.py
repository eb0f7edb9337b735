r"""Measurement geometries: where a gonioreflectometer puts its light and detector.

Every geometry returns a :class:`Geometry`, the pair ``(wi, wo)`` of ``numpy``
float64 arrays of shape ``(N, 3)``: local-frame unit vectors (normal ``+z``),
``wi`` toward the light and ``wo`` toward the detector, both strictly above the
horizon (``z > 0``). Angles given to these functions are in **degrees**; theta
is measured from the normal, phi counter-clockwise from ``+x``.

The random geometries draw from their own seeded stream (see
:mod:`data_synth._random`): the same ``seed`` gives bit-identical directions.
"""

from __future__ import annotations

import numbers
from typing import NamedTuple

import numpy as np

import brdffit

from . import _batch
from ._random import check_seed, generator

#: Light elevations of the default in-plane scan, degrees.
IN_PLANE_THETA_I = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0)
#: Light elevations of the default hemisphere rig, degrees.
HEMISPHERE_THETA_I = (10.0, 30.0, 50.0, 70.0)
#: Draws per rejection round of :func:`half_vector_dense`.
_HALF_VECTOR_CHUNK = 1 << 15


class Geometry(NamedTuple):
    """Nominal direction pairs of a measurement, each ``(N, 3)`` float64, local frame."""

    wi: np.ndarray
    wo: np.ndarray


def _dirs(theta_rad, phi_rad) -> np.ndarray:
    """``brdffit.spherical_to_dir`` evaluated in float64 whatever JAX's default dtype."""
    theta_rad, phi_rad = np.broadcast_arrays(np.asarray(theta_rad, float), phi_rad)
    return _batch.call(brdffit.spherical_to_dir, theta_rad.ravel(), phi_rad.ravel())


def _degrees(api: str, name: str, value, lo: float, hi: float, *, lo_open=False) -> np.ndarray:
    """A 1-D float64 array of angles in degrees, checked to lie in ``[lo, hi)``."""
    arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"`{api}({name}=...)` must be a number or a 1-D list, got {value!r}.")
    below = (arr <= lo) if lo_open else (arr < lo)
    if not np.all(np.isfinite(arr)) or np.any(below) or np.any(arr >= hi):
        bracket = "(" if lo_open else "["
        raise ValueError(
            f"`{api}({name}=...)` must lie in {bracket}{lo:g}, {hi:g}) degrees, got {arr.tolist()}."
        )
    return arr


def _count(api: str, name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"`{api}({name}=...)` must be an integer >= 1, got {value!r}.")
    return int(value)


def in_plane(theta_i_deg=IN_PLANE_THETA_I, theta_o_deg=None) -> Geometry:
    r"""In-plane scans: the light at each ``theta_i``, the detector swept through the plane.

    The light sits at ``(theta_i, phi_i = 0)``. The detector moves in the plane of
    incidence (the x-z plane) and ``theta_o_deg`` is **signed**: a value
    ``t >= 0`` puts it at ``(theta_o = t, phi_o = 180°)``, on the far side of the
    normal where the mirror direction lies (the specular peak is at ``t = theta_i``);
    ``t < 0`` puts it at ``(|t|, phi_o = 0°)``, on the light's side (``t = -theta_i``
    is the retro-reflection direction).

    Args:
        theta_i_deg: light elevations, degrees in ``[0, 90)``.
        theta_o_deg: signed detector angles, degrees in ``(-90, 90)``; default
            ``-85, -84, ..., 85``.

    Returns:
        ``N = len(theta_i_deg) * len(theta_o_deg)`` pairs, light-major (all detector
        angles for the first light, then the next).
    """
    ti = _degrees("in_plane", "theta_i_deg", theta_i_deg, 0.0, 90.0)
    if theta_o_deg is None:
        theta_o_deg = np.arange(-85.0, 86.0, 1.0)
    to = _degrees("in_plane", "theta_o_deg", theta_o_deg, -90.0, 90.0, lo_open=True)
    ti_grid, to_grid = (a.ravel() for a in np.meshgrid(ti, to, indexing="ij"))
    wi = _dirs(np.deg2rad(ti_grid), np.zeros(ti_grid.size))
    wo = _dirs(np.deg2rad(np.abs(to_grid)), np.where(to_grid >= 0.0, np.pi, 0.0))
    return Geometry(wi, wo)


def hemisphere(
    theta_i_deg=HEMISPHERE_THETA_I, phi_i_deg=0.0, n_theta_o: int = 18, n_phi_o: int = 36
) -> Geometry:
    r"""A full-hemisphere rig: for each light position, the detector on a ``(theta_o, phi_o)`` grid.

    Light positions are every combination of ``theta_i_deg`` and ``phi_i_deg``.
    The detector visits the cell centres in elevation and equal steps in azimuth,

    .. math::
        \theta_o = (k + \tfrac12)\,\frac{90°}{n_\theta},\quad k = 0..n_\theta-1, \qquad
        \phi_o = j\,\frac{360°}{n_\phi},\quad j = 0..n_\phi-1,

    so an even ``n_phi_o`` includes the plane of incidence (``phi_o = 0°`` and ``180°``
    for a light at ``phi_i = 0``).

    Args:
        theta_i_deg: light elevations, degrees in ``[0, 90)``.
        phi_i_deg: light azimuths, degrees in ``[0, 360)``.
        n_theta_o, n_phi_o: detector grid size, integers ``>= 1``.

    Returns:
        ``N = len(theta_i) * len(phi_i) * n_theta_o * n_phi_o`` pairs, ordered light
        (theta_i outer, phi_i inner), then ``theta_o``, then ``phi_o``.
    """
    ti = _degrees("hemisphere", "theta_i_deg", theta_i_deg, 0.0, 90.0)
    pi_ = _degrees("hemisphere", "phi_i_deg", phi_i_deg, 0.0, 360.0)
    nt = _count("hemisphere", "n_theta_o", n_theta_o)
    npo = _count("hemisphere", "n_phi_o", n_phi_o)
    to = (np.arange(nt) + 0.5) * (90.0 / nt)
    po = np.arange(npo) * (360.0 / npo)
    g = np.meshgrid(ti, pi_, to, po, indexing="ij")
    ti_g, pi_g, to_g, po_g = (np.deg2rad(a.ravel()) for a in g)
    return Geometry(_dirs(ti_g, pi_g), _dirs(to_g, po_g))


def uniform(n: int, seed: int = 0) -> Geometry:
    r"""``n`` pairs with ``wi`` and ``wo`` independent and uniform in solid angle.

    ``cos theta = 1 - u`` with ``u`` uniform in ``[0, 1)`` (so ``cos theta`` lies in
    ``(0, 1]``) and ``phi = 2 pi v``: density ``1/(2 pi)`` per steradian. The first
    ``k`` pairs are the same for every ``n >= k``.
    """
    n = _count("uniform", "n", n)
    u = generator(check_seed("uniform", seed), "uniform").random((n, 4)).T  # prefix-stable in n
    theta = np.arccos(1.0 - u[:2])
    phi = 2.0 * np.pi * u[2:]
    return Geometry(_dirs(theta[0], phi[0]), _dirs(theta[1], phi[1]))


def cosine_weighted(n: int, seed: int = 0) -> Geometry:
    r"""``n`` pairs with ``wi`` and ``wo`` independent, cosine-weighted (Malley's method).

    ``sin theta = sqrt(u)`` with ``u`` in ``[0, 1)`` and ``phi = 2 pi v``: density
    ``cos theta / pi`` per steradian, so grazing directions are rare. The first ``k``
    pairs are the same for every ``n >= k``.
    """
    n = _count("cosine_weighted", "n", n)
    u = generator(check_seed("cosine_weighted", seed), "cosine_weighted").random((n, 4)).T
    theta = np.arcsin(np.sqrt(u[:2]))
    phi = 2.0 * np.pi * u[2:]
    return Geometry(_dirs(theta[0], phi[0]), _dirs(theta[1], phi[1]))


def half_vector_dense(n: int, seed: int = 0, *, power: float = 2.0) -> Geometry:
    r"""``n`` pairs concentrated near the mirror direction, like MERL's ``theta_h`` axis.

    Rusinkiewicz angles are drawn as

    .. math::
        \theta_h = u^{p}\,\frac{\pi}{2},\quad \phi_h = 2\pi v,\quad
        \theta_d = w\,\frac{\pi}{2},\quad \phi_d = 2\pi x,

    with ``u, v, w, x`` uniform in ``[0, 1)`` and ``p = power`` (MERL's cell index is
    ``sqrt(theta_h / (pi/2)) * 90``, i.e. ``p = 2``). Before rejection
    ``P(theta_h < t) = (t / (pi/2))^(1/p)``: with ``p = 2``, 7.5 % of the draws have
    ``theta_h < 0.5°``, and 11.3 % of the kept pairs have ``wo`` within 1° of the
    mirror direction of ``wi`` (a uniform rig: 0.015 %). That is what it takes to
    see the highlight of a material with ``m`` about 0.01.

    Pairs with ``wi`` or ``wo`` at or below the horizon (``tan theta_h tan theta_d
    |cos phi_d| >= 1``) are rejected and more are drawn from the same stream until
    ``n`` are kept, so the result is a deterministic function of ``(seed, power)``:
    the first ``k`` pairs are the same for every ``n >= k``.
    """
    n = _count("half_vector_dense", "n", n)
    p = float(power)
    if not np.isfinite(p) or p < 1.0:
        raise ValueError(f"`half_vector_dense(power=...)` must be >= 1, got {power!r}.")
    rng = generator(check_seed("half_vector_dense", seed), "half_vector_dense")
    wis, wos, kept = [], [], 0
    while kept < n:  # fixed-size chunks: the first k pairs do not depend on n
        u = rng.random((_HALF_VECTOR_CHUNK, 4))
        wi, wo = _batch.call(
            brdffit.half_diff_to_dirs,
            u[:, 0] ** p * (np.pi / 2),
            2 * np.pi * u[:, 1],
            u[:, 2] * (np.pi / 2),
            2 * np.pi * u[:, 3],
        )
        ok = (wi[:, 2] > 0.0) & (wo[:, 2] > 0.0)
        wis.append(wi[ok])
        wos.append(wo[ok])
        kept += int(ok.sum())
    return Geometry(np.concatenate(wis)[:n], np.concatenate(wos)[:n])


def merl_grid(stride: int = 1) -> Geometry:
    r"""The MERL table's cell centres (Matusik et al. 2003) that lie above the horizon.

    Cell ``(i_h, i_d, i_phi)`` sits at ``theta_h = ((i_h + 1/2)/90)^2 pi/2``,
    ``theta_d = (i_d + 1/2)/90 pi/2``, ``phi_d = (i_phi + 1/2)/180 pi``, ``phi_h = 0``;
    the grid definition lives in one place, :mod:`brdffit.merl`, and this uses it.
    Of the 1,458,000 cells, those with both directions strictly above the horizon
    are kept, in flat-index order.

    Args:
        stride: keep the cells whose flat index is a multiple of ``stride`` (every
            ``stride``-th cell), integer ``>= 1``.
    """
    stride = _count("merl_grid", "stride", stride)
    theta_h, theta_d, phi_d = brdffit.merl.cell_centre_angles(
        np.arange(0, brdffit.merl.MERL_CELLS, stride)
    )
    zeros = np.zeros_like(theta_h)
    wi, wo = _batch.call(brdffit.half_diff_to_dirs, theta_h, zeros, theta_d, phi_d)
    ok = (wi[:, 2] > 0.0) & (wo[:, 2] > 0.0)
    return Geometry(wi[ok], wo[ok])


#: Geometry name (as in recipes and the CLI) -> function.
GEOMETRIES = {
    "in-plane": in_plane,
    "hemisphere": hemisphere,
    "uniform": uniform,
    "cosine-weighted": cosine_weighted,
    "half-vector-dense": half_vector_dense,
    "merl-grid": merl_grid,
}
