"""Quality presets: one word for the settings that trade a fit's or a render's time for
its error, ``quality="draft" | "default" | "exact"``.

Each preset is a measured point (the README's "Quality presets" table gives its time and
error, and the benchmark file it comes from):

- **fit** (:func:`brdffit.fit`): the dtype, the samples fitted (a seeded random draw in
  the fit domain when the table is larger) and the starting points;

  - ``draft``: float32, 10,000 samples, 1 start (no exploration phase, which also
    compiles a smaller program);
  - ``default``: the samples' dtype, 100,000 samples (``brdffit fit``'s default), 8
    starts;
  - ``exact``: float64, every sample, 8 starts.

- **render** (:func:`brdffit.render`): the shading mode and the tessellation;

  - ``draft``: Phong shading on a UV sphere of 8 rings (224 faces);
  - ``default``: Phong shading on 32 rings (3,968 faces), the renderer's default;
  - ``exact``: the ray-cast analytic sphere (``shading="exact"``), or Phong shading on a
    given :class:`brdffit.Mesh`, which the ray caster cannot draw.

An argument given explicitly wins over its preset's value. ``quality=None`` (the
default of both functions) applies no preset: every argument keeps its own default and
:func:`brdffit.fit` fits every sample.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "QUALITIES",
    "FIT_QUALITY",
    "RENDER_QUALITY",
    "check_quality",
    "fit_quality",
    "render_quality",
    "quality_subsample",
]

#: The preset names, cheapest first.
QUALITIES = ("draft", "default", "exact")

#: The fit presets: ``dtype`` (``None``: the samples' own), ``samples`` (the most samples
#: fitted, a seeded random draw in the fit domain; ``None``: all) and ``multistart``.
FIT_QUALITY = {
    "draft": {"dtype": "float32", "samples": 10_000, "multistart": 1},
    "default": {"dtype": None, "samples": 100_000, "multistart": 8},
    "exact": {"dtype": "float64", "samples": None, "multistart": 8},
}

#: The render presets: ``shading`` and ``tessellation`` (UV-sphere rings or icosphere
#: subdivisions; ``None``: the mesh kind's default, or not used).
RENDER_QUALITY = {
    "draft": {"shading": "phong", "tessellation": {"uv-sphere": 8, "icosphere": 1}},
    "default": {"shading": "phong", "tessellation": {"uv-sphere": 32, "icosphere": 3}},
    "exact": {"shading": "exact", "tessellation": None},
}

#: ``fit(multistart=...)`` when neither the call nor a preset gives one.
DEFAULT_MULTISTART = 8


def check_quality(quality, api: str) -> str | None:
    """``quality`` itself if it is None or a preset name; else a one-line ValueError that
    names ``api`` (e.g. ``"fit"``) and the allowed values."""
    if quality is None or (isinstance(quality, str) and quality in QUALITIES):
        return quality
    allowed = ", ".join(repr(q) for q in QUALITIES)
    raise ValueError(f"`{api}(quality=...)` must be one of {allowed} or None, got {quality!r}.")


def fit_quality(quality, *, multistart=None, dtype=None) -> dict:
    """The fit settings of ``quality`` with the explicit arguments over them:
    ``{"dtype", "samples", "multistart"}`` (``dtype`` a numpy dtype or None).

    Raises:
        ValueError: an unknown preset, or float64 (``"exact"``) without JAX's x64 mode.
    """
    check_quality(quality, "fit")
    preset = FIT_QUALITY[quality] if quality is not None else {}
    if dtype is None and preset.get("dtype") is not None:
        dtype = np.dtype(preset["dtype"])
        if dtype == np.float64:
            import jax

            if not jax.config.jax_enable_x64:
                raise ValueError(
                    f"`fit(quality={quality!r})` fits in float64, which needs JAX's x64 mode: "
                    "call jax.config.update('jax_enable_x64', True) first, or pass a dtype."
                )
    if multistart is None:
        multistart = preset.get("multistart", DEFAULT_MULTISTART)
    return {"dtype": dtype, "samples": preset.get("samples"), "multistart": multistart}


def quality_subsample(samples, n: int | None, max_theta: float, seed: int = 0):
    """At most ``n`` of ``samples``: a seeded random draw (``numpy.random.default_rng(seed)``,
    without replacement, in the samples' order) among those in the fit domain
    (``theta_i, theta_o <= max_theta``); the samples themselves when they are fewer."""
    if n is None or len(samples) <= n:
        return samples
    cos_max = max(math.cos(math.radians(float(max_theta) + 1e-9)), 0.0)
    lowest = np.minimum(np.asarray(samples.wi)[:, 2], np.asarray(samples.wo)[:, 2])
    inside = np.flatnonzero((lowest >= cos_max) & (lowest > 0))
    if inside.size <= n:
        return samples
    pick = np.sort(np.random.default_rng(seed).choice(inside, size=int(n), replace=False))
    return samples.select(pick)


def render_quality(quality, *, shading=None, tessellation=None, mesh=None) -> dict:
    """The render settings of ``quality`` for ``mesh`` (``"uv-sphere"``, ``"icosphere"``,
    None for the UV sphere, or anything else: a :class:`brdffit.Mesh` or an OBJ's path)
    with the explicit arguments over them: ``{"shading", "tessellation"}``. Without a
    preset, shading is ``"phong"`` and the tessellation the renderer's default.

    Raises:
        ValueError: an unknown preset.
    """
    check_quality(quality, "render")
    preset = RENDER_QUALITY[quality] if quality is not None else {}
    kind = "uv-sphere" if mesh is None else mesh
    sphere = isinstance(kind, str) and kind in ("uv-sphere", "icosphere")
    if shading is None:
        shading = preset.get("shading", "phong")
        if shading == "exact" and not sphere:
            shading = "phong"  # the ray caster draws only the analytic sphere, not a mesh
    if tessellation is None and sphere and preset.get("tessellation"):
        tessellation = preset["tessellation"][kind]
    return {"shading": shading, "tessellation": tessellation}
