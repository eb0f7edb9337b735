"""`brdffit fit`: one table -> JSON, several -> --out-dir + summary CSV, exit codes."""

import csv
import json

import numpy as np
import pytest
from _fit_cases import measure, ngan

import brdffit
from brdffit.cli import main


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    d = tmp_path_factory.mktemp("tables")
    paths = []
    for name in ("blue-acrylic", "black-soft-plastic"):
        p = d / f"{name}.csv"
        brdffit.save(measure(ngan(name)), p)
        paths.append(str(p))
    return paths


def test_one_table_writes_json(tables, tmp_path, capsys):
    out = tmp_path / "fit.json"
    rc = main(["fit", tables[0], "--multistart", "1", "--out", str(out)])
    assert rc == 0
    d = json.loads(out.read_text())
    # CSV stores angles in degrees with finite digits; the fit sees slightly moved samples
    assert d["params"]["m"] == pytest.approx(0.0137, rel=1e-4)
    assert d["converged"] is True
    printed = capsys.readouterr().out
    assert "±" in printed and "rmse" in printed and "converged" in printed


def test_require_converged_sets_the_exit_status(tables, tmp_path, capsys):
    out = str(tmp_path / "f.json")
    args = ["fit", tables[0], "--multistart", "1", "--max-steps", "1", "--out", out]
    assert main(args) == 0  # reported, not an error
    assert main(args + ["--require-converged"]) == 3
    assert "did not converge" in capsys.readouterr().err


def test_several_tables_need_out_dir_and_write_summary(tables, tmp_path, capsys):
    assert main(["fit", *tables, "--out", str(tmp_path / "x.json")]) == 1
    assert "--out-dir" in capsys.readouterr().err
    out_dir = tmp_path / "fits"
    assert main(["fit", *tables, "--multistart", "1", "--out-dir", str(out_dir)]) == 0
    assert (out_dir / "blue-acrylic.json").exists()
    assert (out_dir / "black-soft-plastic.json").exists()
    with (out_dir / "summary.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["table"] for r in rows] == tables
    assert float(rows[1]["m"]) == pytest.approx(0.325, rel=1e-4)  # CSV rounding, as above
    assert np.isfinite(float(rows[0]["stderr_kd_0"]))


def test_fixed_value_from_the_command_line(tables, tmp_path):
    out = tmp_path / "f.json"
    args = ["fit", tables[0], "--multistart", "1", "--fresnel", "schlick", "--fixed", "eta=2.5"]
    assert main([*args, "-o", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["params"]["eta"] == 2.5 and d["stderr"]["eta"] == 0.0


@pytest.mark.parametrize(
    "extra, match",
    [(["--fixed", "alpha=1"], "alpha"), (["--metric", "l1"], "invalid choice")],
)
def test_bad_input_exits_nonzero(tables, extra, match, capsys):
    try:
        rc = main(["fit", tables[0], *extra])
    except SystemExit as err:  # argparse rejects unknown choices itself
        rc = err.code
    assert rc != 0
    assert match in capsys.readouterr().err


def test_missing_file_exits_1(tmp_path, capsys):
    assert main(["fit", str(tmp_path / "nope.csv")]) == 1
    assert "nope.csv" in capsys.readouterr().err
