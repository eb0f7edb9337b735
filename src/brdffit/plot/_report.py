"""``report``: one page of a fit against its data, for a lab notebook or an issue.

The page, top to bottom:

1. the fitted parameters ± standard error, the RMSE, the metric, convergence and the
   fit's warnings; beside them the measured and the fitted sphere, rendered alike by
   :func:`brdffit.fidelity` (exact ray-cast sphere, key and grazing light, one exposure),
   with their CIEDE2000 difference (only the fit's sphere where the data are scattered
   samples, which cannot be rendered);
2. the in-plane slices (:func:`~brdffit.plot.slice`);
3. the ``(theta_h, theta_d)`` comparison (:func:`~brdffit.plot.halfdiff`);
4. the residuals over the fitted samples (:func:`~brdffit.plot.residuals`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._samples import Samples
from ..render import exact, fidelity, fidelity_scene, to_srgb8
from ._halfdiff import halfdiff
from ._residuals import residuals
from ._slice import DEFAULT_THETA_I, slice
from ._sources import as_source, material_of
from ._style import finish, new_figure, title_of


@dataclass
class ReportData:
    """What :func:`report` draws (``fig.plot_data``): the parameter lines, the sphere images
    (exposed linear sRGB; ``measured_image`` is ``None`` without a measured table), the
    ΔE00 statistics (``None`` likewise) and each section's own data."""

    lines: list[str]
    fit_image: np.ndarray
    measured_image: np.ndarray | None
    delta_e: tuple[float, float] | None
    slices: object
    halfdiff: object
    residuals: object | None
    title: str


def parameter_lines(fit) -> list[str]:
    """The fit's parameters ± standard error, then RMSE, metric, convergence and warnings."""
    res = fit.fit
    model = fit.brdf
    stderr = res.stderr if res is not None else {}
    lines = []
    for name, p in model.parameters().items():
        v = np.atleast_1d(model.values()[name])
        e = np.atleast_1d(stderr.get(name, np.full_like(v, np.nan)))
        cells = "  ".join(
            f"{a:.4g} ± {b:.2g}" if np.isfinite(b) else f"{a:.4g}"
            for a, b in zip(v, np.broadcast_to(e, v.shape), strict=True)
        )
        held = " (fixed)" if res is not None and name in res.fixed else ""
        lines.append(f"{name:<9} {cells}{held}   [{p.constraint.describe()}]")
    if res is not None:
        rmse = "  ".join(f"{x:.3g}" for x in np.atleast_1d(res.rmse))
        lines.append(f"rmse f    {rmse} sr^-1")
        status = "converged" if res.converged else f"NOT converged: {res.message}"
        lines.append(f"metric    {res.metric}, θ ≤ {res.max_theta:g}°, {res.n_samples} samples")
        lines.append(f"solver    {status}, {res.iterations} iterations")
        lines += [f"warning   {w.code}: {w.message}" for w in res.warnings[:4]]
        if len(res.warnings) > 4:
            lines.append(f"          and {len(res.warnings) - 4} more warnings")
    return lines


def measured_theta_i(samples, wanted=DEFAULT_THETA_I) -> tuple[float, ...]:
    """The light elevations of the data (to the degree) nearest to each of ``wanted``.

    A gonioreflectometer measures at a few elevations; a slice elsewhere has no points.
    """
    ti = np.degrees(np.arccos(np.clip(np.asarray(samples.wi, np.float64)[:, 2], -1, 1)))
    levels, counts = np.unique(np.round(ti[ti < 89.5]), return_counts=True)
    levels = levels[counts >= 3]  # an elevation with a handful of samples is not a scan
    if levels.size == 0:
        return tuple(wanted)
    return tuple(dict.fromkeys(float(levels[np.argmin(np.abs(levels - w))]) for w in wanted))


def _spheres(fit, table, size: int):
    """``(fit image, measured image or None, (mean, p95) ΔE00 or None)``, exposed alike."""
    if table is not None:
        fid = fidelity(table, fit.brdf, size=size)
        return fid.fit_image, fid.measured_image, (fid.delta_e_mean, fid.delta_e_p95)
    img = np.asarray(exact(fit.brdf, scene=fidelity_scene(), size=size), np.float64)
    lit = img[img.sum(-1) > 0]
    y = lit @ np.array([0.2126, 0.7152, 0.0722]) if lit.size else np.array([1.0])
    k = 0.8 / max(float(np.percentile(y, 99)), 1e-12)  # fidelity's exposure rule, on the fit
    return img * k, None, None


def report(fit, data=None, *, table=None, theta_i=None, size: int = 128, title=None, out=None):
    """One page of ``fit`` against its data (module docstring).

    Args:
        fit: a FitResult, a fit JSON's path, or a model.
        data: the fitted Samples (points on the slices and the map, and the residuals),
            or a measured table (then also the reference curves and the measured sphere).
        table: a measured table besides Samples ``data`` (a MERL or RGL file read both ways).
        theta_i: the slices' light elevations, degrees (default: the data's elevations
            nearest 30° and 60°, or those two).
        size: the spheres' side in pixels.
        title: the page title (default: the material and the model).
        out: also write the page here (``.png``, ``.svg`` or ``.pdf``).

    Returns:
        The Figure; ``fig.plot_data`` is the :class:`ReportData` drawn.
    """
    src = as_source(fit)
    if src.brdf is None or src.measured:
        raise ValueError("report: the first argument must be a fit or a model.")
    samples = data if isinstance(data, Samples) else None
    if data is not None and samples is None:
        if table is not None:
            raise ValueError("report: give the table once, as data or as table.")
        table = as_source(data).brdf
    measured = [x for x in (table, samples) if x is not None]
    mat = material_of([as_source(m) for m in measured] + [src])
    page_title = title or title_of(mat, f"{src.label} report")

    fig = new_figure((12.0, 17.0))
    top, mid, low, bottom = fig.subfigures(4, 1, height_ratios=(3.2, 3.6, 3.7, 3.7))
    text_fig, sphere_fig = top.subfigures(1, 2, width_ratios=(1.5, 1.0))
    lines = parameter_lines(src)
    ax = text_fig.subplots()
    ax.axis("off")
    ax.text(
        0.0,
        1.0,
        "\n".join(lines),
        family="monospace",
        fontsize=8,
        va="top",
        ha="left",
        transform=ax.transAxes,
        wrap=True,
    )
    ax.set_title(f"{src.label}: parameters ± standard error", fontsize=10, loc="left")

    fit_image, measured_image, delta_e = _spheres(src, table, size)
    axes = sphere_fig.subplots(1, 2)
    shown = [(measured_image, "measured"), (fit_image, "fit")]
    for a, (img, name) in zip(axes, shown, strict=True):
        a.set_xticks([])
        a.set_yticks([])
        a.set_box_aspect(1.0)  # square, with or without an image
        if img is None:
            a.text(
                0.5,
                0.5,
                "scattered samples:\nno measured render",
                ha="center",
                va="center",
                fontsize=8,
                transform=a.transAxes,
            )
        else:
            a.imshow(to_srgb8(img), interpolation="nearest")
        a.set_title(name, fontsize=9)
    caption = "exact sphere, key + grazing light, one exposure"
    if delta_e is not None:
        caption = f"ΔE00 mean {delta_e[0]:.2f}, p95 {delta_e[1]:.2f}; " + caption
    sphere_fig.suptitle(caption, fontsize=8)

    if theta_i is None:
        theta_i = DEFAULT_THETA_I if samples is None else measured_theta_i(samples)
    slices = slice(src, *measured, theta_i=theta_i, log=True, fig=mid, title="in-plane slices")
    # the map's reference: the table where there is one (a full map), else the samples
    maps = halfdiff(*measured[:1], src, fig=low, title="θh × θd")
    if samples is not None:
        res = residuals(src, samples, fig=bottom, title="residuals over the fitted samples")
        res_data = res.plot_data
    else:
        ax = bottom.subplots()
        ax.axis("off")
        ax.text(
            0.5,
            0.5,
            "residuals: pass the fitted samples (data=...)",
            ha="center",
            va="center",
            transform=ax.transAxes,
        )
        res_data = None
    fig.suptitle(page_title, fontsize=13)
    data_out = ReportData(
        lines,
        fit_image,
        measured_image,
        delta_e,
        slices.plot_data,
        maps.plot_data,
        res_data,
        page_title,
    )
    return finish(fig, out, data_out)


__all__ = ["ReportData", "measured_theta_i", "parameter_lines", "report"]
