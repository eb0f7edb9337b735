"""Figures of a selection: the Pareto front (cost against scene ΔE00, and against held-out
error) and the sheet of renders with their ΔE00 maps. matplotlib, Agg canvas."""

from __future__ import annotations

import numpy as np

from .._atomic import atomic_path
from .._srgb import to_srgb8

__all__ = ["pareto_figure", "pareto_front", "sheet_figure", "save_png"]


def pareto_front(cost, error) -> list[int]:
    """Indices of the points no other point beats in both ``cost`` and ``error`` (lower is
    better), by increasing cost."""
    order = sorted(range(len(cost)), key=lambda i: (cost[i], error[i]))
    front, best = [], np.inf
    for i in order:
        if error[i] < best:
            front.append(i)
            best = error[i]
    return front


def _figure(w: float, h: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def pareto_figure(selection):
    """Two panels: ns per sample against scene ΔE00 p95 (the threshold dashed, the front
    drawn), and ns per sample against held-out RMSE; every candidate labelled, the chosen
    one ringed, non-converged ones as crosses."""
    rows = selection.candidates
    cost = [r.ns_per_sample for r in rows]
    de = [r.delta_e_p95 for r in rows]
    held = [float(np.mean(r.rmse_heldout)) for r in rows]
    fig = _figure(12, 5)
    axes = fig.subplots(1, 2)
    for ax, err, ylabel in (
        (axes[0], de, "scene ΔE00, 95th percentile"),
        (axes[1], held, f"held-out RMSE ({selection.metric})"),
    ):
        ok = [i for i, r in enumerate(rows) if r.converged]
        front = [ok[j] for j in pareto_front([cost[i] for i in ok], [err[i] for i in ok])]
        ax.plot([cost[i] for i in front], [err[i] for i in front], "-", color="0.6", zorder=1,
                label="Pareto front")  # fmt: skip
        for i, r in enumerate(rows):
            marker = "o" if r.converged else "x"
            ax.scatter(cost[i], err[i], marker=marker, color="C0" if r.qualifies else "C1",
                       zorder=2)  # fmt: skip
            ax.annotate(r.label, (cost[i], err[i]), textcoords="offset points", xytext=(4, 4),
                        fontsize=7)  # fmt: skip
        if selection.chosen_index is not None:
            i = selection.chosen_index
            ax.scatter(cost[i], err[i], s=220, facecolors="none", edgecolors="C3", linewidths=2,
                       zorder=3, label=f"chosen: {rows[i].label}")  # fmt: skip
        ax.set_xscale("log")
        finite = [e for e in err if np.isfinite(e)]
        if ax is axes[0]:  # ΔE00 spans 0 (the reference itself) to tens: linear below 0.1
            ax.set_yscale("symlog", linthresh=0.1, linscale=0.5)
        elif finite and min(finite) > 0:
            ax.set_yscale("log")
        ax.set_xlabel("eval cost, ns per sample (float32, measured)")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].axhline(selection.threshold, ls="--", color="C3", lw=1,
                    label=f"threshold {selection.threshold:g}")  # fmt: skip
    axes[0].legend(fontsize=8, loc="upper right")
    fig.suptitle(selection.message, fontsize=9)
    return fig


def sheet_figure(selection, max_de: float | None = None):
    """One column per candidate after the reference: the render (top) and its ΔE00 map
    (bottom, one colour scale for all, default up to twice the threshold)."""
    rows = selection.candidates
    vmax = max_de or 2.0 * selection.threshold
    n = len(rows) + 1
    fig = _figure(1.9 * n, 4.2)
    axes = fig.subplots(2, n, squeeze=False)
    ref = rows[0].fidelity.measured_image
    axes[0, 0].imshow(to_srgb8(ref), interpolation="nearest")
    axes[0, 0].set_title("reference", fontsize=8)
    axes[1, 0].axis("off")
    im = None
    for j, r in enumerate(rows, start=1):
        mark = " *" if j - 1 == selection.chosen_index else ""
        axes[0, j].imshow(to_srgb8(r.fidelity.fit_image), interpolation="nearest")
        axes[0, j].set_title(f"{r.label}{mark}", fontsize=7)
        im = axes[1, j].imshow(r.fidelity.delta_e, cmap="magma", vmin=0, vmax=vmax,
                               interpolation="nearest")  # fmt: skip
        axes[1, j].set_title(f"p95 {r.delta_e_p95:.2g}", fontsize=7)
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
    if im is not None:
        fig.colorbar(im, ax=axes[1, :].tolist(), fraction=0.02, pad=0.01, label="ΔE00")
    return fig


def save_png(fig, path) -> None:
    """Write a figure to the PNG ``path`` atomically."""
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, format="png", dpi=100)
