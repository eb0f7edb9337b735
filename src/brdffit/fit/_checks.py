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

import math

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


def energy_albedo(model, dtype) -> jax.Array:
    """The directional albedo ``(V, C)`` at :data:`ALBEDO_ANGLES_DEG` (jittable).

    The coarse rule (``2 * 32^2`` nodes, half of them for an isotropic model) costs a
    quarter of the fine one (``2 * 64^2``); the fine rule is evaluated only where the
    coarse albedo is within ``_COARSE_MARGIN`` of 1 (under ``vmap`` both are).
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
    one partition of each row.
    """
    n = lum.shape[-1]
    kth = [int(q * (n - 1)) for q in (0.5, 0.999)]
    return np.partition(lum, kth, axis=-1)[..., kth].T


def _at_bound(constraint, x: np.ndarray) -> np.ndarray:
    lo, hi = constraint.lo, constraint.hi
    if math.isfinite(lo) and math.isfinite(hi):
        d = 1e-6 * (hi - lo)
        return (x <= lo + d) | (x >= hi - d)
    # open above: at the lower end within 1e-6 of the largest channel's distance from it
    # (a red kd of 4e-19 beside green and blue of 3e-3), or within 1e-12 absolutely
    gap = x - lo
    return gap <= max(1e-6 * float(np.max(np.abs(gap))), 1e-12 * max(1.0, abs(lo)))


def _indexed(name: str, shape, k: int) -> str:
    return f"{name}[{k}]" if shape else name


def checks(layout, values: dict, stderr: dict, correlation, out: dict, data: dict) -> list:
    """The warnings of one fit (see the module docstring)."""
    warnings = []
    if not bool(out["converged"]):
        warnings.append(FitWarning("not-converged", str(out.get("message", "did not converge"))))

    # coordinate names, in the solver's flat order
    coords = []
    for name, shape in zip(layout.names, layout.shapes, strict=True):
        coords += [_indexed(name, shape, k) for k in range(math.prod(shape))]

    bounded = set()
    for name, shape, c in zip(layout.names, layout.shapes, layout.constraints, strict=True):
        x = np.atleast_1d(np.asarray(values[name], np.float64))
        hit = np.atleast_1d(_at_bound(c, x))
        for k in np.flatnonzero(hit):
            label = _indexed(name, shape, int(k))
            bounded.add(label)
            warnings.append(
                FitWarning(
                    "at-bound", f"{label} = {show(x[k])} is at an end of its range {c.describe()}"
                )
            )

    # degeneracy: correlated pairs, and standard errors above their values
    rho = np.asarray(correlation, np.float64)
    pairs = [
        (i, j)
        for i in range(len(coords))
        for j in range(i + 1, len(coords))
        if abs(rho[i, j]) > _RHO_MAX and coords[i] not in bounded and coords[j] not in bounded
    ]
    for i, j in pairs:
        warnings.append(
            FitWarning(
                "degenerate",
                f"{coords[i]} and {coords[j]} correlate at rho = "
                f"{rho[i, j]:+.4f}: the data do not tell them apart",
            )
        )
    for name, shape in zip(layout.names, layout.shapes, strict=True):
        x = np.atleast_1d(np.asarray(values[name], np.float64))
        e = np.atleast_1d(np.asarray(stderr[name], np.float64))
        for k in np.flatnonzero(e > np.abs(x)):
            label = _indexed(name, shape, int(k))
            if label not in bounded:
                warnings.append(
                    FitWarning(
                        "degenerate",
                        f"{label} = {show(x[k])} has a standard error of "
                        f"{show(e[k])}, larger than itself",
                    )
                )

    albedo = np.asarray(out["albedo"], np.float64)  # (V, C)
    worst = np.unravel_index(np.argmax(albedo), albedo.shape)
    if albedo[worst] > 1.0 + _ALBEDO_TOL:
        warnings.append(
            FitWarning(
                "energy",
                f"directional albedo {albedo[worst]:.4g} (channel {worst[1]}) "
                f"at theta_o = {ALBEDO_ANGLES_DEG[worst[0]]:g} deg is above 1: "
                "the fit reflects more light than it receives",
            )
        )

    # the highlight and brightness checks on the channel mean over the used samples
    used = np.asarray(data["weight"]) > 0
    lum = np.stack([np.asarray(out["lum"], np.float64), np.asarray(data["values"]).mean(0)])
    (med_f, med), (peak_f, peak) = highlight_quantiles(lum if used.all() else lum[:, used])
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
