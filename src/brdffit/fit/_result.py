"""``FitResult``: what a fit returns, and its JSON form.

The JSON file is an interface other tools read. The model part is the model's own
:meth:`~brdffit.AbstractBRDF.to_dict` (its registry name, its declared parameters and
its static options), so any registered model round-trips with no code here::

    {"model": "cook-torrance",
     "params": {"kd": [...], "ks": [...], "m": x, "eta": x},
     "options": {"distribution": "beckmann", "fresnel": "dielectric"},
     "stderr": {"kd": [...], ...},
     "rmse": [...], "rmse_metric": [...], "metric": "...",
     "converged": true, "message": "...", "iterations": n, "n_samples": N,
     "seconds": t, "compile_seconds": t, "brdffit_version": "...",
     "settings": {"max_theta": 80.0, "solver": "...", "covariance": "sandwich",
                  "fixed": [...], "channels": [...]},
     "warnings": [{"code": "...", "message": "..."}],
     "source": {...}}

Per-channel parameters are lists, shared ones numbers. ``rmse`` is per channel in
sr^-1 over the fitted samples; ``rmse_metric`` the RMS of the fitted metric's residual
(weights applied), in the metric's units.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

import numpy as np

from .._atomic import atomic_open
from .._registry import model_from_dict
from ._metrics import UNITS

_REQUIRED = ("model", "params", "stderr", "rmse", "metric", "converged", "message")


def _to_json_value(x):
    x = np.asarray(x, np.float64)
    return float(x) if x.ndim == 0 else [float(v) for v in x.ravel()]


@dataclass(frozen=True)
class FitWarning:
    """A check that a fit failed: a stable ``code`` and a readable ``message``."""

    code: str
    message: str

    def __str__(self) -> str:
        return f"{self.code}: {self.message}"


@dataclass
class FitResult:
    """The outcome of :func:`brdffit.fit`.

    Attributes:
        model: the fitted model object (an ``equinox.Module`` of float64 numpy arrays),
            ready for rendering, saving and evaluation.
        stderr: standard errors in physical units by parameter (the form named by
            ``covariance``; 0 for fixed parameters).
        rmse: per-channel RMSE of ``f`` in sr^-1 over the fitted samples.
        rmse_metric: per-channel RMS of the fitted metric's residual (weights applied).
        metric, solver, covariance: the settings used.
        converged: optimistix's result was ``successful``.
        message: optimistix's message (``"successful"`` on success).
        iterations: optimistix steps (exploration and final run of the best start).
        n_samples: samples in the fit domain (``theta_i, theta_o <= max_theta``).
        seconds: wall time of the solve, without compilation.
        compile_seconds: time spent tracing and compiling for this fit (0 when cached).
        max_theta: the fit-domain limit in degrees.
        fixed, free: the parameters held and fitted.
        stderr_sandwich, stderr_classic: both forms (``None`` after ``from_json``).
        correlation: correlation matrix of the free coordinates (sandwich form).
        cost: final ``0.5 sum r^2`` in metric units.
        start_costs: the cost of each start after exploration.
        warnings: the checks this fit failed (:class:`FitWarning`).
        source: free-form facts about the input that a caller records (JSON-ready
            values; the CLI stores the table's path, checksum and options here).
    """

    model: object
    stderr: dict
    rmse: np.ndarray
    metric: str
    converged: bool
    message: str
    iterations: int
    n_samples: int
    seconds: float
    max_theta: float
    compile_seconds: float = 0.0
    solver: str = "levenberg-marquardt"
    covariance: str = "sandwich"
    rmse_metric: np.ndarray | None = None
    fixed: tuple = ()
    free: tuple = ()
    stderr_sandwich: dict | None = None
    stderr_classic: dict | None = None
    correlation: np.ndarray | None = None
    cost: float | None = None
    start_costs: np.ndarray | None = None
    channels: tuple = ("r", "g", "b")
    brdffit_version: str = ""
    warnings: list = field(default_factory=list)
    source: dict = field(default_factory=dict)

    # -- the model's description ---------------------------------------------------------
    @property
    def model_name(self) -> str:
        return self.model.name

    @property
    def params(self) -> dict:
        """The fitted parameter values by name (float64 numpy arrays)."""
        return self.model.values()

    @property
    def options(self) -> dict:
        """The model's static options."""
        return self.model.options()

    # -- text ----------------------------------------------------------------------------
    def summary(self) -> str:
        """A readable table: parameters ± stderr, RMSE, warnings, convergence and time."""
        opts = "  ".join(f"{k}={v}" for k, v in self.options.items())
        lines = [f"model {self.model_name}  {opts}".rstrip()]
        for name, value in self.params.items():
            v = np.atleast_1d(value)
            e = np.atleast_1d(self.stderr.get(name, np.zeros_like(v)))
            cells = "  ".join(f"{a:.6g} ± {b:.2g}" for a, b in zip(v, e, strict=False))
            held = "  (fixed)" if name in self.fixed else ""
            lines.append(f"  {name:<10} {cells}{held}")
        rmse = "  ".join(f"{x:.4g}" for x in np.atleast_1d(self.rmse))
        lines.append(f"  rmse (f, sr^-1)               {rmse}")
        if self.rmse_metric is not None:
            rm = "  ".join(f"{x:.4g}" for x in np.atleast_1d(self.rmse_metric))
            unit = UNITS.get(self.metric, "")
            lines.append(f"  rmse ({self.metric}, {unit})".ljust(32) + rm)
        status = "converged" if self.converged else f"NOT converged: {self.message}"
        lines.append(
            f"  {status}; {self.iterations} iterations, {self.n_samples} samples "
            f"(theta <= {self.max_theta:g} deg); solve {self.seconds:.3f} s, "
            f"compile {self.compile_seconds:.2f} s"
        )
        lines += [f"  warning {w}" for w in self.warnings]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    # -- JSON ----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        out = self.model.to_dict()
        out.update(
            stderr={k: _to_json_value(v) for k, v in self.stderr.items()},
            rmse=_to_json_value(np.atleast_1d(self.rmse)),
            rmse_metric=None
            if self.rmse_metric is None
            else _to_json_value(np.atleast_1d(self.rmse_metric)),
            metric=self.metric,
            converged=bool(self.converged),
            message=self.message,
            iterations=int(self.iterations),
            n_samples=int(self.n_samples),
            seconds=float(self.seconds),
            compile_seconds=float(self.compile_seconds),
            brdffit_version=self.brdffit_version,
            settings={
                "max_theta": float(self.max_theta),
                "solver": self.solver,
                "covariance": self.covariance,
                "fixed": list(self.fixed),
                "channels": [str(c) for c in self.channels],
            },
            warnings=[{"code": w.code, "message": w.message} for w in self.warnings],
            source=dict(self.source),
        )
        return out

    def to_json(self, path) -> None:
        """Write the JSON schema above to ``path`` (atomically)."""
        text = json.dumps(self.to_dict(), indent=2) + "\n"
        with atomic_open(path, "w") as fh:
            fh.write(text)

    def to_mitsuba(self) -> dict:
        """The fitted model as a Mitsuba 3 BSDF dict for ``mitsuba.load_dict``.

        :func:`brdffit.export.to_mitsuba`: exact where Mitsuba has the model's formula,
        otherwise the closest equivalent with an ``ExportWarning`` stating the measured
        difference; ``ValueError`` where Mitsuba has no equivalent.
        """
        from ..export import to_mitsuba  # the exporters sit above the fit layer

        return to_mitsuba(self.model)

    @classmethod
    def from_dict(cls, d: dict, source: str = "<dict>") -> FitResult:
        missing = [k for k in _REQUIRED if k not in d]
        if missing:
            raise ValueError(f"{source}: not a brdffit fit result, missing keys {missing}")
        try:
            model = model_from_dict(d)
        except (TypeError, ValueError) as err:
            raise ValueError(f"{source}: {err}") from None
        settings = dict(d.get("settings", {}))
        rmse_metric = d.get("rmse_metric")
        return cls(
            model=model,
            stderr={k: np.asarray(v, np.float64) for k, v in d["stderr"].items()},
            rmse=np.asarray(d["rmse"], np.float64),
            rmse_metric=None if rmse_metric is None else np.asarray(rmse_metric, np.float64),
            metric=d["metric"],
            converged=bool(d["converged"]),
            message=str(d["message"]),
            iterations=int(d.get("iterations", 0)),
            n_samples=int(d.get("n_samples", 0)),
            seconds=float(d.get("seconds", 0.0)),
            compile_seconds=float(d.get("compile_seconds", 0.0)),
            max_theta=float(settings.get("max_theta", 90.0)),
            solver=settings.get("solver", "levenberg-marquardt"),
            covariance=settings.get("covariance", "sandwich"),
            fixed=tuple(settings.get("fixed", ())),
            channels=tuple(settings.get("channels", ("r", "g", "b"))),
            brdffit_version=str(d.get("brdffit_version", "")),
            warnings=[FitWarning(w["code"], w["message"]) for w in d.get("warnings", [])],
            source=dict(d.get("source", {})),
        )

    @classmethod
    def from_json(cls, path) -> FitResult:
        """Read a file written by :meth:`to_json`; ``.model`` is the fitted model."""
        path = os.fspath(path)
        with open(path) as fh:
            try:
                d = json.load(fh)
            except json.JSONDecodeError as err:
                raise ValueError(f"{path}: line {err.lineno}: invalid JSON ({err.msg})") from None
        return cls.from_dict(d, source=path)
