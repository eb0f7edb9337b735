r"""``halfdiff``: the ``(theta_h, theta_d)`` map at ``phi_d = 90°``, MERL-style, on a log scale.

The map samples the Rusinkiewicz half/difference angles at MERL's cell centres,
``theta_h = ((i + 1/2)/90)^2 \cdot 90°`` (the square-root scale that crowds the specular
peak) and ``theta_d = (j + 1/2)°``, with ``phi_h = 0`` and ``phi_d = 90°``; the
directions are :func:`brdffit.half_diff_to_dirs` of those angles, and cells with either
direction at or below the horizon are left blank. The ``theta_h`` axis is drawn on
the same square-root scale, so every cell has the same width; its ticks are degrees.

Where the map fails to match, a model fails: the Fresnel rise toward ``theta_d = 90°``,
the grazing retro-reflection corner, the width of the specular band along ``theta_h``.

With several sources the first measured one (else the first) is the reference, and
each other source gets a panel of ``log10(source / reference)`` after the maps. Scattered
samples are drawn as points at their own ``(theta_h, theta_d)``: those whose ``phi_d``
(folded into ``[0°, 180°)`` by reciprocity) lies within ``tol`` of 90°.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._frame import half_diff_to_dirs
from ._sources import (
    as_sources,
    broadcast_channels,
    channels_of,
    describe,
    evaluate,
    material_of,
    n_channels_of,
)
from ._style import DEG, SIGNED_CMAP, SR, VALUE_CMAP, channel_weights, finish, new_figure, title_of

#: Cells along theta_h and theta_d (MERL's).
N_THETA_H = 90
N_THETA_D = 90
#: Default phi_d tolerance of the samples drawn, degrees.
PHI_D_TOL_DEG = 15.0
#: Decades below the top of the colour scale that it shows.
DECADES = 6.0
#: Widest log10 ratio the ratio's colour scale spans (beyond it, the colour saturates):
#: a lobe that underflows to 0 in one source would otherwise set a scale of 30 decades.
RATIO_DECADES = 3.0


@dataclass
class HalfDiffMap:
    """One panel. ``kind`` is ``"map"`` (``f (nd, nh, C)`` on the grid, ``y`` its channel
    combination), ``"points"`` (samples: ``index``, ``theta_h``, ``theta_d`` in degrees,
    ``f (n, C)``, ``y``) or ``"ratio"`` (``y = log10(source / reference)`` on the grid or
    at the reference's points; NaN where either is not positive)."""

    label: str
    kind: str
    y: np.ndarray
    f: np.ndarray | None = None
    index: np.ndarray | None = None
    theta_h: np.ndarray | None = None
    theta_d: np.ndarray | None = None


@dataclass
class HalfDiffData:
    """What :func:`halfdiff` draws (``fig.plot_data``): the grid (cell centres and edges,
    degrees), the panels, the channel weights of ``y`` and the colour limits."""

    theta_h: np.ndarray
    theta_d: np.ndarray
    theta_h_edges: np.ndarray
    theta_d_edges: np.ndarray
    panels: list[HalfDiffMap] = field(default_factory=list)
    weights: np.ndarray | None = None
    channel_label: str = ""
    value_limits: tuple[float, float] | None = None
    ratio_limit: float = 1.0
    title: str = ""


def grid() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(theta_h, theta_d, theta_h_edges, theta_d_edges)`` in degrees (module docstring)."""
    i = np.arange(N_THETA_H)
    theta_h = ((i + 0.5) / N_THETA_H) ** 2 * 90.0
    edges_h = (np.arange(N_THETA_H + 1) / N_THETA_H) ** 2 * 90.0
    theta_d = (np.arange(N_THETA_D) + 0.5) * (90.0 / N_THETA_D)
    edges_d = np.arange(N_THETA_D + 1) * (90.0 / N_THETA_D)
    return theta_h, theta_d, edges_h, edges_d


def grid_dirs() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(wi, wo, above)``: directions ``(nd, nh, 3)`` of the grid and the horizon mask."""
    theta_h, theta_d, _, _ = grid()
    th, td = np.meshgrid(np.radians(theta_h), np.radians(theta_d))  # (nd, nh)
    wi, wo = half_diff_to_dirs(th, np.zeros_like(th), td, np.full_like(th, np.pi / 2))
    wi, wo = np.asarray(wi, np.float64), np.asarray(wo, np.float64)
    return wi, wo, (wi[..., 2] > 0) & (wo[..., 2] > 0)


def samples_near(samples, tol: float):
    """``(index, theta_h, theta_d)`` (degrees) of the samples with ``phi_d`` near 90°.

    Near: within ``tol`` degrees, ``phi_d`` folded into ``[0°, 180°)`` by reciprocity.
    """
    th, _, td, pd = (np.degrees(np.asarray(a, np.float64)) for a in samples.half_diff())
    folded = np.mod(pd, 180.0)
    index = np.flatnonzero(np.abs(folded - 90.0) <= tol)
    return index, th[index], td[index]


def log_ratio(a, b):
    """``log10(a / b)`` where both are positive, NaN elsewhere (no warnings)."""
    ok = (a > 0) & (b > 0)
    return np.where(ok, np.log10(np.where(ok, a, 1.0)) - np.log10(np.where(ok, b, 1.0)), np.nan)


def halfdiff_data(*sources, channel=None, tol: float = PHI_D_TOL_DEG, labels=None):
    """The :class:`HalfDiffData` :func:`halfdiff` draws."""
    srcs = as_sources(sources, labels)
    theta_h, theta_d, edges_h, edges_d = grid()
    wi, wo, above = grid_dirs()
    n_ch = n_channels_of(srcs, (wi[:1, :1], wo[:1, :1]))
    weights, label = channel_weights(channels_of(srcs, n_ch), channel)
    data = HalfDiffData(theta_h, theta_d, edges_h, edges_d, weights=weights, channel_label=label)
    data.title = title_of(material_of(srcs), describe(srcs))
    ref_k = next((k for k, s in enumerate(srcs) if s.measured), 0)
    maps = []
    for s in srcs:
        if s.brdf is not None:
            f = broadcast_channels(evaluate(s.brdf, wi, wo), n_ch)
            f = np.where(above[..., None], f, np.nan)
            maps.append(HalfDiffMap(s.label, "map", f @ weights, f=f))
        else:
            index, th, td = samples_near(s.samples, tol)
            f = broadcast_channels(np.asarray(s.samples.values, np.float64)[index], n_ch)
            maps.append(
                HalfDiffMap(
                    s.label, "points", f @ weights, f=f, index=index, theta_h=th, theta_d=td
                )
            )
    data.panels = list(maps)
    ref = maps[ref_k]
    for k, (s, m) in enumerate(zip(srcs, maps, strict=True)):
        if k == ref_k:
            continue
        name = f"log10({m.label} / {ref.label})"
        if ref.kind == "map" and m.kind == "map":
            data.panels.append(HalfDiffMap(name, "ratio", log_ratio(m.y, ref.y)))
        elif ref.kind == "points" and s.brdf is not None:  # the model at the data's points
            pairs = (
                np.asarray(srcs[ref_k].samples.wi)[ref.index],
                np.asarray(srcs[ref_k].samples.wo)[ref.index],
            )
            y = broadcast_channels(evaluate(s.brdf, *pairs), n_ch) @ weights
            data.panels.append(
                HalfDiffMap(
                    name,
                    "ratio",
                    log_ratio(y, ref.y),
                    index=ref.index,
                    theta_h=ref.theta_h,
                    theta_d=ref.theta_d,
                )
            )
        elif m.kind == "points" and srcs[ref_k].brdf is not None:
            y = (
                broadcast_channels(
                    evaluate(
                        srcs[ref_k].brdf,
                        np.asarray(s.samples.wi)[m.index],
                        np.asarray(s.samples.wo)[m.index],
                    ),
                    n_ch,
                )
                @ weights
            )
            data.panels.append(
                HalfDiffMap(
                    name,
                    "ratio",
                    log_ratio(m.y, y),
                    index=m.index,
                    theta_h=m.theta_h,
                    theta_d=m.theta_d,
                )
            )
    vals = np.concatenate(
        [p.y[np.isfinite(p.y) & (p.y > 0)].ravel() for p in data.panels if p.kind != "ratio"]
    )
    if vals.size:
        # the 99.5th percentile: a V-cavity model's grazing divergence would set the top
        # of the scale and leave the rest of the map in its darkest colour
        hi = float(np.percentile(vals, 99.5))
        lo = float(np.percentile(vals, 1.0))
        data.value_limits = (max(min(lo, hi / 10.0), hi * 10.0**-DECADES), hi)
    ratios = [np.abs(p.y[np.isfinite(p.y)]) for p in data.panels if p.kind == "ratio"]
    ratios = np.concatenate(ratios) if ratios else np.array([])
    # the colour scale of the ratio: its 99th percentile, so one bad cell does not wash it out
    limit = float(np.percentile(ratios, 99)) if ratios.size else 1.0
    data.ratio_limit = min(max(limit, 0.05), RATIO_DECADES)
    return data


def halfdiff(
    *sources,
    channel=None,
    tol: float = PHI_D_TOL_DEG,
    labels=None,
    title: str | None = None,
    out=None,
    fig=None,
):
    """The ``(theta_h, theta_d)`` map at ``phi_d = 90°`` of each source, on a log scale.

    With two or more sources: ``reference | others | log10(other / reference)``, the
    reference being the first measured source (module docstring), e.g. ``measured | fit |
    log ratio``.

    Args:
        sources: any mix of models, fits, measured tables and Samples.
        channel: ``None`` (the luminance of ``r, g, b``; the mean of other channels), a
            channel name or an index.
        tol: the ``phi_d`` tolerance of the samples drawn, degrees.
        labels, title, out, fig: as :func:`~brdffit.plot.slice`.

    Returns:
        The Figure; ``fig.plot_data`` is the :class:`HalfDiffData` drawn.
    """
    from matplotlib.colors import LogNorm, Normalize

    data = halfdiff_data(*sources, channel=channel, tol=tol, labels=labels)
    k = len(data.panels)
    fig = new_figure((3.6 * k + 1.2, 3.7), fig)
    axes = np.atleast_1d(fig.subplots(1, k, squeeze=False, sharey=True)[0])
    lo, hi = data.value_limits or (1e-3, 1.0)
    value_norm = LogNorm(lo, hi, clip=True)
    ratio_norm = Normalize(-data.ratio_limit, data.ratio_limit)
    mappable = {}
    for ax, p in zip(axes, data.panels, strict=True):
        cmap, norm = (SIGNED_CMAP, ratio_norm) if p.kind == "ratio" else (VALUE_CMAP, value_norm)
        y = p.y if p.kind == "ratio" else np.where(p.y > 0, p.y, np.nan)
        if p.theta_h is None:
            art = ax.pcolormesh(
                data.theta_h_edges,
                data.theta_d_edges,
                y,
                cmap=cmap,
                norm=norm,
                shading="flat",
                rasterized=True,
            )
        else:
            art = ax.scatter(
                p.theta_h, p.theta_d, c=y, cmap=cmap, norm=norm, s=9, edgecolors="none"
            )
        mappable[p.kind == "ratio"] = art
        ax.set_xscale("function", functions=(np.sqrt, np.square))  # MERL's theta_h scale
        ax.set_xlim(0, 90)
        ax.set_ylim(0, 90)
        ax.set_xticks([0, 2, 10, 20, 45, 90])
        ax.set_xlabel(f"θh ({DEG}, square-root scale)")
        ax.set_title(p.label, fontsize=9)
        ax.set_facecolor("0.85")  # below the horizon
    axes[0].set_ylabel(f"θd ({DEG})")
    if False in mappable:
        cb = fig.colorbar(
            mappable[False],
            ax=list(axes[[p.kind != "ratio" for p in data.panels]]),
            fraction=0.05,
            pad=0.02,
        )
        cb.set_label(f"f ({SR}), {data.channel_label}")
    if True in mappable:
        cb = fig.colorbar(
            mappable[True],
            ax=list(axes[[p.kind == "ratio" for p in data.panels]]),
            fraction=0.05,
            pad=0.02,
        )
        cb.set_label("log10 ratio (0: agree)")
    fig.suptitle(f"{title or data.title}  (φd = 90°)")
    return finish(fig, out, data)


__all__ = ["HalfDiffData", "HalfDiffMap", "grid", "grid_dirs", "halfdiff", "halfdiff_data"]
