"""``FitResult``: what a fit returns, and its JSON form.

The JSON file is an interface other tools read::

    {"model": "cook-torrance",
     "params": {"kd": [...], "ks": [...], "m": x, "eta": x},
     "stderr": {"kd": [...], ...},
     "rmse": [...], "metric": "...", "converged": true, "message": "...",
     "iterations": n, "n_samples": N, "seconds": t, "brdffit_version": "...",
     "options": {"distribution": "beckmann", "fresnel": "dielectric", "coupled": false,
                 "max_theta": 80.0, "solver": "...", "covariance": "sandwich"}}

Per-channel parameters are lists, shared ones numbers; Phong and Blinn-Phong
have ``shininess`` in place of ``m`` and ``eta``, Lambert only ``kd``. ``rmse``
is per channel in sr^-1. ``options`` holds what is needed to rebuild the model
(``distribution``, ``fresnel``, ``coupled``) and the fit settings.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

import numpy as np

from .._atomic import atomic_open
from ._parameters import ModelSpec

_KEYS = (
    "model",
    "params",
    "stderr",
    "rmse",
    "metric",
    "converged",
    "message",
    "iterations",
    "n_samples",
    "seconds",
    "brdffit_version",
    "options",
)


def _to_json_value(x):
    x = np.asarray(x, np.float64)
    return float(x) if x.ndim == 0 else [float(v) for v in x]


@dataclass
class FitResult:
    """The outcome of :func:`brdffit.fit`.

    Attributes:
        model_name: ``"lambert"``, ``"phong"``, ``"blinn-phong"`` or ``"cook-torrance"``.
        params: physical parameter values, numpy arrays (``(C,)`` per channel, ``()`` shared).
        stderr: standard errors in physical units (the form named by ``covariance``;
            0 for fixed parameters).
        rmse: per-channel RMSE of ``f`` in sr^-1 over the fitted samples.
        rmse_metric: per-channel RMS of the metric residual (metric units, weights applied).
        metric, solver, covariance: the settings used.
        converged: the best start's optimistix result was ``successful``.
        message: the optimistix message (``"successful"`` on success).
        iterations: optimistix steps of the best start.
        n_samples: samples in the fit domain (``theta_i, theta_o <= max_theta``).
        seconds: wall time of the fit (including compilation on the first call).
        max_theta: the fit-domain limit in degrees.
        options: model options (``distribution``, ``fresnel``, ``coupled``).
        stderr_sandwich, stderr_classic: both forms (``None`` after ``from_json``).
        cost: final ``0.5 sum r^2`` in metric units.
        start_costs: final cost of each multistart.
    """

    model_name: str
    params: dict
    stderr: dict
    rmse: np.ndarray
    metric: str
    converged: bool
    message: str
    iterations: int
    n_samples: int
    seconds: float
    max_theta: float
    options: dict = field(default_factory=dict)
    solver: str = "levenberg-marquardt"
    covariance: str = "sandwich"
    rmse_metric: np.ndarray | None = None
    stderr_sandwich: dict | None = None
    stderr_classic: dict | None = None
    cost: float | None = None
    start_costs: np.ndarray | None = None
    channels: tuple = ("r", "g", "b")
    brdffit_version: str = ""

    # -- the model ---------------------------------------------------------------
    @property
    def spec(self) -> ModelSpec:
        opts = {k: v for k, v in self.options.items() if k in ("distribution", "fresnel")}
        n = max([int(np.size(v)) for v in self.params.values()] + [1])
        eta_pc = np.size(self.params.get("eta", 0.0)) > 1
        return ModelSpec.make(
            self.model_name,
            opts,
            coupled=bool(self.options.get("coupled", False)),
            eta_per_channel=bool(eta_pc),
            n_channels=n,
        )

    @property
    def model(self):
        """The fitted model object (an ``equinox.Module``), ready for rendering."""
        return self.spec.build({k: np.asarray(v) for k, v in self.params.items()})

    # -- text ----------------------------------------------------------------------
    def summary(self) -> str:
        """A readable table: parameters ± stderr, RMSE, convergence and time."""
        lines = [f"model {self.model_name}  metric {self.metric}  solver {self.solver}"]
        if self.options.get("coupled"):
            lines[0] += "  (coupled: kd = (1 - ks) F0)"
        for name, value in self.params.items():
            v = np.atleast_1d(value)
            e = np.atleast_1d(self.stderr.get(name, np.zeros_like(v)))
            cells = "  ".join(f"{a:.6g} ± {b:.2g}" for a, b in zip(v, e, strict=False))
            lines.append(f"  {name:<10} {cells}")
        rmse = "  ".join(f"{x:.4g}" for x in np.atleast_1d(self.rmse))
        lines.append(f"  rmse       {rmse} sr^-1")
        status = "converged" if self.converged else f"NOT converged: {self.message}"
        lines.append(
            f"  {status}; {self.iterations} iterations, {self.n_samples} samples "
            f"(theta <= {self.max_theta:g} deg), {self.seconds:.2f} s"
        )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    # -- JSON ------------------------------------------------------------------------
    def to_dict(self) -> dict:
        options = dict(self.options)
        options.update(
            max_theta=float(self.max_theta), solver=self.solver, covariance=self.covariance
        )
        return {
            "model": self.model_name,
            "params": {k: _to_json_value(v) for k, v in self.params.items()},
            "stderr": {k: _to_json_value(v) for k, v in self.stderr.items()},
            "rmse": _to_json_value(np.atleast_1d(self.rmse)),
            "metric": self.metric,
            "converged": bool(self.converged),
            "message": self.message,
            "iterations": int(self.iterations),
            "n_samples": int(self.n_samples),
            "seconds": float(self.seconds),
            "brdffit_version": self.brdffit_version,
            "options": options,
        }

    def to_json(self, path) -> None:
        """Write the JSON schema above to ``path`` (atomically)."""
        text = json.dumps(self.to_dict(), indent=2) + "\n"
        with atomic_open(path, "w") as fh:
            fh.write(text)

    @classmethod
    def from_dict(cls, d: dict, source: str = "<dict>") -> FitResult:
        missing = [k for k in _KEYS if k not in d and k != "options"]
        if missing:
            raise ValueError(f"{source}: not a brdffit fit result, missing keys {missing}")
        options = dict(d.get("options", {}))
        max_theta = float(options.pop("max_theta", 90.0))
        solver = options.pop("solver", "levenberg-marquardt")
        covariance = options.pop("covariance", "sandwich")
        return cls(
            model_name=d["model"],
            params={k: np.asarray(v, np.float64) for k, v in d["params"].items()},
            stderr={k: np.asarray(v, np.float64) for k, v in d["stderr"].items()},
            rmse=np.asarray(d["rmse"], np.float64),
            metric=d["metric"],
            converged=bool(d["converged"]),
            message=str(d["message"]),
            iterations=int(d["iterations"]),
            n_samples=int(d["n_samples"]),
            seconds=float(d["seconds"]),
            max_theta=max_theta,
            options=options,
            solver=solver,
            covariance=covariance,
            brdffit_version=str(d["brdffit_version"]),
        )

    @classmethod
    def from_json(cls, path) -> FitResult:
        """Read a file written by :meth:`to_json`; ``.model`` rebuilds the model."""
        path = os.fspath(path)
        with open(path) as fh:
            try:
                d = json.load(fh)
            except json.JSONDecodeError as err:
                raise ValueError(f"{path}: line {err.lineno}: invalid JSON ({err.msg})") from None
        return cls.from_dict(d, source=path)
