"""`brdffit fit`: one table at a time, JSON and summary.csv after each, resume, Ctrl-C,
warnings and exit statuses, option checks before any fit, and the messages."""

import csv
import gc
import hashlib
import json
import logging
import os
import pathlib
import signal
import struct
import threading
import time
import weakref

import numpy as np
import pytest
from _fit_cases import measure, ngan

import brdffit
from brdffit.cli import build_parser, main
from brdffit.cli._sampling import DEFAULT_SAMPLES, in_domain, subsample

DATA = pathlib.Path(__file__).resolve().parent / "data"


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    """Each test in its own working folder (the default output goes there)."""
    monkeypatch.chdir(tmp_path)


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    d = tmp_path_factory.mktemp("tables")
    paths = []
    for name in ("blue-acrylic", "black-soft-plastic", "gold-metallic-paint"):
        p = d / f"{name}.csv"
        brdffit.save(measure(ngan(name)), p)
        paths.append(str(p))
    return paths


@pytest.fixture(scope="module")
def merl_tables(tmp_path_factory):
    """Two MERL-format tables of known models (every cell evaluated by the writer)."""
    d = tmp_path_factory.mktemp("merl")
    paths = []
    for name in ("blue-acrylic", "black-soft-plastic"):
        p = d / f"{name}.binary"
        brdffit.save(ngan(name), p)
        paths.append(str(p))
    return paths


class Calls:
    """Wraps brdffit.fit / brdffit.load, counting calls (and optionally acting on them)."""

    def __init__(self, monkeypatch, name, before=None, after=None):
        self.real = self.__wrapped__ = getattr(brdffit, name)  # its signature shows through
        self.args = []
        self.before, self.after = before, after
        monkeypatch.setattr(brdffit, name, self)

    def __call__(self, *a, **k):
        self.args.append(a[0])
        if self.before:
            self.before(a[0])
        out = self.real(*a, **k)
        if self.after:
            out = self.after(out) or out
        return out


def _fit(*argv):
    """``main(["fit", ...])`` with a usage error's SystemExit turned into its status."""
    try:
        return main(["fit", *map(str, argv)])
    except SystemExit as err:
        return err.code


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


# -- one table ---------------------------------------------------------------------------
def test_one_table_writes_json_with_its_source(tables, tmp_path, capsys):
    out = tmp_path / "fit.json"
    assert _fit(tables[0], "--multistart", "1", "--out", out) == 0
    d = json.loads(out.read_text())
    # CSV stores angles in degrees with finite digits; the fit sees slightly moved samples
    assert d["params"]["m"] == pytest.approx(0.0137, rel=1e-4)
    assert d["converged"] is True
    src = d["source"]
    assert src["path"] == tables[0]
    assert src["sha256"] == hashlib.sha256(pathlib.Path(tables[0]).read_bytes()).hexdigest()
    assert src["options"]["model"] == "cook-torrance" and src["options"]["multistart"] == 1
    assert src["options"]["metric"] == d["metric"]  # the default, resolved
    assert "samples" not in src["options"]  # a CSV table is fitted whole
    printed = capsys.readouterr().out
    assert "±" in printed and "converged" in printed


def test_both_rmses_labelled_and_solve_and_compile_apart(tables, tmp_path, capsys):
    out = tmp_path / "fit.json"
    assert _fit(tables[0], "--multistart", "1", "--metric", "log", "--out", out) == 0
    printed = capsys.readouterr().out
    d = json.loads(out.read_text())
    plain = [ln for ln in printed.splitlines() if ln.strip().startswith("rmse (f, sr^-1)")]
    metric = [ln for ln in printed.splitlines() if ln.strip().startswith("rmse (log")]
    assert len(plain) == 1 and len(metric) == 1
    assert f"{d['rmse'][0]:.4g}" in plain[0] and f"{d['rmse_metric'][0]:.4g}" in metric[0]
    assert d["rmse"] != d["rmse_metric"]
    assert "solve " in printed and "compile " in printed


def test_the_fit_is_the_library_fit(tables, tmp_path):
    out = tmp_path / "fit.json"
    assert _fit(tables[1], "--multistart", "1", "--fresnel", "schlick", "-o", out) == 0
    # a run that abandoned nothing has ended its worker threads: one still ending when the
    # interpreter finalized aborted the process (status 134) after a good run
    assert not [t.name for t in threading.enumerate() if t.name.startswith("brdffit-fit-")]
    lib = brdffit.fit(
        brdffit.load(tables[1]), "cook-torrance", multistart=1,
        model_options={"fresnel": "schlick"},
    )  # fmt: skip
    got = brdffit.FitResult.from_json(out)
    for k, v in lib.params.items():
        np.testing.assert_allclose(got.params[k], v, rtol=1e-12)
    assert got.options["fresnel"] == "schlick"


def test_fixed_value_from_the_command_line(tables, tmp_path):
    out = tmp_path / "f.json"
    args = [tables[0], "--multistart", "1", "--fresnel", "schlick", "--fixed", "eta=2.5"]
    assert _fit(*args, "-o", out) == 0
    d = json.loads(out.read_text())
    assert d["params"]["eta"] == 2.5 and d["stderr"]["eta"] == 0.0
    assert d["source"]["options"]["fixed"] == {"eta": 2.5}


# -- several tables: streaming -------------------------------------------------------------
def test_tables_are_read_fitted_written_and_freed_one_at_a_time(tables, tmp_path, monkeypatch):
    out_dir = tmp_path / "fits"
    alive, seen = [], []

    def before(path):
        # when a table is read, the one before is written (JSON and summary) and freed
        gc.collect()
        seen.append(
            dict(
                live=sum(r() is not None for r in alive),
                jsons=sorted(p.name for p in out_dir.glob("*.json")),
                rows=len(_rows(out_dir / "summary.csv")) if (out_dir / "summary.csv").exists()
                else 0,
            )
        )  # fmt: skip

    def after(samples):
        alive.append(weakref.ref(samples))

    Calls(monkeypatch, "load", before, after)
    assert _fit(*tables, "--multistart", "1", "--out-dir", out_dir) == 0
    stems = [pathlib.Path(t).stem for t in tables]
    assert [s["live"] for s in seen] == [0, 0, 0]
    assert [s["jsons"] for s in seen] == [[], [f"{stems[0]}.json"],
                                          sorted(f"{s}.json" for s in stems[:2])]  # fmt: skip
    assert [s["rows"] for s in seen] == [0, 1, 2]
    rows = _rows(out_dir / "summary.csv")
    assert [r["table"] for r in rows] == tables
    assert [r["status"] for r in rows] == ["fitted"] * 3
    assert float(rows[1]["m"]) == pytest.approx(0.325, rel=1e-4)  # CSV rounding, as above
    assert np.isfinite(float(rows[0]["stderr_kd_0"]))
    d = json.loads((out_dir / f"{stems[0]}.json").read_text())
    assert float(rows[0]["rmse_metric_0"]) == pytest.approx(d["rmse_metric"][0], rel=1e-9)


def test_two_jobs_give_the_same_fits_in_input_order(tables, tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    assert _fit(*tables, "--multistart", "1", "--out-dir", one) == 0
    assert _fit(*tables, "--multistart", "1", "--out-dir", two, "--jobs", "2") == 0
    r1, r2 = _rows(one / "summary.csv"), _rows(two / "summary.csv")
    assert [r["table"] for r in r2] == tables
    for a, b in zip(r1, r2, strict=True):
        assert a["m"] == b["m"] and a["kd_0"] == b["kd_0"]


def test_several_tables_need_out_dir(tables, tmp_path, capsys):
    assert _fit(*tables, "--out", tmp_path / "x.json") == 1
    assert "--out-dir" in capsys.readouterr().err
    assert _fit(*tables) == 1
    assert "--out-dir" in capsys.readouterr().err


def test_a_table_that_fails_to_read_is_reported_and_the_run_goes_on(tables, tmp_path, capsys):
    bad = tmp_path / "broken.csv"
    bad.write_text("theta_i,phi_i,theta_o,phi_o,r,g,b\n10,0,20,180,0.1,0.1\n")
    missing = tmp_path / "missing.binary"
    out_dir = tmp_path / "fits"
    rc = _fit(tables[0], bad, missing, tables[1], "--multistart", "1", "--out-dir", out_dir)
    assert rc == 1
    err = capsys.readouterr().err
    assert f"failed: {bad}: cannot read: line 2" in err
    assert f"failed: {missing}: cannot read: No such file or directory" in err
    assert "2 fitted, 2 failed" in err
    rows = {r["table"]: r for r in _rows(out_dir / "summary.csv")}
    assert rows[str(bad)]["status"] == "failed" and "line 2" in rows[str(bad)]["error"]
    assert rows[tables[1]]["status"] == "fitted"  # the table after the failures
    assert (out_dir / f"{pathlib.Path(tables[1]).stem}.json").exists()
    assert not (out_dir / "broken.json").exists()


def test_not_converged_exits_3_always_and_is_listed(tables, tmp_path, capsys):
    out_dir = tmp_path / "fits"
    args = [*tables[:2], "--multistart", "1", "--max-steps", "1", "--out-dir", out_dir]
    assert _fit(*args) == 3
    err = capsys.readouterr().err
    assert f"did not pass: {tables[0]}: did not converge" in err
    # one line per table: the fitter's not-converged warning (or the CLI's, without it)
    assert (
        err.count(f"{tables[0]}: warning not-converged: ")
        + err.count(f"{tables[0]}: error: the fit did not converge")
        == 1
    )
    d = json.loads((out_dir / f"{pathlib.Path(tables[0]).stem}.json").read_text())
    assert d["converged"] is False  # written all the same: the best found
    assert [r["converged"] for r in _rows(out_dir / "summary.csv")] == ["False", "False"]
    assert _fit(*args, "--require-converged") == 3  # still accepted, no other effect
    # bad input outranks a fit that did not converge
    assert _fit(tmp_path / "missing.csv", *args) == 1


def test_warnings_print_one_line_each_and_strict_exits_3(tables, tmp_path, monkeypatch, capsys):
    def after(result):
        result.warnings.append(brdffit.FitWarning("at-bound", "m is at its lower bound"))

    Calls(monkeypatch, "fit", after=after)
    out_dir = tmp_path / "fits"
    args = [*tables[:2], "--multistart", "1", "--out-dir", out_dir]
    assert _fit(*args) == 0
    err = capsys.readouterr().err
    for t in tables[:2]:
        assert err.count(f"{t}: warning at-bound: m is at its lower bound\n") == 1
    assert [r["warnings"] for r in _rows(out_dir / "summary.csv")] == ["at-bound"] * 2
    d = json.loads((out_dir / f"{pathlib.Path(tables[0]).stem}.json").read_text())
    assert d["warnings"] == [{"code": "at-bound", "message": "m is at its lower bound"}]
    assert _fit(*args, "--strict") == 3
    assert "warnings under --strict: at-bound" in capsys.readouterr().err


# -- resume ------------------------------------------------------------------------------------
def test_resume_skips_matching_tables_only(tables, tmp_path, monkeypatch, capsys):
    work = tmp_path / "in"
    work.mkdir()
    copies = []
    for t in tables:
        p = work / pathlib.Path(t).name
        p.write_bytes(pathlib.Path(t).read_bytes())
        copies.append(str(p))
    out_dir = tmp_path / "fits"
    args = [*copies, "--multistart", "1", "--out-dir", out_dir, "--resume"]
    assert _fit(*args) == 0
    capsys.readouterr()
    fits = Calls(monkeypatch, "fit")
    assert _fit(*args) == 0
    assert fits.args == []
    err = capsys.readouterr().err
    assert all(f"{c}: skipped:" in err for c in copies)
    assert [r["status"] for r in _rows(out_dir / "summary.csv")] == ["resumed"] * 3
    assert _rows(out_dir / "summary.csv")[1]["m"]  # the resumed rows keep their values

    # another file under the same name: fitted again, the others still skipped
    pathlib.Path(copies[1]).write_bytes(pathlib.Path(tables[0]).read_bytes())
    assert _fit(*args) == 0
    assert len(fits.args) == 1
    assert "was fitted from another file" in capsys.readouterr().err
    # other options: every table is fitted again
    assert _fit(*args[:-1], "--resume", "--multistart", "2") == 0
    assert len(fits.args) == 4
    assert "with other options" in capsys.readouterr().err


# -- Ctrl-C --------------------------------------------------------------------------------------
def _interrupting(monkeypatch, times):
    """brdffit.fit that sends SIGINT ``times`` times during the first table's fit."""
    calls = []

    def before(samples):
        calls.append(1)
        if len(calls) == 1:
            for _ in range(times):
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.6)  # one handler call per signal (pending signals merge)

    return Calls(monkeypatch, "fit", before)


def test_ctrl_c_saves_the_current_table_lists_the_rest_and_exits_130(
    tables, tmp_path, monkeypatch, capsys
):
    assert threading.current_thread() is threading.main_thread()
    handler = signal.getsignal(signal.SIGINT)  # Python's default; SIG_IGN in an xdist worker
    _interrupting(monkeypatch, 1)
    out_dir = tmp_path / "fits"
    assert _fit(*tables, "--multistart", "1", "--out-dir", out_dir) == 130
    err = capsys.readouterr().err
    stems = [pathlib.Path(t).stem for t in tables]
    assert (out_dir / f"{stems[0]}.json").exists()
    assert not (out_dir / f"{stems[1]}.json").exists()
    assert f"done: {tables[0]}" in err
    assert f"not done: {tables[1]}, {tables[2]}" in err
    assert [r["table"] for r in _rows(out_dir / "summary.csv")] == tables[:1]
    assert signal.getsignal(signal.SIGINT) is handler  # restored


def test_second_ctrl_c_abandons_the_table_in_progress(tables, tmp_path, monkeypatch, capsys):
    _interrupting(monkeypatch, 2)
    out_dir = tmp_path / "fits"
    assert _fit(*tables[:2], "--multistart", "1", "--out-dir", out_dir) == 130
    err = capsys.readouterr().err
    assert not list(out_dir.glob("*.json"))
    assert "done: none" in err and f"not done: {tables[0]}, {tables[1]}" in err


_ABANDON = """
import os, signal, sys, threading, time
import brdffit
from brdffit.cli import main
real = brdffit.fit
def interrupt():
    for _ in range(2):
        time.sleep(1.0)
        os.kill(os.getpid(), signal.SIGINT)
def fit(*a, **k):  # two Ctrl-C while the real solve compiles and runs
    threading.Thread(target=interrupt, daemon=True).start()
    return real(*a, **k)
brdffit.fit = fit
sys.exit(main(sys.argv[1:]))
"""


def test_abandoning_a_running_solve_exits_130_not_abort(merl_tables, tmp_path):
    # regression: the process aborted (134) when Python finalized while XLA still ran
    # in the abandoned table's thread
    import subprocess
    import sys

    cmd = [sys.executable, "-c", _ABANDON, "fit", merl_tables[0], "--samples", "20000",
           "--out-dir", str(tmp_path / "fits")]  # fmt: skip
    env = {**os.environ, "BRDFFIT_CACHE_DIR": "off"}  # so that the solve compiles, slowly
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 130, proc.stderr[-2000:]
    assert f"not done: {merl_tables[0]}" in proc.stderr
    assert "terminate called" not in proc.stderr


# -- options checked before any table is read ------------------------------------------------
@pytest.mark.parametrize(
    "extra, words",
    [
        (["--fixed", "foo=1"], ["--fixed foo=...", "'foo'", "kd (per channel", "eta ("]),
        (["--init", "mm=0.1"], ["--init mm=...", "did you mean 'm'", "ks (per channel"]),
        (["--bounds", "alpha=0.1,0.2"], ["--bounds alpha=0.1,0.2", "its parameters: kd"]),
        (["--per-channel", "rough"], ["--per-channel rough", "its parameters"]),
        (["--per-channel", "m"], ["--per-channel m", "shared by every channel", "split: eta"]),
        (["--fixed", "m=-1"], ["--fixed m=-1", "outside the range of 'm'"]),
        (["--init", "m=2"], ["--init m=2", "strictly inside", "[0.001, 2]"]),
        (["--fixed", "m=0.1,0.2,0.3"], ["--fixed m=...", "give one number"]),
        (["--bounds", "m=0.1"], ["--bounds m=0.1", "two numbers"]),
        (["--model", "lambert", "--fresnel", "schlick"], ["--fresnel", "'lambert'"]),
        (["--model", "cook-torance"], ["--model cook-torance", "Did you mean 'cook-torrance'"]),
        (["--samples", "10", "--all-samples"], ["--samples and --all-samples"]),
    ],
)
def test_bad_options_exit_1_before_any_table_is_read(tables, extra, words, monkeypatch, capsys):
    loads = Calls(monkeypatch, "load")
    assert _fit(tables[0], *extra) == 1
    err = capsys.readouterr().err
    assert err.startswith("brdffit fit: error: ") and err.count("\n") == 1, err
    for w in words:
        assert w in err
    assert "fit(" not in err  # answered in the option's words, not the library's
    assert loads.args == []


def test_usage_errors_exit_2(tables, capsys):
    assert _fit(tables[0], "--metric", "l1") == 2
    assert "invalid choice" in capsys.readouterr().err
    assert _fit(tables[0], "--fixed", "m") == 2
    assert "NAME=VALUE" in capsys.readouterr().err


# -- output paths, checked before the fit ------------------------------------------------------
def test_output_paths_are_checked_before_the_fit(tables, tmp_path, monkeypatch, capsys):
    loads = Calls(monkeypatch, "load")
    folder = tmp_path / "a-folder"
    folder.mkdir()
    assert _fit(tables[0], "--out", folder) == 1
    assert f"--out {folder}: is a folder" in capsys.readouterr().err
    assert _fit(tables[0], "--out", tmp_path / "nowhere" / "f.json") == 1
    assert f"folder {tmp_path / 'nowhere'} does not exist" in capsys.readouterr().err
    afile = tmp_path / "afile"
    afile.write_text("")
    assert _fit(*tables, "--out-dir", afile) == 1
    assert f"--out-dir {afile}: is a file" in capsys.readouterr().err
    (tmp_path / "x").mkdir()
    twin = tmp_path / "x" / pathlib.Path(tables[0]).name
    twin.write_bytes(pathlib.Path(tables[0]).read_bytes())
    assert _fit(tables[0], twin, "--out-dir", tmp_path / "fits") == 1
    assert "would both write" in capsys.readouterr().err
    assert loads.args == []


def test_a_write_error_names_the_real_path(tables, tmp_path, monkeypatch, capsys):
    out_dir = tmp_path / "fits"

    def after(result):  # the folder goes away while the fit runs
        for p in out_dir.iterdir():
            p.unlink()
        out_dir.rmdir()

    Calls(monkeypatch, "fit", after=after)
    assert _fit(tables[0], "--multistart", "1", "--out-dir", out_dir) == 1
    err = capsys.readouterr().err
    target = out_dir / f"{pathlib.Path(tables[0]).stem}.json"
    assert f"cannot write {target} (No such file or directory)" in err
    assert ".tmp" not in err


# -- messages -------------------------------------------------------------------------------------
def _csv_with(tmp_path, theta_i="10", r="0.1"):
    p = tmp_path / "t.csv"
    p.write_text(f"theta_i,phi_i,theta_o,phi_o,r,g,b\n{theta_i},0,20,180,{r},0.1,0.1\n")
    return p


def _rgl_with_nan(tmp_path):
    """The test RGL file with one NaN in its 'vndf' field (header parsed here)."""
    raw = bytearray((DATA / "cc_ibiza_sunset_rgb.bsdf").read_bytes())
    (count,) = struct.unpack_from("<I", raw, 14)
    pos = 18
    for _ in range(count):
        (n,) = struct.unpack_from("<H", raw, pos)
        name = raw[pos + 2 : pos + 2 + n].decode()
        ndim, _code, offset = struct.unpack_from("<HBQ", raw, pos + 2 + n)
        pos += 2 + n + 2 + 1 + 8 + 8 * ndim
        if name == "vndf":
            struct.pack_into("<f", raw, offset + 4 * 10, float("nan"))
    p = tmp_path / "nan_rgb.bsdf"
    p.write_bytes(bytes(raw))
    return p


def _merl_with_nan(tmp_path):
    p = tmp_path / "nan.binary"
    header = np.array([90, 90, 180], "<i4").tobytes()
    data = np.zeros(3 * 90 * 90 * 180, "<f8")
    data[12345] = np.nan
    p.write_bytes(header + data.tobytes())
    return p


@pytest.mark.parametrize(
    "make, shown",
    [
        (lambda d: _csv_with(d, r="nan"), "non-finite value nan"),
        (lambda d: _csv_with(d, theta_i="95"), "95 degrees"),
        (_merl_with_nan, "non-finite value nan"),
        (_rgl_with_nan, "non-finite value nan"),
    ],
)
def test_bad_values_are_shown_as_numbers_not_numpy_reprs(tmp_path, make, shown, capsys):
    path = make(tmp_path)
    assert _fit(path, "--out", tmp_path / "f.json") == 1
    err = capsys.readouterr().err
    assert shown in err and "np." not in err


def test_pbrt_bad_value_shown_as_a_number(tmp_path):
    p = tmp_path / "t.brdf"
    p.write_text("2\n500 600\n0.1 0.2 0.3 0.4 nan 6\n")
    with pytest.raises(brdffit.FormatError) as info:
        brdffit.load(p)
    assert "non-finite value nan" in str(info.value) and "np." not in str(info.value)


def test_negative_channels_reported_once_at_info_level(tmp_path, caplog, capsys):
    paths = []
    for k in range(2):
        p = tmp_path / f"cayman{k}.brdf"
        p.write_bytes((DATA / "cayman.brdf").read_bytes())
        paths.append(p)
    with caplog.at_level(logging.INFO, logger="brdffit.cli"):
        rc = _fit(*paths, "--multistart", "1", "--out-dir", tmp_path / "fits")
    assert rc in (0, 3)  # this test is about the message, not the fit
    err = capsys.readouterr().err
    assert "negative channel" not in err  # no warning line per file
    mine = [r for r in caplog.records if r.name == "brdffit.cli" and "negative" in r.message]
    assert len(mine) == 1 and mine[0].levelno == logging.INFO
    assert "2 of 2 tables" in mine[0].getMessage()
    n_neg = brdffit.load(paths[0]).meta.n_negative
    assert f"{paths[0]} ({n_neg} of 1439)" in mine[0].getMessage()


# -- MERL and RGL subsamples -----------------------------------------------------------------
def _merl_domain_count(max_theta):
    """Valid cells of a table written by brdffit.save within max_theta, independently."""
    from brdffit.merl import MERL_CELLS, cell_centre_dirs

    wi, wo = cell_centre_dirs(np.arange(MERL_CELLS))
    low = np.minimum(wi[:, 2], wo[:, 2])
    return int(np.sum((low > 0) & (low >= np.cos(np.radians(max_theta)))))


def test_merl_tables_fit_a_subsample_and_share_one_program(merl_tables, tmp_path, capsys):
    out_dir = tmp_path / "fits"
    assert _fit(*merl_tables, "--samples", "3000", "--out-dir", out_dir) == 0
    printed = capsys.readouterr().out
    valid = len(brdffit.load(merl_tables[0]))
    inside = _merl_domain_count(80.0)
    assert f"fitting 3,000 of {valid:,} valid cells ({inside:,} within 80 deg" in printed
    assert "--all-samples for all" in printed
    fits = [brdffit.FitResult.from_json(out_dir / f"{pathlib.Path(p).stem}.json")
            for p in merl_tables]  # fmt: skip
    assert [f.n_samples for f in fits] == [3000, 3000]  # every drawn cell in the domain
    assert fits[1].compile_seconds == 0.0  # the first table's program, same shape
    assert fits[0].source["options"]["samples"] == 3000
    assert fits[0].source["options"]["seed"] == 0
    # the tables hold the exact models: the subsample recovers them
    for f, name in zip(fits, ("blue-acrylic", "black-soft-plastic"), strict=True):
        np.testing.assert_allclose(f.params["m"], ngan(name).m, rtol=1e-3)


def test_the_default_sample_count_is_documented():
    text = build_parser()._subparsers._group_actions[0].choices["fit"].format_help()
    assert f"default {DEFAULT_SAMPLES:,}" in text
    assert "--all-samples" in text


def test_subsample_draws_in_the_domain_with_unit_mean_square_weight():
    rng = np.random.default_rng(3)
    n = 5000
    v = rng.normal(size=(n, 3))
    v[:, 2] = np.abs(v[:, 2])
    wi = v / np.linalg.norm(v, axis=1, keepdims=True)
    u = rng.normal(size=(n, 3))
    u[:, 2] = np.abs(u[:, 2])
    wo = u / np.linalg.norm(u, axis=1, keepdims=True)
    s = brdffit.Samples(wi, wo, np.ones((n, 3)), rng.uniform(0.5, 2.0, n))
    inside = np.degrees(np.arccos(np.minimum(wi[:, 2], wo[:, 2]))) <= 60.0
    assert np.array_equal(in_domain(s, 60.0), inside)
    sub, drawn = subsample(s, 1000, 7, 60.0)
    assert (drawn.total, drawn.in_domain, drawn.fitted) == (n, int(inside.sum()), 1000)
    assert np.all(in_domain(sub, 60.0)) and len(sub) == 1000
    assert np.mean(np.asarray(sub.weight) ** 2) == pytest.approx(1.0, rel=1e-12)
    again, _ = subsample(s, 1000, 7, 60.0)
    other, _ = subsample(s, 1000, 8, 60.0)
    assert np.array_equal(np.asarray(again.wi), np.asarray(sub.wi))
    assert not np.array_equal(np.asarray(other.wi), np.asarray(sub.wi))
    every, d = subsample(s, None, 0, 60.0)
    assert len(every) == d.fitted == d.in_domain


def test_rgl_table_fits_its_samples_in_the_domain(tmp_path, capsys):
    out = tmp_path / "f.json"
    assert _fit(DATA / "cc_ibiza_sunset_rgb.bsdf", "--samples", "2000", "--out", out,
                "--multistart", "1") in (0, 3)  # fmt: skip
    assert "fitting 2,000 direction pairs within 80 deg" in capsys.readouterr().out
    assert json.loads(out.read_text())["n_samples"] == 2000
    assert _fit(DATA / "cc_ibiza_sunset_rgb.bsdf", "--all-samples", "--out", out) == 1
    assert "RGL table" in capsys.readouterr().err


# -- help and progress -----------------------------------------------------------------------
def test_help_lists_every_option_the_exit_statuses_and_the_models(capsys):
    with pytest.raises(SystemExit) as info:
        main(["fit", "--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    fit_parser = build_parser()._subparsers._group_actions[0].choices["fit"]
    for action in fit_parser._actions:
        assert action.help, action.option_strings
    for status in ("0 ", "1 ", "2 ", "3 ", "130 "):
        assert f"\n  {status}" in text
    assert "argument parser" in text  # what exits 2
    for name in brdffit.model_names():
        first = brdffit.model_class(name).__doc__.strip().splitlines()[0].replace("``", "")
        assert f"  {name:<24}{first}" in text
    assert "examples:" in text and "--resume" in text


def test_progress_bar_over_tables_with_time_remaining(tables, tmp_path, capsys):
    assert _fit(*tables[:2], "--multistart", "1", "--out-dir", tmp_path, "--progress") == 0
    err = capsys.readouterr().err
    assert "brdffit fit" in err and "2/2" in err and "table" in err and "<" in err


def test_cli_metric_choices_are_the_fitters():
    # the CLI spells the names out (its --help imports no JAX); they must not drift apart
    from brdffit.cli import _fit as cli_fit
    from brdffit.fit import DEFAULT_METRIC, METRICS

    assert cli_fit.METRICS == METRICS
    assert DEFAULT_METRIC in cli_fit.METRICS
