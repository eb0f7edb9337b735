r"""``slice``: the in-plane slice ``f(theta_o)`` at chosen ``theta_i``, the gonioreflectometer plot.

The geometry (isotropic materials, so the light's azimuth is immaterial): the light at
``(theta_i, phi_i = 0)``, ``wi = (sin theta_i, 0, cos theta_i)``, and the detector in
the plane of incidence at the **signed** angle ``t``,

.. math:: \omega_o(t) = (-\sin t,\ 0,\ \cos t), \qquad t \in [-90°, 90°],

so ``t > 0`` lies on the mirror side (the specular peak is at ``t = theta_i``) and
``t = -theta_i`` is the retro-reflection direction; ``theta_o = |t|``. The grid of ``t``
is uniform plus a geometric crowd of points around the mirror direction, where a
glossy lobe is narrower than any uniform step.

A sample ``(wi, wo)`` is drawn on the slice at ``theta_i`` when it lies within the
plane tolerance ``tol`` (degrees): ``|theta_i(sample) - theta_i| <= tol`` and the angle
between ``wo`` and the sample's plane of incidence (the plane through the normal and
``wi``) is at most ``tol``. Where ``wi`` is within ``tol`` of the normal, the plane is
undefined and every ``wo`` counts. The sample's signed angle is ``+theta_o`` on the
mirror side (``wo``'s horizontal part opposite ``wi``'s), ``-theta_o`` on the light's side.
By isotropy the sample's own azimuth does not matter.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._sources import (
    as_sources,
    broadcast_channels,
    channels_of,
    describe,
    evaluate,
    material_of,
    n_channels_of,
)
from ._style import (
    DEG,
    LINE_STYLES,
    MARKERS,
    SR,
    channel_colours,
    curve_colour,
    finish,
    new_figure,
    pick_channels,
    title_of,
)

#: Light elevations of a slice when none are given, degrees.
DEFAULT_THETA_I = (30.0, 60.0)
#: Default plane tolerance, degrees (see the module docstring).
PLANE_TOL_DEG = 2.0


@dataclass
class Curve:
    """One source's values along a slice: ``y (M, C)`` at signed angles ``x (M,)``, degrees."""

    label: str
    x: np.ndarray
    y: np.ndarray
    measured: bool = False


@dataclass
class Points:
    """Samples drawn on a slice: their indices in the source's Samples, signed angles, values."""

    label: str
    index: np.ndarray
    x: np.ndarray
    y: np.ndarray
    weight: np.ndarray


@dataclass
class SlicePanel:
    """One ``theta_i`` (degrees): the curves and points drawn there."""

    theta_i: float
    curves: list[Curve] = field(default_factory=list)
    points: list[Points] = field(default_factory=list)


@dataclass
class SliceData:
    """What :func:`slice` and :func:`~brdffit.plot.polar` draw (``fig.plot_data``).

    ``quantity`` is ``"f"`` (sr^-1) for a slice and ``"f cos"`` (``f cos theta_o``, sr^-1)
    for a polar lobe; ``channels`` names the columns of every ``y``; ``drawn`` the ones drawn.
    """

    panels: list[SlicePanel]
    channels: tuple
    drawn: list[int]
    quantity: str
    tol: float
    log: bool
    title: str


def check_theta_i(theta_i) -> tuple[float, ...]:
    """Light elevations in degrees, each in ``[0, 90)``."""
    arr = np.atleast_1d(np.asarray(theta_i, np.float64))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"theta_i must be a number or a list of numbers, got {theta_i!r}.")
    bad = arr[~(np.isfinite(arr) & (arr >= 0.0) & (arr < 90.0))]
    if bad.size:
        raise ValueError(f"theta_i must lie in [0, 90) degrees, got {float(bad[0]):g}.")
    return tuple(float(a) for a in arr)


def theta_o_grid(theta_i: float, n: int = 361) -> np.ndarray:
    """Signed detector angles (degrees): ``n`` uniform in ``[-90, 90]`` plus the mirror crowd."""
    offsets = np.geomspace(1e-3, 10.0, 48)
    crowd = theta_i + np.concatenate([-offsets, [0.0], offsets])
    grid = np.concatenate([np.linspace(-90.0, 90.0, n), crowd])
    return np.unique(grid[(grid >= -90.0) & (grid <= 90.0)])


def in_plane_dirs(theta_i: float, t) -> tuple[np.ndarray, np.ndarray]:
    """``wi (M, 3)`` and ``wo (M, 3)`` of the slice at ``theta_i`` and signed angles ``t`` (deg)."""
    t = np.radians(np.asarray(t, np.float64))
    ti = np.radians(theta_i)
    wi = np.broadcast_to([np.sin(ti), 0.0, np.cos(ti)], t.shape + (3,))
    wo = np.stack([-np.sin(t), np.zeros_like(t), np.cos(t)], axis=-1)
    return np.array(wi), wo


def in_plane_samples(samples, theta_i: float, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """``(index, signed theta_o in degrees)`` of the samples on the slice at ``theta_i``.

    The selection rule is the module docstring's.
    """
    wi = np.asarray(samples.wi, np.float64)
    wo = np.asarray(samples.wo, np.float64)
    ti = np.degrees(np.arccos(np.clip(wi[:, 2], -1.0, 1.0)))
    to = np.degrees(np.arccos(np.clip(wo[:, 2], -1.0, 1.0)))
    h = np.hypot(wi[:, 0], wi[:, 1])  # sin theta_i
    defined = h > np.sin(np.radians(tol))
    h_safe = np.where(defined, h, 1.0)
    # the plane of incidence's normal is (-wi_y, wi_x, 0)/h; wo's angle to the plane
    off = np.degrees(
        np.arcsin(np.clip(np.abs(wo[:, 1] * wi[:, 0] - wo[:, 0] * wi[:, 1]) / h_safe, 0.0, 1.0))
    )
    off = np.where(defined, off, 0.0)
    keep = (np.abs(ti - theta_i) <= tol) & (off <= tol) & (wi[:, 2] > 0) & (wo[:, 2] > 0)
    index = np.flatnonzero(keep)
    # mirror side: wo's horizontal part points away from wi's (light at phi_i = 0 if wi = z)
    ref = np.where(defined[:, None], wi[:, :2], [1.0, 0.0])
    side = np.sum(wo[:, :2] * ref, axis=1)
    signed = np.where(side <= 0.0, to, -to)
    return index, signed[index]


def slice_data(
    *sources,
    theta_i=DEFAULT_THETA_I,
    channel=None,
    tol: float = PLANE_TOL_DEG,
    log: bool = False,
    labels=None,
    cosine: bool = False,
    n: int = 361,
) -> SliceData:
    """The arrays :func:`slice` draws (``cosine=True``: times ``cos theta_o``, for a lobe)."""
    theta_i = check_theta_i(theta_i)
    if not tol > 0:
        raise ValueError(f"the plane tolerance must be > 0 degrees, got {tol!r}.")
    srcs = as_sources(sources, labels)
    n_ch = n_channels_of(srcs, in_plane_dirs(30.0, [0.0]))
    channels = channels_of(srcs, n_ch)
    drawn = pick_channels(channels, channel)
    panels = []
    for ti in theta_i:
        panel = SlicePanel(ti)
        x = theta_o_grid(ti, n)
        wi, wo = in_plane_dirs(ti, x)
        cos_o = np.cos(np.radians(x))[:, None]
        for s in srcs:
            if s.brdf is not None:
                y = broadcast_channels(evaluate(s.brdf, wi, wo), n_ch)
                panel.curves.append(Curve(s.label, x, y * cos_o if cosine else y, s.measured))
            if s.samples is not None:
                index, xs = in_plane_samples(s.samples, ti, tol)
                y = np.asarray(s.samples.values, np.float64)[index]
                if cosine:
                    y = y * np.cos(np.radians(xs))[:, None]
                w = s.samples.weight
                w = np.ones(index.size) if w is None else np.asarray(w, np.float64)[index]
                panel.points.append(Points(s.label, index, xs, broadcast_channels(y, n_ch), w))
        panels.append(panel)
    title = title_of(material_of(srcs), describe(srcs))
    return SliceData(panels, channels, drawn, "f cos" if cosine else "f", tol, log, title)


def marker_sizes(weight: np.ndarray) -> np.ndarray:
    """Marker areas (points^2) that grow with the sample weight: 4 to 30, 12 when uniform."""
    w = np.asarray(weight, np.float64)
    top = np.max(w) if w.size else 0.0
    if w.size == 0 or top <= 0 or np.all(w == top):
        return np.full(w.shape, 12.0)
    return 4.0 + 26.0 * np.clip(w / top, 0.0, 1.0)


def legend_handles(data: SliceData, panel: SlicePanel) -> list:
    """One entry per source (its line style or marker) and one per drawn channel (colour)."""
    from matplotlib.lines import Line2D

    colour = source_colour(data, panel)
    handles = [
        Line2D([], [], color=colour(k), ls=LINE_STYLES[k % len(LINE_STYLES)], label=c.label)
        for k, c in enumerate(panel.curves)
    ]
    handles += [
        Line2D(
            [],
            [],
            color=colour(len(panel.curves) + k),
            ls="",
            marker=MARKERS[k % len(MARKERS)],
            ms=4,
            label=f"{p.label} (within {data.tol:g}° of the plane)",
        )
        for k, p in enumerate(panel.points)
    ]
    if len(data.drawn) > 1:
        colours = channel_colours(data.channels)
        handles += [
            Line2D([], [], color=colours[c], lw=3, label=str(data.channels[c])) for c in data.drawn
        ]
    return handles


def source_colour(data: SliceData, panel: SlicePanel):
    """``colour(k)`` of the k-th source's legend entry (curves first, then points): grey,
    or the source's own colour where sources are told apart by colour."""
    n = len(panel.curves) + len(panel.points)
    pick = curve_colour(data.channels, data.drawn, n)
    if len(data.drawn) == 1 and n > 1:
        return lambda k: pick(k, data.drawn[0])
    return lambda k: "0.2"


def log_limits(data: SliceData):
    """``(lo, hi)`` of a log value axis: every drawn value, but at most six decades down."""
    vals = [c.y[:, data.drawn] for p in data.panels for c in p.curves]
    vals += [q.y[:, data.drawn] for p in data.panels for q in p.points]
    flat = np.concatenate([v.ravel() for v in vals]) if vals else np.array([])
    pos = flat[np.isfinite(flat) & (flat > 0)]
    if pos.size == 0:
        return None
    hi = float(pos.max()) * 2.0
    return max(float(pos.min()) * 0.5, hi * 1e-6), hi


def slice(  # the view's name in brdffit.plot (it shadows the builtin here only)
    *sources,
    theta_i=DEFAULT_THETA_I,
    channel=None,
    log: bool = False,
    tol: float = PLANE_TOL_DEG,
    labels=None,
    title: str | None = None,
    out=None,
    fig=None,
):
    """The in-plane slice ``f(theta_o)`` at each ``theta_i``, one panel per light elevation.

    Args:
        sources: any mix of models, fits (FitResult or JSON path), measured tables and
            Samples; models and tables are curves, samples the points within ``tol`` of
            the plane (module docstring), their marker area growing with their weight.
        theta_i: light elevations, degrees in ``[0, 90)``.
        channel: ``None``/``"all"`` (every channel, each in its colour), a name or an index.
        log: a log value axis (values ``<= 0`` are not drawn there).
        tol: the plane tolerance, degrees.
        labels: legend entries, one per source.
        title: the figure title (default: the material and the sources).
        out: also write the figure here (``.png``, ``.svg`` or ``.pdf``).
        fig: draw into this Figure or SubFigure instead of a new one.

    Returns:
        The :class:`~matplotlib.figure.Figure`; ``fig.plot_data`` is the
        :class:`SliceData` drawn (values ``f`` in sr^-1, angles in degrees).
    """
    data = slice_data(*sources, theta_i=theta_i, channel=channel, tol=tol, log=log, labels=labels)
    k = len(data.panels)
    fig = new_figure((4.2 * k + 0.6, 3.8), fig)
    axes = np.atleast_1d(fig.subplots(1, k, sharey=True, squeeze=False)[0])
    for ax, panel in zip(axes, data.panels, strict=True):
        colour = curve_colour(data.channels, data.drawn, len(panel.curves) + len(panel.points))
        for j, c in enumerate(panel.curves):
            for ch in data.drawn:
                ls = LINE_STYLES[j % len(LINE_STYLES)]
                ax.plot(c.x, c.y[:, ch], color=colour(j, ch), lw=1.2, ls=ls)
        for j, p in enumerate(panel.points):
            sizes = marker_sizes(p.weight)
            for ch in data.drawn:
                ax.scatter(
                    p.x,
                    p.y[:, ch],
                    s=sizes,
                    color=colour(len(panel.curves) + j, ch),
                    alpha=0.55,
                    marker=MARKERS[j % len(MARKERS)],
                    edgecolors="none",
                )
        ax.axvline(panel.theta_i, color="0.6", lw=0.6, ls=":")
        ax.set_title(f"θi = {panel.theta_i:g}°")
        ax.set_xlabel(f"θo ({DEG}; + mirror side)")
        ax.set_xlim(-90, 90)
        if log:
            ax.set_yscale("log", nonpositive="mask")
    if log and (lim := log_limits(data)) is not None:
        axes[0].set_ylim(*lim)
    axes[0].set_ylabel(f"f ({SR})")
    axes[0].legend(handles=legend_handles(data, data.panels[0]), fontsize=7, loc="best")
    fig.suptitle(title or data.title)
    return finish(fig, out, data)


__all__ = [
    "Curve",
    "DEFAULT_THETA_I",
    "PLANE_TOL_DEG",
    "Points",
    "SliceData",
    "SlicePanel",
    "check_theta_i",
    "in_plane_dirs",
    "in_plane_samples",
    "slice",
    "slice_data",
    "theta_o_grid",
]
