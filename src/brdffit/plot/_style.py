"""How every view looks: figures without pyplot, channel colours, colour maps, units, saving.

Figures are :class:`matplotlib.figure.Figure` objects with their own Agg canvas: no
pyplot state, so they work headless and in threads. Defaults:

- colour maps are perceptually uniform: ``magma`` for BRDF values (log scale), and a
  diverging map from Crameri's set (``berlin``, matplotlib >= 3.10; ``coolwarm``
  before) for signed residuals and log ratios;
- each channel is drawn in its own colour (red, green and blue for ``r, g, b``;
  viridis samples for spectral channels), each source in its own line style;
- every axis carries its unit.
"""

from __future__ import annotations

import os

import matplotlib
import numpy as np

from .._atomic import atomic_path

#: Sequential colour map of BRDF values (perceptually uniform).
VALUE_CMAP = "magma"
#: Diverging colour map of signed residuals and log ratios (perceptually uniform).
SIGNED_CMAP = "berlin" if "berlin" in matplotlib.colormaps else "coolwarm"
#: Line style of the k-th model or table curve, and marker of the k-th set of samples.
LINE_STYLES = ("-", "--", "-.", ":")
MARKERS = ("o", "s", "^", "D", "v")
#: Unit strings of the axes.
SR = "sr$^{-1}$"
DEG = "degrees"
#: Rec. 709 luminance of linear sRGB: how an RGB map is reduced to one value per pixel.
LUMINANCE = (0.2126, 0.7152, 0.0722)
#: File formats :func:`save` writes, by extension.
FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}

_RGB = {"r": "#d62728", "g": "#2ca02c", "b": "#1f77b4"}


def new_figure(figsize: tuple[float, float], fig=None):
    """A :class:`~matplotlib.figure.Figure` with an Agg canvas, or ``fig`` (a (sub)figure)."""
    if fig is not None:
        return fig
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = Figure(figsize=figsize, dpi=100, layout="constrained")
    FigureCanvasAgg(out)
    return out


def channel_colours(channels) -> list:
    """One colour per channel name: red, green, blue for r, g, b; viridis for the others."""
    names = [str(c).lower() for c in channels]
    if all(n in _RGB for n in names):
        return [_RGB[n] for n in names]
    if len(names) == 1:
        return ["black"]
    cmap = matplotlib.colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.0, 0.9, len(names))]


def curve_colour(channels, drawn, n_sources: int):
    """``colour(j, ch)``: the colour of source ``j``'s curve in channel ``ch``.

    Each channel in its own colour; where one channel of several sources is drawn, each
    source in its own colour instead (tab10), so that more sources than line styles
    stay apart.
    """
    colours = channel_colours(channels)
    if len(drawn) == 1 and n_sources > 1:
        cycle = matplotlib.colormaps["tab10"].colors
        return lambda j, ch: cycle[j % len(cycle)]
    return lambda j, ch: colours[ch]


def pick_channels(channels, channel) -> list[int]:
    """Indices of the channels a curve view draws: all for ``None`` or ``"all"``, else one.

    ``channel`` is a channel name (``"g"``) or an index.
    """
    if channel is None or channel == "all":
        return list(range(len(channels)))
    names = [str(c) for c in channels]
    if isinstance(channel, int | np.integer) and not isinstance(channel, bool):
        if not 0 <= channel < len(names):
            raise ValueError(f"channel {channel} is out of range for channels {names}.")
        return [int(channel)]
    if str(channel) in names:
        return [names.index(str(channel))]
    raise ValueError(f"channel must be one of {names}, 'all' or an index, got {channel!r}.")


def channel_weights(channels, channel) -> tuple[np.ndarray, str]:
    """``(weights (C,), label)`` that reduce channels to the one value a map shows.

    ``None``/``"all"``: the luminance ``Y`` of ``r, g, b`` (:data:`LUMINANCE`), or the
    mean of other channels; a name or index: that channel alone.
    """
    names = [str(c).lower() for c in channels]
    if channel is None or channel == "all":
        if names == ["r", "g", "b"]:
            return np.asarray(LUMINANCE), "luminance Y"
        return np.full(len(names), 1.0 / len(names)), "mean of channels"
    (k,) = pick_channels(channels, channel)
    w = np.zeros(len(names))
    w[k] = 1.0
    return w, f"channel {channels[k]}"


def save(fig, path) -> str:
    """Write ``fig`` to ``path`` (PNG, SVG or PDF by extension) atomically; returns the path.

    The file appears whole or not at all (:func:`brdffit._atomic.atomic_path`). SVG and
    PDF carry no date, so that a figure drawn twice gives the same file.
    """
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext not in FORMATS:
        raise ValueError(
            f"cannot write {path!r}: the extension must be one of {', '.join(FORMATS)}."
        )
    meta = {"Date": None} if ext in (".svg", ".pdf") else {}
    with atomic_path(path, ext) as tmp:
        fig.savefig(tmp, format=FORMATS[ext], metadata=meta)
    return path


def finish(fig, out, data):
    """Attach the drawn data to ``fig`` (``fig.plot_data``), save it to ``out`` if given."""
    fig.plot_data = data
    if out is not None:
        save(fig, out)
    return fig


def title_of(material: str, what: str) -> str:
    """A figure title naming the material first: ``"cayman: cook-torrance fit vs data"``."""
    return f"{material}: {what}" if material else what


__all__ = [
    "DEG",
    "FORMATS",
    "LINE_STYLES",
    "LUMINANCE",
    "MARKERS",
    "SIGNED_CMAP",
    "SR",
    "VALUE_CMAP",
    "channel_colours",
    "channel_weights",
    "curve_colour",
    "finish",
    "new_figure",
    "pick_channels",
    "save",
    "title_of",
]
