"""``summary.csv``: one row per table of a ``brdffit fit`` run, rewritten after each table.

Columns: ``table``, ``json``, ``status`` (``fitted``, ``resumed`` or ``failed``),
``converged``, ``warnings`` (the codes, space-separated), ``error`` (why a table failed,
or the solver's message when it did not converge), ``model``, ``metric``,
``n_samples``, ``iterations``, ``seconds`` (solve), ``compile_seconds``, ``rmse_mean``
and ``rmse_metric_mean`` (means over the channels), ``rmse_<c>`` and ``rmse_metric_<c>``
per channel index, then every parameter (``kd_0``, ``kd_1``, ..., ``m``) and its
standard error (``stderr_kd_0``, ...). A failed table fills only its first columns.
"""

from __future__ import annotations

import csv
import io

import numpy as np

from .._atomic import atomic_open

FIRST = (
    "table", "json", "status", "converged", "warnings", "error", "model", "metric",
    "n_samples", "iterations", "seconds", "compile_seconds", "rmse_mean", "rmse_metric_mean",
)  # fmt: skip


def _columns(name: str, value) -> list[tuple[str, int | None]]:
    size = int(np.size(value))
    return [(name, i) for i in range(size)] if np.ndim(value) > 0 else [(name, None)]


def _label(name: str, i: int | None) -> str:
    return name if i is None else f"{name}_{i}"


def _num(x) -> str:
    return f"{float(x):.12g}"


def row_of(table: str, json_path: str, status: str, result=None, error: str = "") -> dict:
    """The cells of one row, by column name."""
    row = {"table": table, "json": json_path, "status": status, "error": error}
    if result is None:
        return row
    if not result.converged and not error:
        row["error"] = result.message
    rmse = np.atleast_1d(result.rmse)
    row.update(
        converged=str(bool(result.converged)),
        warnings=" ".join(w.code for w in result.warnings),
        model=result.model_name,
        metric=result.metric,
        n_samples=str(result.n_samples),
        iterations=str(result.iterations),
        seconds=f"{result.seconds:.4f}",
        compile_seconds=f"{result.compile_seconds:.3f}",
        rmse_mean=_num(rmse.mean()),
    )
    for i, v in enumerate(rmse):
        row[f"rmse_{i}"] = _num(v)
    if result.rmse_metric is not None:
        rm = np.atleast_1d(result.rmse_metric)
        row["rmse_metric_mean"] = _num(rm.mean())
        for i, v in enumerate(rm):
            row[f"rmse_metric_{i}"] = _num(v)
    for src, prefix in ((result.params, ""), (result.stderr, "stderr_")):
        for name, value in src.items():
            flat = np.asarray(value, np.float64).reshape(-1)
            for n, i in _columns(name, value):
                row[prefix + _label(n, i)] = _num(flat[0 if i is None else i])
    return row


def format_rows(rows: list[dict]) -> str:
    """The CSV text: the fixed columns, then every other column in order of appearance."""
    header = list(FIRST)
    rmse, params, errs = [], [], []
    for r in rows:
        for k in r:
            if k in header or k in rmse or k in params or k in errs:
                continue
            group = rmse if k.startswith("rmse_") else errs if k.startswith("stderr_") else params
            group.append(k)
    header += rmse + params + errs
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=header, restval="", lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def write(path: str, rows: list[dict]) -> None:
    """Write the rows to ``path`` atomically (the old file stays until the new one is whole)."""
    text = format_rows(rows)
    with atomic_open(path, "w") as fh:
        fh.write(text)
