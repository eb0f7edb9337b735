r"""``residuals``: a fit's signed, weighted residuals over the fitted samples.

For each sample ``k`` of the fit domain (``theta_i`` and ``theta_o`` at most the fit's
``max_theta``, both above the horizon) and each channel ``c``, the residual the fit
minimised, :func:`brdffit.fit.residual` of the fit's metric:

.. math:: r_{k,c} = w_k\, \big(\rho(f_c(\omega_{i,k}, \omega_{o,k})) - \rho(f_{ref,k,c})\big),

with ``rho`` the metric's transform (``cbrt(f cos theta_i)`` for the default
lightness metric) and ``w_k`` the sample weight. Drawn as a ``(theta_i,
theta_o)`` scatter coloured by the residual (largest on top) and a histogram per
channel. A band of one sign along ``theta_o`` says the lobe is misplaced; residuals
that grow toward the edge of the domain say the domain or the metric was wrong.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fit import DEFAULT_METRIC, FitResult, residual
from ._sources import as_source, broadcast_channels, evaluate, material_of
from ._style import (
    DEG,
    SIGNED_CMAP,
    channel_colours,
    channel_weights,
    finish,
    new_figure,
    pick_channels,
    title_of,
)

#: Units of each metric's residual, for the axes (the fit's own table is not public).
UNITS = {
    "l2": "sr$^{-1}$",
    "cosine-weighted": "sr$^{-1}$",
    "log": "log units",
    "cube-root": "sr$^{-1/3}$",
    "lightness": "sr$^{-1/3}$",
}


@dataclass
class ResidualData:
    """What :func:`residuals` draws (``fig.plot_data``).

    ``index`` are the samples in the fit domain (indices into the Samples); ``theta_i``,
    ``theta_o`` their angles in degrees; ``r (n, C)`` the signed weighted residuals;
    ``y (n,)`` their channel combination (``weights``), the scatter's colour; ``rms (C,)``.
    """

    index: np.ndarray
    theta_i: np.ndarray
    theta_o: np.ndarray
    r: np.ndarray
    y: np.ndarray
    rms: np.ndarray
    weights: np.ndarray
    channels: tuple
    drawn: list
    metric: str
    max_theta: float
    channel_label: str
    title: str


def residual_data(fit, samples, *, metric=None, max_theta=None, channel=None, labels=None):
    """The :class:`ResidualData` :func:`residuals` draws."""
    src = as_source(fit, None if labels is None else labels[0])
    if src.brdf is None or src.measured:
        raise ValueError("residuals: the first source must be a fit or a model.")
    data_src = as_source(samples)
    if data_src.samples is None:
        raise ValueError("residuals: the second source must be the fitted Samples.")
    s = data_src.samples
    res: FitResult | None = src.fit
    metric = metric or (res.metric if res is not None else DEFAULT_METRIC)
    if max_theta is None:
        max_theta = res.max_theta if res is not None else 80.0
    wi = np.asarray(s.wi, np.float64)
    wo = np.asarray(s.wo, np.float64)
    # the fit domain, as the fitter cuts it: theta <= max_theta as a cosine bound
    cos_max = max(np.cos(np.radians(max_theta + 1e-9)), 0.0)
    low = np.minimum(wi[:, 2], wo[:, 2])
    index = np.flatnonzero((low >= cos_max) & (low > 0))
    values = np.asarray(s.values, np.float64)[index]
    f = broadcast_channels(evaluate(src.brdf, wi[index], wo[index]), values.shape[1])
    weight = None if s.weight is None else np.asarray(s.weight, np.float64)[index]
    r = np.asarray(residual(metric, f, values, wi[index, 2], weight), np.float64)
    weights, label = channel_weights(s.channels, channel)
    theta_i = np.degrees(np.arccos(np.clip(wi[index, 2], -1, 1)))
    theta_o = np.degrees(np.arccos(np.clip(wo[index, 2], -1, 1)))
    rms = np.sqrt(np.mean(r**2, axis=0)) if index.size else np.zeros(values.shape[1])
    title = title_of(material_of([data_src, src]), f"{src.label} residuals")
    return ResidualData(
        index,
        theta_i,
        theta_o,
        r,
        r @ weights,
        rms,
        weights,
        tuple(s.channels),
        pick_channels(s.channels, channel),
        metric,
        float(max_theta),
        label,
        title,
    )


def residuals(
    fit,
    samples,
    *,
    metric=None,
    max_theta=None,
    channel=None,
    labels=None,
    title=None,
    out=None,
    fig=None,
):
    """A fit's residuals over the fitted samples: a ``(theta_i, theta_o)`` scatter and histograms.

    Args:
        fit: a FitResult, a fit JSON's path, or a model (with ``metric``).
        samples: the Samples it was fitted to.
        metric: the residual's metric (default: the fit's, else the fitter's default).
        max_theta: the fit domain in degrees (default: the fit's, else 80).
        channel: the scatter's channel: ``None`` (the luminance of ``r, g, b``), a name
            or an index; the histogram draws every channel for ``None``.
        labels, title, out, fig: as :func:`~brdffit.plot.slice`.

    Returns:
        The Figure; ``fig.plot_data`` is the :class:`ResidualData` drawn.
    """
    from matplotlib.colors import Normalize

    data = residual_data(
        fit, samples, metric=metric, max_theta=max_theta, channel=channel, labels=labels
    )
    unit = UNITS.get(data.metric, "metric units")
    fig = new_figure((9.0, 3.8), fig)
    ax, hx = fig.subplots(1, 2, width_ratios=(1.25, 1.0))
    mag = np.abs(data.y)
    lim = float(np.percentile(mag, 99)) if mag.size else 1.0
    lim = lim if lim > 0 else 1.0
    order = np.argsort(mag)  # the largest residuals drawn last, on top
    art = ax.scatter(
        data.theta_i[order],
        data.theta_o[order],
        c=data.y[order],
        s=10,
        cmap=SIGNED_CMAP,
        norm=Normalize(-lim, lim),
        edgecolors="none",
    )
    cb = fig.colorbar(art, ax=ax, fraction=0.05, pad=0.02)
    cb.set_label(f"weighted residual ({unit}), {data.channel_label}", fontsize=8)
    ax.set_xlim(0, data.max_theta)
    ax.set_ylim(0, data.max_theta)
    ax.set_xlabel(f"θi ({DEG})")
    ax.set_ylabel(f"θo ({DEG})")
    ax.set_title(f"{data.metric} residual, fit model − data", fontsize=9)
    colours = channel_colours(data.channels)
    span = float(np.percentile(np.abs(data.r[:, data.drawn]), 99.5)) if data.r.size else 1.0
    bins = np.linspace(-span, span, 61) if span > 0 else 61
    for ch in data.drawn:
        hx.hist(
            np.clip(data.r[:, ch], -span, span),
            bins=bins,
            histtype="step",
            lw=1.2,
            color=colours[ch],
            label=f"{data.channels[ch]}: rms {data.rms[ch]:.3g}",
        )
    hx.axvline(0.0, color="0.4", lw=0.7)
    hx.set_xlabel(f"weighted residual ({unit}; clipped to the 99.5th percentile)", fontsize=8)
    hx.set_ylabel("samples")
    hx.legend(fontsize=7)
    hx.set_title(f"{data.index.size} samples with θ ≤ {data.max_theta:g}°", fontsize=9)
    fig.suptitle(title or data.title)
    return finish(fig, out, data)


__all__ = ["ResidualData", "UNITS", "residual_data", "residuals"]
