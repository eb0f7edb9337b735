r"""``lobe3d``: the 3-D lobe ``f(\omega_i, \cdot) \cos\theta_o`` for one light direction.

The surface is ``rho(\omega_o)\, \omega_o`` with ``rho = f(\omega_i, \omega_o) \cos\theta_o``
(sr^-1; 0 below the horizon), for the light at ``(theta_i, phi_i = 0)``. Its grid is
polar about the mirror direction ``r = (-\sin\theta_i, 0, \cos\theta_i)``: ``\omega_o``
at angle ``alpha`` from ``r`` and azimuth ``beta`` about it, with ``alpha = u^2 \cdot
180°`` for ``u`` uniform in ``[0, 1]``, so that the rows crowd the specular peak (a lobe
of a few tenths of a degree is resolved) and still cover the whole hemisphere.

Samples within ``tol`` of ``theta_i`` are drawn as points at ``rho\, \omega_o`` after
rotating each about the normal so that its ``wi`` lies at ``phi_i = 0`` (isotropy).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._slice import check_theta_i
from ._sources import (
    as_sources,
    broadcast_channels,
    channels_of,
    evaluate,
    material_of,
    n_channels_of,
)
from ._style import SR, VALUE_CMAP, channel_weights, finish, new_figure, title_of

#: Rows (``alpha``) and columns (``beta``) of the surface grid.
N_ALPHA = 64
N_BETA = 72
#: Default ``theta_i`` tolerance of the samples drawn, degrees.
TOL_DEG = 2.0


@dataclass
class Lobe:
    """One source's surface: ``wo (A, B, 3)``, ``f (A, B, C)``, ``rho (A, B)`` (the channel
    combination of ``f`` times ``cos theta_o``, clipped at 0); or, for samples, ``index``
    into the Samples, the rotated ``wo (n, 3)``, ``f (n, C)`` and ``rho (n,)``."""

    label: str
    wo: np.ndarray
    f: np.ndarray
    rho: np.ndarray
    index: np.ndarray | None = None


@dataclass
class LobeData:
    """What :func:`lobe3d` draws (``fig.plot_data``): ``wi (3,)``, ``alpha``, ``beta`` of the
    grid (degrees), the channel weights of ``rho`` and the lobes."""

    theta_i: float
    wi: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    weights: np.ndarray
    channel_label: str
    lobes: list[Lobe] = field(default_factory=list)
    title: str = ""


def lobe_grid(theta_i: float):
    """``(wi (3,), alpha (A,), beta (B,), wo (A, B, 3))``, angles in degrees (module docstring)."""
    ti = np.radians(theta_i)
    wi = np.array([np.sin(ti), 0.0, np.cos(ti)])
    r = np.array([-np.sin(ti), 0.0, np.cos(ti)])  # the mirror direction
    e1 = np.array([np.cos(ti), 0.0, np.sin(ti)])  # r, e1, e2 orthonormal
    e2 = np.array([0.0, 1.0, 0.0])
    alpha = np.linspace(0.0, 1.0, N_ALPHA) ** 2 * 180.0
    beta = np.linspace(0.0, 360.0, N_BETA + 1)  # closed, so the surface has no seam
    a, b = np.meshgrid(np.radians(alpha), np.radians(beta), indexing="ij")
    wo = np.cos(a)[..., None] * r + np.sin(a)[..., None] * (
        np.cos(b)[..., None] * e1 + np.sin(b)[..., None] * e2
    )
    return wi, alpha, beta, wo


def rotate_to_plane(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """``wo`` rotated about the normal by ``-phi_i``, so that its ``wi`` lies at ``phi_i = 0``."""
    phi = np.arctan2(wi[:, 1], wi[:, 0])
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([c * wo[:, 0] + s * wo[:, 1], -s * wo[:, 0] + c * wo[:, 1], wo[:, 2]], -1)


def lobe_data(*sources, theta_i=30.0, channel=None, tol=TOL_DEG, labels=None) -> LobeData:
    """The :class:`LobeData` :func:`lobe3d` draws."""
    (theta_i,) = check_theta_i(theta_i)
    srcs = as_sources(sources, labels)
    wi, alpha, beta, wo = lobe_grid(theta_i)
    n_ch = n_channels_of(srcs, (wi[None], wo[:1, 0]))
    weights, label = channel_weights(channels_of(srcs, n_ch), channel)
    data = LobeData(theta_i, wi, alpha, beta, weights, label)
    data.title = title_of(material_of(srcs), f"lobe f cos θo at θi = {theta_i:g}°")
    for s in srcs:
        if s.brdf is not None:
            f = broadcast_channels(evaluate(s.brdf, np.broadcast_to(wi, wo.shape), wo), n_ch)
            rho = np.maximum(f @ weights * wo[..., 2], 0.0)
            data.lobes.append(Lobe(s.label, wo, f, rho))
        else:
            swi = np.asarray(s.samples.wi, np.float64)
            ti = np.degrees(np.arccos(np.clip(swi[:, 2], -1, 1)))
            index = np.flatnonzero(np.abs(ti - theta_i) <= tol)
            swo = rotate_to_plane(swi[index], np.asarray(s.samples.wo, np.float64)[index])
            f = broadcast_channels(np.asarray(s.samples.values, np.float64)[index], n_ch)
            rho = np.maximum(f @ weights * swo[:, 2], 0.0)
            data.lobes.append(Lobe(s.label, swo, f, rho, index))
    return data


def lobe3d(
    *sources, theta_i=30.0, channel=None, tol=TOL_DEG, labels=None, title=None, out=None, fig=None
):
    """The 3-D lobe ``f(wi, .) cos theta_o`` of each source for the light at ``theta_i``.

    One 3-D panel per model or table (the surface coloured by its radius); samples are
    points, drawn in the first surface's panel (or their own when there is none).
    Arguments as :func:`~brdffit.plot.slice`; ``channel`` as
    :func:`~brdffit.plot.halfdiff` (default: luminance). Returns the Figure;
    ``fig.plot_data`` is the :class:`LobeData` drawn.
    """
    from matplotlib.colors import Normalize

    data = lobe_data(*sources, theta_i=theta_i, channel=channel, tol=tol, labels=labels)
    surfaces = [lobe for lobe in data.lobes if lobe.index is None]
    points = [lobe for lobe in data.lobes if lobe.index is not None]
    k = max(len(surfaces), 1)
    fig = new_figure((4.2 * k + 0.8, 4.2), fig)
    axes = np.atleast_1d(fig.subplots(1, k, squeeze=False, subplot_kw={"projection": "3d"})[0])
    top = max([float(np.max(lobe.rho)) for lobe in data.lobes if lobe.rho.size] + [1e-12])
    norm = Normalize(0.0, top)
    # the axes' half width: the farthest point of any lobe from the normal's axis
    reach = (
        max(
            [
                float(np.max(np.abs(lobe.rho[..., None] * lobe.wo[..., :2])))
                for lobe in data.lobes
                if lobe.rho.size
            ]
            + [top * 0.25]
        )
        * 1.05
    )
    height = (
        max(
            [float(np.max(lobe.rho * lobe.wo[..., 2])) for lobe in data.lobes if lobe.rho.size]
            + [reach * 0.5]
        )
        * 1.05
    )
    import matplotlib

    cmap = matplotlib.colormaps[VALUE_CMAP]
    for j, ax in enumerate(axes):
        if j < len(surfaces):
            lobe = surfaces[j]
            xyz = lobe.rho[..., None] * lobe.wo
            ax.plot_surface(
                xyz[..., 0],
                xyz[..., 1],
                xyz[..., 2],
                facecolors=cmap(norm(lobe.rho)),
                rstride=1,
                cstride=1,
                linewidth=0,
                antialiased=False,
                shade=False,
            )
            ax.set_title(lobe.label, fontsize=9)
        if j == 0:
            for q in points:
                xyz = q.rho[:, None] * q.wo
                ax.scatter(
                    xyz[:, 0],
                    xyz[:, 1],
                    xyz[:, 2],
                    s=6,
                    color="0.15",
                    label=f"{q.label} (θi within {tol:g}°)",
                )
            if points:
                ax.legend(fontsize=7, loc="upper left")
            if not surfaces:
                ax.set_title(points[0].label, fontsize=9)
        tip = min(
            reach / max(data.wi[0], 1e-9), height / max(data.wi[2], 1e-9)
        )  # the light ray, inside the axes
        ax.plot([0, tip * data.wi[0]], [0, 0], [0, tip * data.wi[2]], color="0.5", lw=1.2)
        ax.text(tip * data.wi[0], 0, tip * data.wi[2], "light", color="0.4", fontsize=7)
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach, reach)
        ax.set_zlim(0, height)
        ax.set_box_aspect((2 * reach, 2 * reach, height))  # equal scales on the three axes
        ax.set_xlabel(f"x ({SR})", fontsize=8)
        ax.set_ylabel(f"y ({SR})", fontsize=8)
        ax.set_zlabel(f"z ({SR})", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.view_init(elev=22, azim=-70)
    mappable = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(mappable, ax=list(axes), fraction=0.03, pad=0.05)
    cb.set_label(f"f cos θo ({SR}), {data.channel_label}", fontsize=8)
    fig.suptitle(title or data.title)
    return finish(fig, out, data)


__all__ = ["Lobe", "LobeData", "lobe3d", "lobe_data", "lobe_grid", "rotate_to_plane"]
