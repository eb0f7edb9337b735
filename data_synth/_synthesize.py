r"""``synthesize``: a model measured on a geometry by a noisy instrument.

The pipeline (see :mod:`data_synth._noise` for each effect): nominal pairs ->
retro-reflection cut-off -> jittered actual pairs -> exact ``f`` from the model ->
shot noise -> multiplicative noise -> noise floor -> :class:`brdffit.Samples` at
the nominal pairs.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

import brdffit

from . import _batch
from ._noise import Noise, jitter, retro_keep, shot
from ._random import check_seed, generator


def evaluate(model, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """``model(wi, wo)`` in float64 as a ``numpy`` ``(N, C)`` array, jitted once per bucket.

    The batch is padded to the next power of two with ``+z`` pairs (discarded), so
    repeated calls with different ``N`` reuse a handful of compilations.
    """
    return _batch.call(_eval, wi, wo, pad_value=(0.0, 0.0, 1.0), static=(model,))


def _eval(model, wi, wo):
    return model(wi, wo)


def describe_model(model) -> str:
    """``Name(field=value, ...)`` with parameter values, for sample notes."""
    if not dataclasses.is_dataclass(model):  # a plain callable
        return getattr(model, "__qualname__", type(model).__name__)
    parts = []
    if callable(getattr(model, "values", None)) and callable(getattr(model, "options", None)):
        items = {**model.values(), **model.options()}  # a brdffit model (a sum's, namespaced)
    else:
        items = {field.name: getattr(model, field.name) for field in dataclasses.fields(model)}
    for name, value in items.items():
        if isinstance(value, str | bool):
            parts.append(f"{name}={value!r}")
            continue
        arr = np.asarray(value)
        if arr.size > 8:
            parts.append(f"{name}=<{arr.dtype}{list(arr.shape)}>")
        elif arr.ndim == 0:
            parts.append(f"{name}={float(arr):.6g}")
        else:
            parts.append(f"{name}=[{', '.join(f'{x:.6g}' for x in arr.ravel())}]")
    return f"{type(model).__name__}({', '.join(parts)})"


def _default_channels(c: int) -> tuple[str, ...]:
    if c == 3:
        return ("r", "g", "b")
    if c == 1:
        return ("value",)
    raise ValueError(
        f"`synthesize(channels=...)`: the model gives {c} channels; name them explicitly."
    )


def synthesize(
    model,
    geometry,
    *,
    noise=None,
    seed: int = 0,
    channels: tuple | None = None,
    source: str = "data_synth",
    notes: tuple[tuple[str, str], ...] = (),
) -> brdffit.Samples:
    r"""Measure ``model`` on ``geometry`` as a gonioreflectometer would.

    Args:
        model: any callable ``model(wi, wo) -> f`` of shape ``(N, C)`` in sr^-1
            (a :class:`brdffit.AbstractBRDF`, a fitted model, a ``MerlTable``).
        geometry: ``(wi, wo)``, each ``(N, 3)`` local-frame unit vectors strictly above
            the horizon: a :class:`Geometry` from :func:`in_plane`, :func:`hemisphere`,
            :func:`uniform`, :func:`cosine_weighted`, :func:`half_vector_dense`,
            :func:`merl_grid`, or your own arrays.
        noise: a :class:`Noise`, a number (the relative sigma, e.g. ``0.01``), a dict
            of :class:`Noise` fields, or ``None`` for exact values.
        seed: integer ``>= 0`` seeding every noise stream; the same seed gives
            bit-identical output.
        channels: channel names; default ``("r", "g", "b")`` for 3 channels and
            ``("value",)`` for 1.
        source: recorded as ``meta.source``.
        notes: extra ``(key, value)`` string pairs appended to ``meta.notes``.

    Returns:
        :class:`brdffit.Samples` of the kept pairs at their **nominal** directions,
        values ``f`` (without the cosine) in the JAX default float dtype (computed in
        float64). ``meta.format = "synthetic"``; ``meta.n_dropped`` counts the pairs
        removed by the retro cut-off; ``meta.n_negative`` the rows with a negative
        channel (from the noise floor); ``meta.notes`` record generator, seed, model
        and noise.
    """
    noise = Noise.of(noise)
    seed = check_seed("synthesize", seed)
    wi, wo = (np.asarray(w, dtype=np.float64) for w in geometry)
    if wi.ndim != 2 or wi.shape[1] != 3 or wo.shape != wi.shape:
        raise ValueError(
            f"`synthesize(geometry=...)` must be (wi, wo) of shape (N, 3), got {wi.shape}, "
            f"{wo.shape}."
        )
    below = int(np.sum((wi[:, 2] <= 0.0) | (wo[:, 2] <= 0.0)))
    if below:
        raise ValueError(
            f"`synthesize(geometry=...)`: {below} of {wi.shape[0]} pairs are at or below the "
            "horizon (z <= 0); a rig cannot measure them."
        )

    keep = retro_keep(wi, wo, noise.retro_cutoff_deg)  # source and detector collide
    n_cut = int(wi.shape[0] - keep.sum())
    if n_cut:
        wi, wo = wi[keep], wo[keep]
    if wi.shape[0] == 0:
        raise ValueError("`synthesize`: no pairs left after the retro-reflection cut-off.")

    wi_actual, wo_actual = wi, wo
    if noise.jitter_deg > 0.0:  # positioning error: evaluate where the arms really are
        normals = generator(seed, "jitter").standard_normal((2, wi.shape[0], 2))
        wi_actual = jitter(wi, noise.jitter_deg, normals[0])
        wo_actual = jitter(wo, noise.jitter_deg, normals[1])

    f = evaluate(model, wi_actual, wo_actual)
    if f.ndim != 2 or f.shape[0] != wi.shape[0]:
        raise ValueError(f"`synthesize(model=...)` must return (N, C) values, got {f.shape}.")
    if noise.shot_exposure is not None:  # photon counting
        f = shot(f, wi[:, 2], noise.shot_exposure, generator(seed, "shot"))
    if noise.relative > 0.0:  # gain / calibration error
        f = f * (1.0 + noise.relative * generator(seed, "relative").standard_normal(f.shape))
    if noise.floor > 0.0:  # read noise, background subtraction
        f = f + noise.floor * generator(seed, "floor").standard_normal(f.shape)

    channels = _default_channels(f.shape[1]) if channels is None else tuple(channels)
    meta = brdffit.SampleMeta(
        source=source,
        format="synthetic",
        units="sr^-1",
        n_dropped=n_cut,
        n_negative=int(np.sum(np.any(f < 0.0, axis=1))),
        notes=(
            ("generator", "data_synth"),
            ("seed", str(seed)),
            ("model", describe_model(model)),
            ("noise", noise.describe()),
            *((str(k), str(v)) for k, v in notes),
        ),
    )
    return brdffit.Samples(
        jnp.asarray(wi), jnp.asarray(wo), jnp.asarray(f), channels=channels, meta=meta
    )


def summary(samples: brdffit.Samples) -> str:
    """One line about a synthetic sample set, e.g. for the CLI's report."""
    c = samples.n_channels
    text = (
        f"{len(samples)} samples, {c} channel{'s' if c != 1 else ''} "
        f"({','.join(map(str, samples.channels))})"
    )
    if samples.meta.n_dropped:
        text += f", {samples.meta.n_dropped} dropped by the retro cut-off"
    if samples.meta.n_negative:
        text += f", {samples.meta.n_negative} with a negative channel (noise floor)"
    return text
