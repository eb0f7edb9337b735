r"""``select``: the cheapest model that a scene cannot tell from the measurement.

For each candidate (:mod:`brdffit.select._candidates`) the table is fitted
(:func:`brdffit.fit`), cross-validated with folds by geometry
(:func:`brdffit.fit.cross_validate`), scored by AIC and BIC on its weighted residuals
(REFERENCE §10), timed (:func:`~brdffit.select._cost.ns_per_sample`, float32, compiled)
and rendered in the scene beside the reference image, their difference measured as
CIEDE2000 over the lit pixels (:func:`brdffit.fidelity`).

**The choice.** Among the candidates whose fit on every sample converged, those whose
95th-percentile ΔE00 is at or below ``threshold``; of them, the one with the smallest
measured cost (costs within 25 % of the cheapest are a tie, which goes to the fewest
fitted numbers, then the smaller p95: timings on a shared machine vary that much). If
none qualifies, the converged candidate with the smallest p95 is returned, and the
selection says so (``Selection.qualified`` is False). A fold fit that does not converge
is counted in ``folds_converged``: it makes the held-out figure doubtful, not the
candidate.

**The reference image.** The measured table itself where it can be rendered (a
:class:`brdffit.MerlTable`, given as ``samples`` or as ``reference``); otherwise the fit of
the richest candidate (the most fitted numbers; the later one on a tie), which then
qualifies trivially and bounds the choice.

**AIC and BIC.** With ``n`` residuals (samples times channels), ``RSS`` the sum of the
squared weighted metric residuals over the fit domain and ``k`` the fitted numbers
(an RGB ``kd`` counts 3):
``AIC = n ln(RSS/n) + 2k``, ``BIC = n ln(RSS/n) + k ln n``, ``AICc = AIC + 2k(k+1)/(n-k-1)``.
Dense samples are correlated, so ``n`` overstates the evidence: the held-out error is
the safer guide.
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .._merl_table import MerlTable, above_horizon, cell_centre_dirs, cell_solid_angle
from .._quality import quality_subsample
from .._samples import SampleMeta, Samples
from ..fit import DEFAULT_METRIC, cross_validate
from ..render import Scene, SceneSpec, default_scene, fidelity
from ._candidates import parse_candidates
from ._cost import ns_per_sample
from ._selection import CandidateResult, Selection, choose
from ._terms import model_terms

__all__ = ["select", "table_samples", "scene_spec", "DEFAULT_SAMPLES", "DEFAULT_SIZE"]

#: Samples fitted per candidate when the table is larger (a random draw in the fit domain).
DEFAULT_SAMPLES = 20_000
#: Image side of the scene comparison unless the scene file gives one.
DEFAULT_SIZE = 128


def table_samples(table: MerlTable, n: int | None, seed: int = 0) -> Samples:
    """Samples of a MERL table's valid cells above the horizon (``n`` at random, or all),
    at the cell centres, with the solid-angle weights ``sqrt(Omega / mean Omega)`` that
    :func:`brdffit.load` gives a ``.binary`` file."""
    flat = np.asarray(table.table, np.float64).reshape(3, -1)
    idx = np.arange(flat.shape[1])
    keep = idx[np.all(flat >= 0, axis=0) & above_horizon(idx)]
    if n is not None and n < keep.size:
        keep = np.sort(np.random.default_rng(seed).choice(keep, size=int(n), replace=False))
    wi, wo = cell_centre_dirs(keep)
    omega = cell_solid_angle(keep)
    return Samples(
        wi,
        wo,
        flat[:, keep].T,
        np.sqrt(omega / omega.mean()),
        channels=("r", "g", "b"),
        meta=SampleMeta(source="MerlTable", format="merl"),
    )


def scene_spec(scene, size: int | None = None) -> SceneSpec:
    """A :class:`brdffit.render.SceneSpec` of ``None`` (the renderer's default sphere
    scene), a :class:`brdffit.Scene` or a SceneSpec (``brdffit.read_scene``)."""
    if scene is None:
        spec = SceneSpec(default_scene(), description={"source": "<default>", "lights": 1})
    elif isinstance(scene, Scene):
        desc = {"source": "<Scene>", "lights": len(scene.lights)}
        spec = SceneSpec(scene, source="<Scene>", description=desc)
    elif isinstance(scene, SceneSpec):
        spec = scene
    else:
        raise ValueError(
            "`select(scene=...)` must be None, a brdffit.Scene or a SceneSpec "
            f"(brdffit.read_scene(path)), got {type(scene).__name__}."
        )
    if size is not None:
        import dataclasses

        spec = dataclasses.replace(spec, size=int(size))
    elif scene is None or isinstance(scene, Scene):
        import dataclasses

        spec = dataclasses.replace(spec, size=DEFAULT_SIZE)
    return spec


def _n_fitted(result) -> int:
    """Fitted numbers of a fit: the sizes of its free parameters."""
    return int(sum(np.size(result.params[n]) for n in result.free))


def information(rss: float, n: int, k: int) -> dict:
    """AIC, BIC and AICc of a least-squares fit (REFERENCE §10)."""
    base = n * math.log(max(rss, 1e-300) / n)
    aicc = base + 2 * k + (2 * k * (k + 1) / (n - k - 1) if n - k - 1 > 0 else math.inf)
    return {"aic": base + 2 * k, "bic": base + k * math.log(n), "aicc": aicc}


def _reference_exposure(reference, spec: SceneSpec, dtype) -> float | None:
    """The ``target_y`` that makes :func:`brdffit.fidelity` apply the scene's fixed
    exposure (``None``: its own auto exposure).

    fidelity sets ``k = target_y / P`` with ``P`` the reference's 99th-percentile
    luminance; a first comparison of the reference with itself gives
    ``k0 = 0.8 / P``, so ``target_y = exposure * 0.8 / k0`` gives ``k = exposure``.
    """
    if spec.exposure is None:
        return None
    k0 = _scene_error(reference, reference, spec, None, dtype).exposure
    return spec.exposure * 0.8 / k0


def _scene_error(reference, model, spec: SceneSpec, target_y, dtype):
    kw = {} if target_y is None else {"target_y": target_y}
    if spec.mesh is not None:
        from ._mesh_fidelity import mesh_fidelity

        return mesh_fidelity(reference, model, spec, target_y=target_y, dtype=dtype)
    return fidelity(reference, model, spec.scene, size=spec.size, clip=spec.clip, dtype=dtype, **kw)


def select(
    samples,
    candidates=None,
    *,
    scene=None,
    threshold: float = 1.0,
    folds: int = 5,
    dtype=None,
    reference=None,
    n_samples: int | None = DEFAULT_SAMPLES,
    size: int | None = None,
    metric: str = DEFAULT_METRIC,
    max_theta: float = 80.0,
    seed: int = 0,
    render_dtype=np.float32,
    progress=None,
) -> Selection:
    r"""Choose the cheapest candidate model that the scene cannot tell from the reference.

    Args:
        samples: the measured table: :class:`brdffit.Samples`, or a
            :class:`brdffit.MerlTable` (then also the reference image's BRDF).
        candidates: model names or ``(name, options)`` pairs (options: the model's, plus
            ``per_channel`` and the other :data:`~brdffit.select._candidates.FIT_OPTIONS`);
            ``None`` is the default ladder
            (:data:`~brdffit.select._candidates.DEFAULT_CANDIDATES`).
        scene: ``None`` (the renderer's default sphere scene), a :class:`brdffit.Scene`,
            or a :class:`brdffit.render.SceneSpec` from :func:`brdffit.read_scene`.
        threshold: the largest 95th-percentile ΔE00 a chosen model may show (1.0, about
            one just-noticeable difference).
        folds: K of the cross-validation (folds by geometry, >= 2).
        dtype: the fits' dtype (default: the samples').
        reference: a BRDF to render as the reference image (e.g. the MerlTable of the
            file the samples came from); default: ``samples`` if it is a MerlTable, else
            the richest candidate's fit.
        n_samples: fit at most this many samples (a seeded random draw in the fit
            domain; ``None``: all).
        size: image side (default: the scene file's, else :data:`DEFAULT_SIZE`).
        metric, max_theta: as for :func:`brdffit.fit`, the same for every candidate.
        seed: the seed of the draw and of the folds.
        render_dtype: the renders' float type.
        progress: ``callable(str)`` told of each step (the CLI prints them), or None; it is
            called from the threads that fit and render the candidates side by side.

    Returns:
        :class:`Selection`.

    Raises:
        ValueError: an empty candidate list, an unknown model name, a bad scene, a bad
            threshold, or a table that no candidate can be fitted to.
    """
    cands = parse_candidates(candidates)
    if not (isinstance(threshold, int | float) and math.isfinite(threshold) and threshold > 0):
        raise ValueError(f"`select(threshold=...)` must be a number > 0, got {threshold!r}.")
    spec = scene_spec(scene, size)
    if isinstance(samples, MerlTable):
        reference = samples if reference is None else reference
        table = table_samples(samples, n_samples, seed)
    elif isinstance(samples, Samples):
        table = quality_subsample(samples, n_samples, max_theta, seed)
    else:
        raise ValueError(
            "`select(samples)` must be brdffit.Samples or a MerlTable, "
            f"got {type(samples).__name__}."
        )
    say = progress or (lambda msg: None)

    def fit_candidate(c):
        say(f"fitting {c.label}")
        t0 = time.perf_counter()
        cv = cross_validate(
            table,
            c.name,
            folds=folds,
            seed=seed,
            metric=metric,
            max_theta=max_theta,
            dtype=dtype,
            model_options=c.model_options or None,
            **dict(c.fit_options),
        )
        return cv, time.perf_counter() - t0

    # the candidates' fits side by side, one per core (their compilations are most of the
    # time); the eval costs after them, one at a time, so that no timing shares the cores
    with ThreadPoolExecutor(max_workers=min(len(cands), os.cpu_count() or 1)) as pool:
        fitted = list(pool.map(fit_candidate, cands))
    rows = []
    for c, (cv, seconds) in zip(cands, fitted, strict=True):
        res = cv.fit
        n = int(res.n_samples) * len(res.channels)
        rss = float(np.sum(np.asarray(res.rmse_metric, np.float64) ** 2) * res.n_samples)
        k = _n_fitted(res)
        rows.append(
            CandidateResult(
                candidate=c,
                fit=res,
                cross_validation=cv,
                converged=bool(res.converged),
                folds_converged=int(sum(f.converged for f in cv.fold_fits)),
                k=k,
                n=n,
                rss=rss,
                **information(rss, n, k),
                ns_per_sample=ns_per_sample(res.model),
                terms=model_terms(res.model),
                seconds=seconds,
            )
        )

    # the reference image: the table, else the richest candidate's fit
    richest = max(range(len(rows)), key=lambda i: (rows[i].converged, rows[i].k, i))
    if reference is not None:
        ref_model, ref_desc = reference, f"measured ({type(reference).__name__})"
    else:
        ref_model, ref_desc = rows[richest].fit.model, f"fit of {rows[richest].candidate.label}"
    target_y = _reference_exposure(ref_model, spec, render_dtype)

    def render(row):
        say(f"rendering {row.candidate.label}")
        return _scene_error(ref_model, row.fit.model, spec, target_y, render_dtype)

    with ThreadPoolExecutor(max_workers=min(len(rows), os.cpu_count() or 1)) as pool:
        fids = list(pool.map(render, rows))
    for row, fid in zip(rows, fids, strict=True):
        row.fidelity = fid
        row.delta_e_mean = fid.delta_e_mean
        row.delta_e_p95 = fid.delta_e_p95

    chosen, ok, message, dropped = choose(rows, float(threshold))
    return Selection(
        candidates=rows,
        chosen_index=chosen,
        threshold=float(threshold),
        qualified=bool(ok),
        message=message,
        dropped=dropped,
        reference=ref_desc,
        richest=rows[richest].candidate.label,
        scene=spec,
        metric=metric,
        folds=int(folds),
        n_samples=len(table),
    )
