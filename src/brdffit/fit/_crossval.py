r"""``cross_validate``: K-fold held-out error of a model, with folds by measurement geometry.

A fit's training error always flatters the richer model. The held-out error does not:
fit on K-1 folds, score the metric's residual on the fold left out, and pool (REFERENCE
§10; Hastie, Tibshirani & Friedman 2009, §7.10).

**Folds by geometry.** Dense BRDF samples are correlated: a cell and its neighbour
measure nearly the same thing, so random folds let the neighbours of every held-out
sample into the training set and the held-out error barely exceeds the training error.
The samples are therefore grouped by incident direction, and whole groups go to one
fold:

- a table whose incident directions repeat (a gonioreflectometer: each light position
  with many viewer positions) is grouped by its distinct ``wi`` (leave-lights-out);
- otherwise (a MERL table's cell centres, random rigs) by bands of ``theta_i``
  :data:`BAND_DEG` degrees wide (leave-one-``theta_i``-band-out).

Groups are dealt to folds in a seeded random order, each to the fold with the fewest
samples so far, so folds hold about the same number of samples.

**One compiled program.** Each fold is fitted on the whole table with the held-out
samples' weights set to 0 (:func:`brdffit.fit_many`), so the full fit and every fold
share one shape and one compilation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import jax
import numpy as np

from .._samples import Samples
from ._fit import DEFAULT_METRIC
from ._many import fit_many
from ._metrics import residual
from ._result import FitResult

__all__ = ["BAND_DEG", "CrossValidation", "cross_validate", "geometry_groups", "assign_folds"]

#: Width of the ``theta_i`` bands that group samples whose incident directions do not repeat.
BAND_DEG = 5.0


def geometry_groups(samples: Samples) -> tuple[np.ndarray, str]:
    """``(group (N,) int, how)``: the geometry group of each sample (module docstring).

    ``how`` is ``"wi"`` (distinct incident directions, rounded to 1e-6) or
    ``"theta_i bands"``.
    """
    wi = np.asarray(samples.wi, np.float64)
    n = len(wi)
    _, group = np.unique(np.round(wi, 6), axis=0, return_inverse=True)
    group = np.asarray(group).reshape(-1)
    if group.max(initial=-1) + 1 <= n // 2:  # the light positions repeat: a rig
        return group, "wi"
    theta_i = np.degrees(np.arccos(np.clip(wi[:, 2], -1.0, 1.0)))
    band = np.floor(theta_i / BAND_DEG).astype(np.int64)
    _, group = np.unique(band, return_inverse=True)
    return np.asarray(group).reshape(-1), "theta_i bands"


def assign_folds(group: np.ndarray, folds: int, seed: int = 0) -> np.ndarray:
    """Fold ``(N,)`` of each sample: whole groups dealt, largest first in a seeded random
    order among equals, each to the fold with the fewest samples so far."""
    group = np.asarray(group)
    ids, counts = np.unique(group, return_counts=True)
    if ids.size < folds:
        raise ValueError(
            f"`cross_validate(folds={folds})`: the samples form only {ids.size} geometry "
            "group(s); use fewer folds."
        )
    rng = np.random.default_rng(seed)
    order = rng.permutation(ids.size)
    order = order[np.argsort(-counts[order], kind="stable")]
    load = np.zeros(folds, np.int64)
    fold_of = np.empty(ids.size, np.int64)
    for k in order:
        f = int(np.argmin(load))
        fold_of[k] = f
        load[f] += counts[k]
    return fold_of[np.searchsorted(ids, group)]


@dataclass(eq=False)
class CrossValidation:
    """The K-fold result of :func:`cross_validate` (RMS of the metric's residual).

    Attributes:
        fit: the fit on every sample.
        fold_fits: the fit of each fold (held-out samples at weight 0).
        rmse_train: per fold and channel ``(K, C)``, RMS residual on the fold's training
            samples (fit domain, weights applied).
        rmse_heldout: ``(K, C)``, the same on its held-out samples.
        pooled_heldout: ``(C,)``, the RMS over every held-out residual of every fold.
        fold: ``(N,)`` fold of each sample; ``groups``: how samples were grouped.
        metric: the metric of the residuals.
    """

    fit: FitResult
    fold_fits: list
    rmse_train: np.ndarray
    rmse_heldout: np.ndarray
    pooled_heldout: np.ndarray
    fold: np.ndarray
    groups: str
    metric: str
    n_heldout: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def converged(self) -> bool:
        """The full fit and every fold converged."""
        return bool(self.fit.converged and all(f.converged for f in self.fold_fits))


def _domain_mask(samples: Samples, max_theta: float) -> np.ndarray:
    """The samples :func:`brdffit.fit` fits (the same cosine bound as the fitter's)."""
    cos_max = max(math.cos(math.radians(max_theta + 1e-9)), 0.0)
    lowest = np.minimum(np.asarray(samples.wi)[:, 2], np.asarray(samples.wo)[:, 2])
    keep = lowest >= cos_max
    return keep & (lowest > 0) if cos_max == 0.0 else keep


def squared_residuals(model, samples: Samples, metric: str) -> np.ndarray:
    """``(N, C)`` squared metric residuals of ``model`` on ``samples`` (weights applied),
    float64."""
    wi = np.asarray(samples.wi, np.float64)
    wo = np.asarray(samples.wo, np.float64)
    f = np.asarray(model(wi, wo), np.float64)
    ref = np.asarray(samples.values, np.float64)
    w = None if samples.weight is None else np.asarray(samples.weight, np.float64)
    r = np.asarray(_residual(metric, f, ref, wi[:, 2], w), np.float64)
    return r * r


#: one compiled program per metric and shape (eagerly, each op compiled for each shape)
_residual = jax.jit(residual, static_argnums=0)


def _rms(sq: np.ndarray, mask: np.ndarray) -> np.ndarray:
    n = int(mask.sum())
    return np.sqrt(sq[mask].sum(axis=0) / max(n, 1))


def cross_validate(
    samples: Samples,
    model="cook-torrance",
    *,
    folds: int = 5,
    seed: int = 0,
    groups=None,
    metric: str = DEFAULT_METRIC,
    max_theta: float = 80.0,
    progress: bool = False,
    **fit_kwargs,
) -> CrossValidation:
    """K-fold cross-validation of ``fit(samples, model, ...)`` with folds by geometry.

    Args:
        samples: the table (:class:`brdffit.Samples`).
        model, metric, max_theta, **fit_kwargs: as for :func:`brdffit.fit`.
        folds: K >= 2.
        seed: the seed of the deal of groups to folds.
        groups: ``(N,)`` group labels to use instead of :func:`geometry_groups`.
        progress: show :func:`brdffit.fit_many`'s progress bar.

    Returns:
        :class:`CrossValidation`. Residuals are the fit metric's, in its units, over the
        fit domain (``theta_i, theta_o <= max_theta``) with the samples' weights; a
        sample's held-out residual comes from the fit of the fold that left it out.
    """
    if not isinstance(samples, Samples):
        raise ValueError(
            f"`cross_validate(samples)` must be a brdffit.Samples, got {type(samples).__name__}."
        )
    if isinstance(folds, bool) or not isinstance(folds, int | np.integer) or folds < 2:
        raise ValueError(f"`cross_validate(folds=...)` must be an integer >= 2, got {folds!r}.")
    folds = int(folds)
    if groups is None:
        group, how = geometry_groups(samples)
    else:
        group, how = np.asarray(groups).reshape(-1), "given"
        if group.shape[0] != len(samples):
            raise ValueError(
                f"`cross_validate(groups=...)` has {group.shape[0]} labels for "
                f"{len(samples)} samples."
            )
    fold = assign_folds(group, folds, seed)
    base_w = np.ones(len(samples)) if samples.weight is None else np.asarray(samples.weight)
    tables = [samples]
    for k in range(folds):
        w = np.where(fold == k, 0.0, base_w).astype(np.asarray(samples.values).dtype)
        tables.append(
            Samples(
                samples.wi, samples.wo, samples.values, w, channels=samples.channels,
                meta=samples.meta,
            )
        )
    kw = dict(metric=metric, max_theta=max_theta, **fit_kwargs)
    results = fit_many(tables, model, progress=progress, **kw)
    full, fold_fits = results[0], results[1:]

    inside = _domain_mask(samples, max_theta) & (base_w > 0)
    n_ch = np.asarray(samples.values).shape[1]
    train = np.zeros((folds, n_ch))
    held = np.zeros((folds, n_ch))
    pooled = np.zeros(n_ch)
    n_held = np.zeros(folds, np.int64)
    for k, res in enumerate(fold_fits):
        sq = squared_residuals(res.model, samples, metric)
        out = inside & (fold == k)
        train[k] = _rms(sq, inside & (fold != k))
        held[k] = _rms(sq, out)
        pooled += sq[out].sum(axis=0)
        n_held[k] = int(out.sum())
    pooled = np.sqrt(pooled / max(int(n_held.sum()), 1))
    return CrossValidation(
        fit=full,
        fold_fits=list(fold_fits),
        rmse_train=train,
        rmse_heldout=held,
        pooled_heldout=pooled,
        fold=fold,
        groups=how,
        metric=metric,
        n_heldout=n_held,
    )
