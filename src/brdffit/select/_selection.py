"""The result of :func:`brdffit.select`: every candidate's figures, the choice, its JSON."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from .._atomic import atomic_open
from ._candidates import Candidate
from ._terms import dropped_terms, union_terms

__all__ = ["CandidateResult", "Selection", "choose"]


def _num(x) -> float | None:
    """A JSON number (``None`` for NaN or infinity, which JSON cannot hold)."""
    x = float(x)
    return x if math.isfinite(x) else None


def _vec(x) -> float | list:
    a = np.asarray(x, np.float64)
    return _num(a) if a.ndim == 0 else [_num(v) for v in a.ravel()]


@dataclass(eq=False)
class CandidateResult:
    """One candidate's fit and figures (see :func:`brdffit.select`).

    Attributes:
        candidate: the :class:`~brdffit.select._candidates.Candidate`.
        fit: the :class:`brdffit.FitResult` on every sample.
        cross_validation: the :class:`brdffit.fit.CrossValidation`.
        converged: the fit on every sample converged.
        folds_converged: how many of the cross-validation's fold fits converged.
        k, n, rss: fitted numbers, residual count, weighted residual sum of squares.
        aic, bic, aicc: information criteria (REFERENCE §10).
        ns_per_sample: measured float32 evaluation cost.
        terms: :func:`~brdffit.select._terms.model_terms` of the fitted model.
        delta_e_mean, delta_e_p95: scene ΔE00 over the lit pixels against the reference.
        fidelity: the :class:`brdffit.Fidelity` (images and ΔE00 map).
        qualifies: converged and ``delta_e_p95 <= threshold``.
        seconds: wall time of the candidate's fits (compilation included), which run
            side by side with another candidate's on a machine with two or more cores.
    """

    candidate: Candidate
    fit: object
    cross_validation: object
    converged: bool
    k: int
    n: int
    rss: float
    aic: float
    bic: float
    aicc: float
    ns_per_sample: float
    terms: dict
    folds_converged: int = 0
    seconds: float = 0.0
    delta_e_mean: float = math.nan
    delta_e_p95: float = math.nan
    fidelity: object = None
    qualifies: bool = False

    @property
    def label(self) -> str:
        return self.candidate.label

    @property
    def rmse_train(self) -> np.ndarray:
        """Per channel, the full fit's RMS metric residual."""
        return np.asarray(self.fit.rmse_metric, np.float64)

    @property
    def rmse_heldout(self) -> np.ndarray:
        """Per channel, the RMS metric residual pooled over the held-out folds."""
        return np.asarray(self.cross_validation.pooled_heldout, np.float64)

    def to_dict(self) -> dict:
        f = self.fit
        return {
            "model": self.candidate.name,
            "label": self.label,
            "options": self.candidate.options(),
            "converged": bool(self.converged),
            "folds_converged": int(self.folds_converged),
            "params": {k: _vec(v) for k, v in f.params.items()},
            "stderr": {k: _vec(v) for k, v in f.stderr.items()},
            "fixed": list(f.fixed),
            "rmse_train": _vec(np.atleast_1d(self.rmse_train)),
            "rmse_heldout": _vec(np.atleast_1d(self.rmse_heldout)),
            "rmse_heldout_folds": [_vec(r) for r in self.cross_validation.rmse_heldout],
            "rmse_train_folds": [_vec(r) for r in self.cross_validation.rmse_train],
            "rmse_f": _vec(np.atleast_1d(f.rmse)),
            "k": int(self.k),
            "n": int(self.n),
            "rss": _num(self.rss),
            "aic": _num(self.aic),
            "bic": _num(self.bic),
            "aicc": _num(self.aicc),
            "ns_per_sample": _num(self.ns_per_sample),
            "delta_e_mean": _num(self.delta_e_mean),
            "delta_e_p95": _num(self.delta_e_p95),
            "qualifies": bool(self.qualifies),
            "terms": dict(self.terms),
            "seconds": _num(self.seconds),
        }


#: Measured costs within this fraction of the cheapest qualifying one count as a tie (a
#: shared machine's timings of one model vary by 10-30 % between runs); a tie goes to the
#: fewest fitted numbers, then the smaller ΔE00 p95.
COST_TIE = 0.25


def choose(rows: list, threshold: float):
    """``(chosen index or None, qualified, message, dropped terms)`` among ``rows``.

    Sets each row's ``qualifies`` (converged and ``delta_e_p95 <= threshold``); the choice
    is the cheapest qualifying row by measured cost (ties within :data:`COST_TIE`: fewest
    fitted numbers, then smallest p95), else the converged row with the smallest p95 (not
    qualified), else none.
    """
    for r in rows:
        r.qualifies = bool(r.converged and r.delta_e_p95 <= threshold)
    ok = [i for i, r in enumerate(rows) if r.qualifies]
    converged = [i for i, r in enumerate(rows) if r.converged]
    if ok:
        cheapest = min(rows[i].ns_per_sample for i in ok)
        near = [i for i in ok if rows[i].ns_per_sample <= cheapest * (1 + COST_TIE)]
        chosen = min(near, key=lambda i: (rows[i].k, rows[i].delta_e_p95, rows[i].ns_per_sample))
        message = (
            f"{rows[chosen].label} is the cheapest candidate with scene ΔE00 p95 "
            f"{rows[chosen].delta_e_p95:.3g} <= {threshold:g}"
        )
    elif converged:
        chosen = min(converged, key=lambda i: (rows[i].delta_e_p95, i))
        message = (
            f"no candidate reaches ΔE00 p95 <= {threshold:g}; the best is "
            f"{rows[chosen].label} at {rows[chosen].delta_e_p95:.3g}"
        )
    else:
        chosen, message = None, "no candidate converged; none can be chosen"
    dropped = []
    if chosen is not None:
        dropped = dropped_terms(rows[chosen].terms, union_terms([r.terms for r in rows]))
    return chosen, bool(ok), message, dropped


@dataclass(eq=False)
class Selection:
    """What :func:`brdffit.select` found.

    Attributes:
        candidates: a :class:`CandidateResult` per candidate, in the given order.
        chosen_index: the chosen candidate's index (``None`` if none converged).
        threshold: the ΔE00 p95 limit.
        qualified: some candidate met the threshold (else the choice is the best, not a
            qualifying one).
        message: the choice in one sentence.
        dropped: the terms the chosen model leaves out of the richest candidates'.
        reference: what the reference image shows.
        richest: the label of the candidate with the most fitted numbers.
        scene: the :class:`brdffit.render.SceneSpec` compared in.
        metric, folds, n_samples: the fits' metric, the cross-validation's K, the samples.
    """

    candidates: list
    chosen_index: int | None
    threshold: float
    qualified: bool
    message: str
    dropped: list
    reference: str
    richest: str
    scene: object
    metric: str
    folds: int
    n_samples: int
    notes: dict = field(default_factory=dict)

    @property
    def chosen(self) -> CandidateResult | None:
        """The chosen :class:`CandidateResult` (``None`` if none converged)."""
        return None if self.chosen_index is None else self.candidates[self.chosen_index]

    @property
    def model(self):
        """The chosen fitted model (``None`` if none converged)."""
        return None if self.chosen is None else self.chosen.fit.model

    def with_threshold(self, threshold: float) -> Selection:
        """The same candidates and figures, chosen again at another ``threshold`` (no fit
        and no render is repeated)."""
        import copy
        import dataclasses

        if not (isinstance(threshold, int | float) and math.isfinite(threshold) and threshold > 0):
            raise ValueError(f"`with_threshold(threshold)` must be > 0, got {threshold!r}.")
        rows = [copy.copy(r) for r in self.candidates]
        chosen, ok, message, dropped = choose(rows, float(threshold))
        return dataclasses.replace(self, candidates=rows, chosen_index=chosen,
                                   threshold=float(threshold), qualified=ok, message=message,
                                   dropped=dropped)  # fmt: skip

    def __getitem__(self, label: str) -> CandidateResult:
        for c in self.candidates:
            if c.label == label:
                return c
        raise KeyError(f"no candidate {label!r}; candidates: {[c.label for c in self.candidates]}")

    def to_dict(self) -> dict:
        """The JSON schema: ``chosen``, ``threshold``, ``scene``, ``candidates`` (each with
        ``model``, ``converged``, ``params``, ``stderr``, ``rmse_train``, ``rmse_heldout``,
        ``aic``, ``bic``, ``ns_per_sample``, ``delta_e_mean``, ``delta_e_p95``, ...)."""
        from .._version import __version__

        return {
            "chosen": None if self.chosen is None else self.chosen.label,
            "chosen_model": None if self.chosen is None else self.chosen.candidate.name,
            "threshold": float(self.threshold),
            "qualified": bool(self.qualified),
            "message": self.message,
            "dropped": list(self.dropped),
            "reference": self.reference,
            "richest": self.richest,
            "scene": dict(self.scene.description),
            "metric": self.metric,
            "rmse_units": f"RMS of the '{self.metric}' residual, weights applied",
            "folds": int(self.folds),
            "n_samples": int(self.n_samples),
            "brdffit_version": __version__,
            "candidates": [c.to_dict() for c in self.candidates],
        }

    def to_json(self, path) -> None:
        """Write :meth:`to_dict` to ``path`` atomically."""
        text = json.dumps(self.to_dict(), indent=2, ensure_ascii=False) + "\n"
        with atomic_open(path, "w") as fh:
            fh.write(text)

    def table(self) -> str:
        """A text table, one row per candidate; ``*`` marks the choice."""
        head = (
            f"{'':1} {'model':<34} {'conv':>4} {'k':>3} {'rmse train':>10} {'held-out':>10} "
            f"{'AIC':>10} {'BIC':>10} {'ns/sample':>9} {'dE mean':>7} {'dE p95':>7}"
        )
        lines = [head, "-" * len(head)]
        for i, c in enumerate(self.candidates):
            mark = "*" if i == self.chosen_index else ""
            lines.append(
                f"{mark:1} {c.label:<34} {'yes' if c.converged else 'NO':>4} {c.k:>3} "
                f"{float(np.mean(c.rmse_train)):>10.4g} {float(np.mean(c.rmse_heldout)):>10.4g} "
                f"{c.aic:>10.5g} {c.bic:>10.5g} {c.ns_per_sample:>9.3g} "
                f"{c.delta_e_mean:>7.3g} {c.delta_e_p95:>7.3g}"
            )
        lines.append("")
        lines.append(f"choice: {self.message}")
        if self.dropped:
            lines.append("terms: " + "; ".join(self.dropped))
        lines.append(
            f"reference image: {self.reference}; scene: {self.scene.description.get('source')}; "
            f"rmse: {self.metric} residual; {self.folds}-fold held-out; {self.n_samples} samples"
        )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.table()

    def plot(self, path=None):
        """The Pareto-front figure (:func:`~brdffit.select._plot.pareto_figure`); written
        to the PNG ``path`` when given. Returns the matplotlib Figure."""
        from ._plot import pareto_figure, save_png

        fig = pareto_figure(self)
        if path is not None:
            save_png(fig, path)
        return fig

    def sheet(self, path=None):
        """The scene rendered with each candidate beside the reference, with ΔE00 maps
        (:func:`~brdffit.select._plot.sheet_figure`); written to ``path`` when given."""
        from ._plot import save_png, sheet_figure

        fig = sheet_figure(self)
        if path is not None:
            save_png(fig, path)
        return fig
