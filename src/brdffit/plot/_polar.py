r"""``polar``: the in-plane slice as a polar lobe, ``f(\omega_i, \omega_o) \cos\theta_o``.

The angle is the signed detector angle of :mod:`brdffit.plot._slice` (0 at the normal,
at the top; positive toward the mirror side, to the right), the radius the reflected
radiance per unit irradiance ``f cos theta_o`` in sr^-1. The light's direction is drawn
as a grey ray at ``-theta_i``.
"""

from __future__ import annotations

import numpy as np

from ._slice import (
    DEFAULT_THETA_I,
    PLANE_TOL_DEG,
    legend_handles,
    log_limits,
    marker_sizes,
    slice_data,
)
from ._style import DEG, LINE_STYLES, MARKERS, SR, curve_colour, finish, new_figure


def polar_data(
    *sources, theta_i=DEFAULT_THETA_I, channel=None, tol=PLANE_TOL_DEG, log=False, labels=None
):
    """The :class:`~brdffit.plot.SliceData` :func:`polar` draws (``y = f cos theta_o``)."""
    return slice_data(
        *sources, theta_i=theta_i, channel=channel, tol=tol, log=log, labels=labels, cosine=True
    )


def polar(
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
    """The polar lobe ``f cos theta_o`` in the plane of incidence, one panel per ``theta_i``.

    Arguments as :func:`~brdffit.plot.slice`; ``log`` makes the radius logarithmic
    (six decades below the largest value). Returns the Figure; ``fig.plot_data`` is the
    :class:`~brdffit.plot.SliceData` drawn, with ``y = f cos theta_o`` (sr^-1).
    """
    data = polar_data(*sources, theta_i=theta_i, channel=channel, tol=tol, log=log, labels=labels)
    k = len(data.panels)
    fig = new_figure((4.0 * k + 0.4, 3.0), fig)
    axes = np.atleast_1d(fig.subplots(1, k, squeeze=False, subplot_kw={"projection": "polar"})[0])
    lim = log_limits(data) if log else None
    for ax, panel in zip(axes, data.panels, strict=True):
        colour = curve_colour(data.channels, data.drawn, len(panel.curves) + len(panel.points))
        ax.set_theta_zero_location("N")
        ax.set_theta_direction(-1)  # positive angles (mirror side) to the right
        ax.set_thetamin(-90)
        ax.set_thetamax(90)
        for j, c in enumerate(panel.curves):
            for ch in data.drawn:
                ax.plot(
                    np.radians(c.x),
                    c.y[:, ch],
                    color=colour(j, ch),
                    lw=1.2,
                    ls=LINE_STYLES[j % len(LINE_STYLES)],
                )
        for j, p in enumerate(panel.points):
            for ch in data.drawn:
                ax.scatter(
                    np.radians(p.x),
                    p.y[:, ch],
                    s=marker_sizes(p.weight),
                    color=colour(len(panel.curves) + j, ch),
                    alpha=0.55,
                    marker=MARKERS[j % len(MARKERS)],
                    edgecolors="none",
                )
        if lim is not None:
            from matplotlib.ticker import LogLocator

            ax.set_rscale("log")
            ax.set_rlim(*lim)
            ax.yaxis.set_major_locator(LogLocator(numticks=4))
        else:
            from matplotlib.ticker import MaxNLocator

            ax.set_rlim(0, None)
            ax.yaxis.set_major_locator(MaxNLocator(3))  # few radius labels: they share a line
        top = ax.get_rmax()
        ax.plot([np.radians(-panel.theta_i)] * 2, [ax.get_rmin(), top], color="0.55", lw=1.0)
        ax.set_title(f"θi = {panel.theta_i:g}° (light: grey ray)", fontsize=10)
        ax.set_xlabel(f"radius f cos θo ({SR}), angle θo ({DEG})", fontsize=9)
        ax.tick_params(labelsize=8)
    fig.legend(handles=legend_handles(data, data.panels[0]), fontsize=7, loc="outside right")
    fig.suptitle(title or data.title)
    return finish(fig, out, data)


__all__ = ["polar", "polar_data"]
