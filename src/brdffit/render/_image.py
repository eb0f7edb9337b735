"""Images for people: the relative-error map and the comparison sheet (matplotlib).

Images are arrays ``(H, W, C)`` of linear radiance, rows top to bottom, with
``C = 3`` (R, G, B) or ``C = 1`` (grey). Image files (EXR, PNG) are read and
written by :mod:`brdffit.io`; the sheet is written atomically, like them.
"""

from __future__ import annotations

import os
import textwrap

import numpy as np
from jaxtyping import Float

from .._atomic import atomic_path
from .._srgb import as_rgb, to_srgb8

__all__ = ["relative_error", "comparison_figure", "comparison_sheet"]


def relative_error(measured, fitted) -> Float[np.ndarray, "h w"]:
    r"""Per-pixel relative error ``|fitted - measured| / |measured|`` (Euclidean over channels).

    NaN where both images are 0 (background); where only ``measured`` is dark the
    denominator is floored at ``1e-3 max|measured|`` so that the map stays finite.
    Returns ``(H, W)`` float64.
    """
    m = as_rgb(measured, "relative_error").astype(np.float64)
    f = as_rgb(fitted, "relative_error").astype(np.float64)
    if m.shape != f.shape:
        raise ValueError(f"images differ in shape: measured {m.shape}, fitted {f.shape}.")
    num = np.linalg.norm(f - m, axis=-1)
    den = np.linalg.norm(m, axis=-1)
    floor = 1e-3 * (np.max(den) if np.max(den) > 0 else 1.0)
    rel = num / np.maximum(den, floor)
    empty = (den == 0) & (np.linalg.norm(f, axis=-1) == 0)
    return np.where(empty, np.nan, rel)


def _wrap_titles(fig, axes) -> None:
    """Re-wrap each axes title onto more lines until it is no wider than its axes.

    A title wider than its panel runs into its neighbour's (a long file name in
    ``brdffit compare``); wrapping keeps every word and the figure size. Wrapped
    titles are taller, and the constrained layout then shrinks the panels, so the
    layout is redone until no title changes.
    """
    texts = [ax.title.get_text() for ax in axes]
    chars = [len(t) for t in texts]  # the line length each title is wrapped to
    for _ in range(4):
        fig.draw_without_rendering()  # lay the panels out, so that their widths are known
        renderer = fig.canvas.get_renderer()
        changed = False
        for k, ax in enumerate(axes):
            width = ax.get_window_extent(renderer).width
            while chars[k] > 4 and ax.title.get_window_extent(renderer).width > width:
                chars[k] = max(4, int(chars[k] * 0.85))
                ax.title.set_text(textwrap.fill(texts[k], chars[k]))
                changed = True
        if not changed:
            return


def comparison_figure(
    measured,
    fitted,
    *,
    exposure: float = 0.0,
    titles=("measured", "fitted"),
    max_error: float | None = None,
    suptitle: str | None = None,
):
    """The matplotlib ``Figure`` of ``measured | fitted | relative-error heat map``.

    Both images are linear radiance of the same shape; the first two panels are
    sRGB-encoded with ``exposure`` (EV). The heat map is :func:`relative_error`,
    scaled from 0 to ``max_error`` (default: its 99th percentile), with a colour
    bar. A title wider than its panel is wrapped onto several lines. The figure has
    an Agg canvas; :func:`comparison_sheet` writes it to a PNG.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rel = relative_error(measured, fitted)
    vals = rel[np.isfinite(rel)]
    vmax = (
        max_error
        if max_error is not None
        else (float(np.percentile(vals, 99)) if vals.size else 1.0)
    )
    vmax = max(vmax, 1e-6)
    # constrained layout makes room above the panels for wrapped titles and the suptitle
    fig = Figure(figsize=(12, 4.2), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    for ax, img, title in zip(axes[:2], (measured, fitted), titles, strict=True):
        ax.imshow(to_srgb8(img, exposure), interpolation="nearest")
        ax.set_title(title)
    im = axes[2].imshow(rel, cmap="inferno", vmin=0.0, vmax=vmax, interpolation="nearest")
    axes[2].set_title("relative error |fit - meas| / |meas|")
    fig.colorbar(im, ax=axes[2], fraction=0.046, pad=0.04)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    if suptitle:
        fig.suptitle(suptitle)
    _wrap_titles(fig, axes)
    return fig


def comparison_sheet(
    measured,
    fitted,
    path,
    *,
    exposure: float = 0.0,
    titles=("measured", "fitted"),
    max_error: float | None = None,
    suptitle: str | None = None,
) -> dict:
    """Write :func:`comparison_figure` of ``measured`` and ``fitted`` to the PNG ``path``.

    The options are :func:`comparison_figure`'s. Returns ``{"path", "rel_rms",
    "rel_max"}``: the relative error's RMS and maximum over the pixels lit in
    either image.
    """
    fig = comparison_figure(
        measured, fitted, exposure=exposure, titles=titles, max_error=max_error, suptitle=suptitle
    )
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, format="png", bbox_inches="tight")
    rel = relative_error(measured, fitted)
    vals = rel[np.isfinite(rel)]
    return {
        "path": os.fspath(path),
        "rel_rms": float(np.sqrt(np.mean(vals**2))) if vals.size else 0.0,
        "rel_max": float(vals.max()) if vals.size else 0.0,
    }
