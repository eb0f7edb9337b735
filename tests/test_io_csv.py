"""CSV interchange format: exact round trip, schema, and one test per kind of bad input."""

from __future__ import annotations

import os

import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_allclose

import brdffit
from brdffit import FormatError, Samples


def _samples(n=200, channels=3, weight=True, seed=0):
    rng = np.random.default_rng(seed)
    t = rng.uniform(0, np.pi / 2, (2, n))
    p = rng.uniform(-np.pi, np.pi, (2, n))
    t[:, :3] = [[0.0, np.pi / 2, 1e-7], [0.0, 0.3, np.pi / 2]]  # pole, horizon, near-pole
    values = rng.lognormal(-2, 2, (n, channels)) * rng.choice([1, -1e-3], (n, channels))
    names = ("r", "g", "b") if channels == 3 else ("value",)
    return Samples.from_angles(
        t[0],
        p[0],
        t[1],
        p[1],
        values,
        weight=jnp.asarray(rng.uniform(0, 2, n)) if weight else None,
        channels=names,
    )


def _write(path, text: str):
    path.write_text(text, encoding="utf-8")
    return path


def _error(path, **options) -> FormatError:
    with pytest.raises(FormatError) as info:
        brdffit.load(path, **options)
    assert os.fspath(path) in str(info.value)
    assert "line" in str(info.value)
    return info.value


@pytest.mark.parametrize("channels,weight", [(3, True), (1, False)])
def test_exact_round_trip(tmp_path, channels, weight):
    s = _samples(channels=channels, weight=weight)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    brdffit.save(s, a)
    s1 = brdffit.load(a)
    brdffit.save(s1, b)
    assert a.read_bytes() == b.read_bytes()  # save -> load -> save is byte-identical
    assert np.array_equal(np.asarray(s1.values), np.asarray(s.values))  # bit-identical values
    if weight:
        assert np.array_equal(np.asarray(s1.weight), np.asarray(s.weight))
    else:
        assert s1.weight is None
    # Directions: angles kept to 1e-10 degrees.
    assert_allclose(np.asarray(s1.wi), np.asarray(s.wi), atol=1e-11)
    assert_allclose(np.asarray(s1.wo), np.asarray(s.wo), atol=1e-11)
    assert s1.channels == s.channels
    assert s1.meta.format == "csv" and s1.meta.source == os.fspath(a)
    assert s1.meta.n_negative == int(np.sum(np.any(np.asarray(s.values) < 0, axis=1)))
    assert s1.meta.n_negative > 0
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]


def test_reads_degrees_by_column_name(tmp_path):
    text = (
        "# a comment\nPhi_o, theta_o ,phi_i,theta_i,value,weight\n\n"
        "180,30,0,60,0.25,2\n90,0,45,0,-0.01,0\n"
    )
    s = brdffit.load(_write(tmp_path / "x.csv", text))
    ti, pi_, to, po = np.deg2rad([[60, 0], [0, 45], [30, 0], [180, 90]])

    def d(t, p):
        return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)

    assert_allclose(np.asarray(s.wi), d(ti, pi_), atol=1e-15)
    assert_allclose(np.asarray(s.wo), d(to, po), atol=1e-15)
    assert np.asarray(s.values).tolist() == [[0.25], [-0.01]]
    assert np.asarray(s.weight).tolist() == [2.0, 0.0]
    assert s.channels == ("value",) and s.meta.n_negative == 1


def test_writer_header_and_angle_format(tmp_path):
    s = Samples.from_angles([30.0], [270.0], [0.0], [0.0], [[0.1, 0.2, 0.3]], degrees=True)
    p = tmp_path / "one.csv"
    brdffit.save(s, p)
    lines = p.read_text().splitlines()
    assert lines[0] == "theta_i,phi_i,theta_o,phi_o,r,g,b"
    assert lines[1] == "30.0000000000,270.0000000000,0.0000000000,0.0000000000,0.1,0.2,0.3"


@pytest.mark.parametrize(
    "header,missing",
    [
        ("phi_i,theta_o,phi_o,r,g,b", "theta_i"),
        ("theta_i,phi_i,theta_o,r,g,b", "phi_o"),
        ("theta_i,phi_i,theta_o,phi_o,r,b", "g"),
    ],
)
def test_missing_column(tmp_path, header, missing):
    p = _write(tmp_path / "m.csv", header + "\n" + ",".join(["1"] * header.count(",")) + ",1\n")
    err = _error(p)
    assert err.line == 1 and f"missing column {missing!r}" in str(err)
    err = _error(_write(tmp_path / "v.csv", "theta_i,phi_i,theta_o,phi_o,weight\n1,2,3,4,5\n"))
    assert "r,g,b or value" in str(err)


def test_non_numeric_cell(tmp_path):
    text = "theta_i,phi_i,theta_o,phi_o,value\n10,0,10,180,0.1\n\n20,0,20,abc,0.2\n"
    err = _error(_write(tmp_path / "n.csv", text))
    assert err.line == 4 and "'phi_o'" in str(err) and "'abc'" in str(err)
    err = _error(_write(tmp_path / "c.csv", "theta_i,phi_i,theta_o,phi_o,value\n10,0,10,0\n"))
    assert err.line == 2 and "expected 5 cells" in str(err)


@pytest.mark.parametrize("bad", ["nan", "inf", "-Infinity", "NaN"])
def test_nan_and_infinite_values(tmp_path, bad):
    text = f"theta_i,phi_i,theta_o,phi_o,r,g,b\n10,0,10,0,1,2,3\n10,0,10,0,1,{bad},3\n"
    err = _error(_write(tmp_path / "f.csv", text))
    assert err.line == 3 and "'g'" in str(err) and "non-finite" in str(err)


def test_theta_above_90_degrees(tmp_path):
    text = "theta_i,phi_i,theta_o,phi_o,value\n10,0,10,0,1\n45,0,90.5,0,1\n"
    err = _error(_write(tmp_path / "t.csv", text))
    assert err.line == 3 and "theta_o" in str(err) and "90.5" in str(err)
    err = _error(_write(tmp_path / "n.csv", "theta_i,phi_i,theta_o,phi_o,value\n-1,0,10,0,1\n"))
    assert err.line == 2


def test_radians_in_a_degrees_column(tmp_path):
    rng = np.random.default_rng(1)
    t = rng.uniform(0, np.pi / 2, (20, 2))
    p = rng.uniform(0, 2 * np.pi, (20, 2))
    rows = [f"{a},{c},{b},{d},0.5" for (a, b), (c, d) in zip(t, p)]
    path = _write(tmp_path / "r.csv", "theta_i,phi_i,theta_o,phi_o,value\n" + "\n".join(rows))
    err = _error(path)
    assert "radians" in str(err)
    assert err.line == 2 + int(np.argmax(t.max(axis=1)))  # the row with the largest theta
    s = brdffit.load(path, check_units=False)  # the escape hatch for genuine tiny angles
    assert len(s) == 20
    # Whole degrees within radian ranges are not flagged; neither are pole-only files.
    ok = "theta_i,phi_i,theta_o,phi_o,value\n0,0,1,0,0.5\n1,5,0,0,0.5\n"
    assert len(brdffit.load(_write(tmp_path / "i.csv", ok))) == 2
    pole = "theta_i,phi_i,theta_o,phi_o,value\n0,0.5,0.05,0.5,0.5\n"
    assert len(brdffit.load(_write(tmp_path / "p.csv", pole))) == 1


def test_other_bad_files(tmp_path):
    assert _error(_write(tmp_path / "e.csv", "\n\n# only comments\n")).line == 1
    assert "no data" in str(
        _error(_write(tmp_path / "h.csv", "theta_i,phi_i,theta_o,phi_o,value\n"))
    )
    err = _error(_write(tmp_path / "u.csv", "theta_i,phi_i,theta_o,phi_o,value,alpha\n"))
    assert "unknown column 'alpha'" in str(err)
    err = _error(
        _write(tmp_path / "w.csv", "theta_i,phi_i,theta_o,phi_o,value,weight\n1,0,1,0,1,-2\n")
    )
    assert err.line == 2 and "weight" in str(err)
    p = tmp_path / "b.csv"
    p.write_bytes(b"theta_i,phi_i,theta_o,phi_o,value\n1,0,1,0,\xff\n")
    err = _error(p)
    assert err.line == 2 and err.offset == 42


def test_writer_refuses_what_the_reader_rejects(tmp_path):
    p = tmp_path / "keep.csv"
    p.write_text("untouched")
    spectral = _samples(channels=3).with_values(jnp.ones((200, 2)), channels=(500.0, 600.0))
    with pytest.raises(ValueError, match="npz"):
        brdffit.save(spectral, p)
    below = Samples(
        jnp.array([[0.0, 0.6, -0.8]]),
        jnp.array([[0.0, 0.0, 1.0]]),
        jnp.ones((1, 1)),
        channels=("value",),
    )
    with pytest.raises(ValueError, match="below the horizon"):
        brdffit.save(below, p)
    assert p.read_text() == "untouched"  # a failed save leaves the old file alone
    assert sorted(os.listdir(tmp_path)) == ["keep.csv"]


def test_dispatch_rejects_unknown_extensions_and_options(tmp_path):
    p = _write(tmp_path / "x.csv", "theta_i,phi_i,theta_o,phi_o,value\n10,0,10,0,1\n")
    with pytest.raises(ValueError, match="stride"):
        brdffit.load(p, stride=2)  # a MERL option, not a CSV one
    with pytest.raises(ValueError, match="unknown extension"):
        brdffit.load(tmp_path / "x.txt")
    with pytest.raises(ValueError, match="cannot write"):
        brdffit.save(brdffit.load(p), tmp_path / "x.brdf")
