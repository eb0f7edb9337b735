r"""Checks after every fit: results that are optima of the metric but not a material.

Each check that fails adds a :class:`~brdffit.fit._result.FitWarning` to
``FitResult.warnings`` (and the JSON). The codes, a stable interface:

``not-converged``
    optimistix did not report success (step limit, non-finite values).
``at-bound``
    a free parameter ended at an end of its range (within 1e-6 of the range's span, or of
    its own scale for a range open above): the data push it beyond what the model allows,
    or the parameter is not needed (a ``kd`` of 0).
``degenerate``
    two free coordinates correlate at ``|rho| > 0.999``, or a standard error exceeds the
    value it belongs to: the data do not tell the parameters apart.
``energy``
    the directional albedo exceeds 1 (by more than the quadrature's 2e-3) at one of the
    view angles 0, 30, 60, 75 and 85 degrees (:func:`brdffit.albedo`; see
    :func:`energy_albedo` for the rule).
``lobe-off``
    the data hold a highlight (their 99.9th percentile over the samples is more than 3x
    their median) and the fit hardly any: its own peak above its median, at the same
    samples, is below 1 % of the data's. A specular lobe switched off.
``dark``
    over most directions the fit is less than half as bright as the data: the median of
    ``f`` (the channel mean) over the used samples (the peak does not move it), fit
    against data. This is a plastic fitted black, its light all in a pin-point
    highlight.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from .._albedo import albedo
from .._parameters import show
from ._result import FitWarning

#: View angles (degrees) of the energy check.
ALBEDO_ANGLES_DEG = (0.0, 30.0, 60.0, 75.0, 85.0)
_ALBEDO_TOL = 2e-3
#: The energy check's quadrature: a coarse rule first, the fine one only where the coarse
#: albedo comes within ``_COARSE_MARGIN`` of 1 (the coarse rule's error was at most 1.7e-3
#: against a 512 rule, for Beckmann, GGX and Blinn-Phong lobes down to alpha = 0.01).
_COARSE_N, _FINE_N, _COARSE_MARGIN = 32, 64, 0.02
_RHO_MAX = 0.999
_CONTRAST = 3.0


def energy_albedo(model, dtype=jnp.float32) -> jax.Array:
    """The directional albedo ``(V, C)`` at :data:`ALBEDO_ANGLES_DEG` (jittable).

    The coarse rule (``2 * 32^2`` nodes, half of them for an isotropic model) costs a
    quarter of the fine one (``2 * 64^2``); the fine rule is evaluated only where the
    coarse albedo is within ``_COARSE_MARGIN`` of 1 (under ``vmap`` both are). The fit
    computes it in float32 whatever its own dtype: the check's tolerance, 2e-3, is
    far above float32's rounding, and the sum costs less than in float64.
    """
    angles = jnp.deg2rad(jnp.asarray(ALBEDO_ANGLES_DEG, dtype))
    coarse = albedo(model, angles, n=_COARSE_N)
    return jax.lax.cond(
        jnp.max(coarse) > 1.0 - _COARSE_MARGIN,
        lambda: albedo(model, angles, n=_FINE_N),
        lambda: coarse,
    )


def highlight_quantiles(lum: np.ndarray) -> np.ndarray:
    """The median and the 99.9th percentile of each row of ``lum`` (``(R, n)`` -> ``(2, R)``).

    The order statistics at ``q (n - 1)`` rounded down (numpy's ``method="lower"``), from
    one sort of each row: numpy's partition at the two ranks was slower on the fits' rows,
    and by how much depended on their order (benchmarks/results/notes.md).
    """
    n = lum.shape[-1]
    ranks = [int(0.5 * (n - 1)), int(0.999 * (n - 1))]
    return np.sort(lum, axis=-1)[..., ranks].T


@dataclass(frozen=True)
class _Coords:
    """The free coordinates of a layout, flat, as the checks read them."""

    labels: tuple[str, ...]  # "kd[0]", "m", ...
    param: tuple[int, ...]  # the index of each coordinate's parameter
    spans: tuple[tuple[int, int], ...]  # each parameter's coordinates, [start, stop)
    lo: np.ndarray
    hi: np.ndarray
    finite: np.ndarray  # the range is closed at both ends
    slack: np.ndarray  # 1e-6 of a closed range's span
    floor: np.ndarray  # 1e-12 of the lower end's scale (at least 1e-12)
    upper: np.ndarray  # (p, p) the pairs i < j


@functools.lru_cache(maxsize=64)
def coordinates(layout) -> _Coords:
    """The :class:`_Coords` of a :class:`~brdffit.fit._layout.Layout` (cached: the layout
    keys the compiled solve too)."""
    labels, param, spans, at = [], [], [], 0
    for a, (name, shape) in enumerate(zip(layout.names, layout.shapes, strict=True)):
        size = math.prod(shape)
        labels += [f"{name}[{k}]" if shape else name for k in range(size)]
        param += [a] * size
        spans.append((at, at + size))
        at += size
    lo = np.asarray([layout.constraints[a].lo for a in param], np.float64)
    hi = np.asarray([layout.constraints[a].hi for a in param], np.float64)
    finite = np.isfinite(lo) & np.isfinite(hi)
    slack = 1e-6 * np.where(finite, hi - lo, 0.0)
    floor = 1e-12 * np.maximum(1.0, np.abs(lo))
    upper = np.triu(np.ones((at, at), bool), 1)
    return _Coords(tuple(labels), tuple(param), tuple(spans), lo, hi, finite, slack, floor, upper)


def flags(coords: _Coords, x, stderr, rho, xp=np):
    """``(bounded, close, large)``: the coordinates at an end of their range, the pairs
    ``i < j`` that correlate at ``|rho| > 0.999``, and the standard errors above their
    values (neither counts a coordinate at a bound).

    ``xp`` is numpy or jax.numpy: the compiled solve computes these, the host only where
    it computed the covariances again (see :mod:`~brdffit.fit._uncertainty`).
    """
    lo, hi, slack, floor = (
        xp.asarray(a, x.dtype) for a in (coords.lo, coords.hi, coords.slack, coords.floor)
    )
    closed = (x <= lo + slack) | (x >= hi - slack)
    # open above: at the lower end within 1e-6 of the largest channel's distance from it
    # (a red kd of 4e-19 beside green and blue of 3e-3), or within 1e-12 absolutely
    gap = x - lo
    largest = xp.concatenate(
        [xp.broadcast_to(xp.max(xp.abs(gap[a:b])), (b - a,)) for a, b in coords.spans]
    )
    bounded = xp.where(coords.finite, closed, gap <= xp.maximum(1e-6 * largest, floor))
    free = ~bounded
    close = (xp.abs(rho) > _RHO_MAX) & coords.upper & free[:, None] & free[None, :]
    large = (stderr > xp.abs(x)) & free
    return bounded, close, large


def checks(layout, x, stderr, rho, found, out: dict, weight) -> list:
    """The warnings of one fit (see the module docstring).

    ``x`` and ``stderr`` are the free coordinates' values and standard errors, flat in
    the layout's order, ``rho`` their correlation matrix and ``found`` their
    :func:`flags`; ``weight`` the samples' weights, or ``None`` where every sample is
    used.
    """
    warnings = []
    if not bool(out["converged"]):
        warnings.append(FitWarning("not-converged", str(out.get("message", "did not converge"))))
    coords = coordinates(layout)
    labels = coords.labels
    bounded, close, large = found
    for k in np.flatnonzero(bounded) if bounded.any() else ():
        c = layout.constraints[coords.param[k]]
        warnings.append(
            FitWarning(
                "at-bound", f"{labels[k]} = {show(x[k])} is at an end of its range {c.describe()}"
            )
        )
    # degeneracy: correlated pairs, and standard errors above their values
    for i, j in np.argwhere(close) if close.any() else ():
        warnings.append(
            FitWarning(
                "degenerate",
                f"{labels[i]} and {labels[j]} correlate at rho = "
                f"{rho[i, j]:+.4f}: the data do not tell them apart",
            )
        )
    for k in np.flatnonzero(large) if large.any() else ():
        warnings.append(
            FitWarning(
                "degenerate",
                f"{labels[k]} = {show(x[k])} has a standard error of "
                f"{show(stderr[k])}, larger than itself",
            )
        )

    albedo = np.asarray(out["albedo"], np.float64)  # (V, C)
    if albedo.max() > 1.0 + _ALBEDO_TOL:
        worst = np.unravel_index(np.argmax(albedo), albedo.shape)
        warnings.append(
            FitWarning(
                "energy",
                f"directional albedo {albedo[worst]:.4g} (channel {worst[1]}) "
                f"at theta_o = {ALBEDO_ANGLES_DEG[worst[0]]:g} deg is above 1: "
                "the fit reflects more light than it receives",
            )
        )

    # the highlight and brightness checks on the channel mean over the used samples
    lum = np.asarray(out["lum"], np.float64)  # (2, n): the fit's and the data's
    lum = lum if weight is None else lum[:, weight > 0]
    (med_f, med), (peak_f, peak) = highlight_quantiles(lum)
    if med > 0:
        contrast_ref = peak / med
        contrast_f = peak_f / med_f if med_f > 0 else 0.0
        if contrast_ref > _CONTRAST and (contrast_f - 1.0) < 0.01 * (contrast_ref - 1.0):
            warnings.append(
                FitWarning(
                    "lobe-off",
                    f"the data peak at {contrast_ref:.3g}x their median but "
                    f"the fit only at {contrast_f:.3g}x: its specular lobe is "
                    "switched off",
                )
            )
    if med > 0 and med_f < 0.5 * med:
        warnings.append(
            FitWarning(
                "dark",
                f"over most directions the fit is {med_f / med:.3g}x "
                "as bright as the data (the median of f over the samples)",
            )
        )
    return warnings
