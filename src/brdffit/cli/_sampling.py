"""The subsample ``brdffit fit`` fits of a large table: ``n`` random samples in the fit domain.

A full MERL table holds about 1.1 million valid cells, and the solve's time and memory
grow with the sample count, while the parameters stop moving (beyond their standard
errors) long before: ``benchmarks/fit_samples.py`` measures where, and
:data:`DEFAULT_SAMPLES` is chosen from it (``benchmarks/results/fit_samples.md``).

The cells are drawn among those inside the fit domain (``theta_i, theta_o <=
max_theta``), so every drawn cell is fitted and every table of a run gives the solve
the same shape: one compiled program serves them all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Cells fitted per MERL table (and direction pairs per RGL table) unless --samples or
#: --all-samples says otherwise: the smallest count of benchmarks/results/fit_samples.md
#: at and above which, on every development table and seed, the all-cells fit lies
#: within 3 standard errors in every parameter and 0.1 in mean ΔE00.
DEFAULT_SAMPLES = 100_000


@dataclass(frozen=True)
class Drawn:
    """What :func:`subsample` kept: ``fitted`` of the ``in_domain`` of ``total`` samples."""

    total: int
    in_domain: int
    fitted: int


def in_domain(samples, max_theta: float) -> np.ndarray:
    """Boolean mask of the samples that ``brdffit.fit(..., max_theta=...)`` fits.

    The same test as the fitter's (a cosine bound with 1e-9° of slack, so that an
    exact grid line stays in), so that the fitter keeps every drawn sample and the
    solve's shape is the drawn count.
    """
    cos_max = max(math.cos(math.radians(max_theta + 1e-9)), 0.0)
    lowest = np.minimum(np.asarray(samples.wi)[:, 2], np.asarray(samples.wo)[:, 2])
    keep = lowest >= cos_max
    return keep & (lowest > 0) if cos_max == 0.0 else keep


def subsample(samples, n: int | None, seed: int, max_theta: float):
    """``(samples, Drawn)``: ``n`` random samples of the fit domain (all when ``n`` is None).

    The draw is ``numpy.random.default_rng(seed).choice`` without replacement, in the
    samples' order. Weights (a MERL table's solid-angle weights ``sqrt(Omega / mean
    Omega)``) are rescaled to mean square 1 over the drawn samples, as
    ``brdffit.load(path, n=...)`` normalises its own draw.
    """
    inside = np.flatnonzero(in_domain(samples, max_theta))
    total = len(samples)
    if n is None or n >= inside.size:
        index = inside
    else:
        rng = np.random.default_rng(seed)
        index = np.sort(rng.choice(inside, size=int(n), replace=False))
    if index.size == total:
        out = samples
    else:
        out = samples.select(index)
    if out.weight is not None and index.size:
        w = np.asarray(out.weight, np.float64)
        rms = float(np.sqrt(np.mean(w * w)))
        if rms > 0:
            out = type(out)(
                out.wi, out.wo, out.values, w / rms, channels=out.channels, meta=out.meta
            )
    return out, Drawn(total=total, in_domain=int(inside.size), fitted=int(index.size))
