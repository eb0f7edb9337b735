r"""Instrument effects of a gonioreflectometer, applied to exact model values.

A measurement of ``f`` at nominal directions ``(wi, wo)`` goes through, in order:

1. **Retro-reflection cut-off.** Pairs whose angle between ``wi`` and ``wo`` is below
   ``retro_cutoff_deg`` are dropped: there the source and the detector would collide.
2. **Positioning jitter.** Light and detector each land off their nominal direction
   by an isotropic Gaussian offset in the tangent plane, ``jitter_deg`` per axis (the
   angular error is Rayleigh-distributed: mean ``sigma sqrt(pi/2)``, RMS
   ``sigma sqrt(2)``). The BRDF is evaluated at the **actual** directions; the
   samples record the **nominal** ones, as a real rig does.
3. **Shot noise.** The detector counts photons,
   ``counts ~ Poisson(f cos(theta_i) * exposure)``, and reports
   ``f = counts / (cos(theta_i) * exposure)`` (nominal ``theta_i``), so its variance is
   ``f / (cos(theta_i) exposure)``. ``exposure`` is in counts per (sr^-1 x unit cosine).
4. **Multiplicative noise** (gain and calibration drift): ``f <- f (1 + relative * N(0, 1))``.
5. **Additive noise floor** (read noise, background subtraction): ``f <- f + floor * N(0, 1)``,
   ``floor`` in sr^-1. It makes small negative values, which are real data.

All draws are independent per sample and per channel, each effect from its own
seeded stream (:mod:`data_synth._random`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import brdffit

from . import _batch


def _nonneg(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"`Noise({name}=...)` must be a number >= 0, got {value!r}.") from None
    if not math.isfinite(x) or x < 0.0:
        raise ValueError(f"`Noise({name}=...)` must be a finite number >= 0, got {value!r}.")
    return x


@dataclass(frozen=True)
class Noise:
    """The instrument effects of one synthetic measurement (all off by default).

    Attributes:
        relative: standard deviation of the multiplicative Gaussian error (0.01 = 1 %).
        floor: standard deviation of the additive Gaussian noise floor, sr^-1.
        shot_exposure: photon counts per unit ``f cos(theta_i)``; ``None`` turns shot
            noise off. Larger exposures mean less noise.
        jitter_deg: per-axis standard deviation of the positioning error, degrees.
        retro_cutoff_deg: pairs with ``angle(wi, wo) < retro_cutoff_deg`` are dropped.
    """

    relative: float = 0.0
    floor: float = 0.0
    shot_exposure: float | None = None
    jitter_deg: float = 0.0
    retro_cutoff_deg: float = 0.0

    def __post_init__(self):
        for name in ("relative", "floor", "jitter_deg", "retro_cutoff_deg"):
            object.__setattr__(self, name, _nonneg(name, getattr(self, name)))
        if self.retro_cutoff_deg >= 180.0:
            raise ValueError(
                f"`Noise(retro_cutoff_deg=...)` must be below 180, got {self.retro_cutoff_deg}."
            )
        if self.shot_exposure is not None:
            exposure = _nonneg("shot_exposure", self.shot_exposure)
            if exposure == 0.0:
                raise ValueError("`Noise(shot_exposure=...)` must be > 0 (or None for off), got 0.")
            object.__setattr__(self, "shot_exposure", exposure)

    @classmethod
    def of(cls, noise) -> Noise:
        """``None`` -> no effects; a number -> that relative sigma; a dict -> keyword fields."""
        if noise is None:
            return cls()
        if isinstance(noise, cls):
            return noise
        if isinstance(noise, dict):
            unknown = set(noise) - set(cls.__dataclass_fields__)
            if unknown:
                known = ", ".join(cls.__dataclass_fields__)
                raise ValueError(f"`Noise`: unknown field(s) {sorted(unknown)}; known: {known}.")
            return cls(**noise)
        return cls(relative=noise)

    def describe(self) -> str:
        """A one-line summary for sample notes, e.g. ``relative=0.01, jitter_deg=0.1``."""
        parts = [
            f"{name}={getattr(self, name):g}"
            for name in self.__dataclass_fields__
            if getattr(self, name) not in (None, 0.0)
        ]
        return ", ".join(parts) or "none"


def pair_angle(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """Angle between ``wi`` and ``wo``, radians: ``atan2(|wi x wo|, wi . wo)``, exact near 0."""
    cross = np.linalg.norm(np.cross(wi, wo), axis=-1)
    return np.arctan2(cross, np.sum(wi * wo, axis=-1))


def retro_keep(wi: np.ndarray, wo: np.ndarray, cutoff_deg: float) -> np.ndarray:
    """Boolean ``(N,)``: True where ``angle(wi, wo) >= cutoff_deg`` (the rig can measure)."""
    if cutoff_deg <= 0.0:
        return np.ones(wi.shape[0], dtype=bool)
    return pair_angle(wi, wo) >= np.deg2rad(cutoff_deg)


def jitter(w: np.ndarray, sigma_deg: float, normals: np.ndarray) -> np.ndarray:
    r"""Directions ``w`` moved along great circles by a Gaussian tangent-plane offset.

    With the tangent frame ``(t, b)`` of ``w`` and offset ``(a, c) = sigma * normals``
    (radians), ``delta = sqrt(a^2 + c^2)`` and the actual direction is
    ``cos(delta) w + sin(delta)/delta (a t + c b)``: the exponential map, so the angle
    between ``w`` and the result is exactly ``delta``.

    Args:
        w: ``(N, 3)`` unit vectors.
        sigma_deg: per-axis standard deviation, degrees.
        normals: ``(N, 2)`` standard normal draws.
    """
    ab = np.deg2rad(sigma_deg) * normals
    delta = np.hypot(ab[:, 0], ab[:, 1])
    t, b = _batch.call(brdffit.tangent_frame, w, pad_value=(0.0, 0.0, 1.0))
    sinc = np.sinc(delta / np.pi)  # sin(delta)/delta, 1 at delta = 0
    tangent = ab[:, :1] * t + ab[:, 1:] * b
    return np.cos(delta)[:, None] * w + sinc[:, None] * tangent


def shot(f: np.ndarray, cos_i: np.ndarray, exposure: float, rng: np.random.Generator) -> np.ndarray:
    """Poisson photon counting: ``Poisson(f cos_i exposure) / (cos_i exposure)``, per channel."""
    scale = cos_i[:, None] * exposure
    return rng.poisson(np.maximum(f, 0.0) * scale) / scale
