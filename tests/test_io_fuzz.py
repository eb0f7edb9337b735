"""Malformed inputs of every format, generated and shrunk by hypothesis, raise only FormatError.

Each input is a valid file mutated by a few random edits (deletions, insertions
of tokens that trouble parsers, byte flips, truncation). A reader may accept a
mutation that stays valid, but then it must return all of the data; anything it
rejects must be a :class:`brdffit.FormatError` whose message names the file and
the line (text) or byte offset (binary, token streams). Any other exception
fails the test.
"""

from __future__ import annotations

import io
import os
import struct

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st

import brdffit
from brdffit import FormatError, Samples

SETTINGS = settings(
    max_examples=120,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

TOKENS = [
    b",",
    b"\n",
    b"\r\n",
    b" ",
    b"#",
    b"nan",
    b"inf",
    b"-",
    b"e",
    b"1e400",
    b"91",
    b"abc",
    b"value",
    b"r",
    b"weight",
    b"1.5",
    b"0",
    b"\xff\xfe",
    b"\x00",
    b"\xef\xbb\xbf",
    b"\t",
]


@st.composite
def mutated(draw, base: bytes, max_edits: int = 4):
    data = bytearray(base)
    for _ in range(draw(st.integers(1, max_edits))):
        op = draw(st.sampled_from(["delete", "insert", "flip", "truncate"]))
        pos = draw(st.integers(0, len(data)))
        if op == "delete":
            del data[pos : pos + draw(st.integers(1, 12))]
        elif op == "insert":
            data[pos:pos] = draw(st.sampled_from(TOKENS) | st.binary(min_size=1, max_size=6))
        elif op == "flip" and pos < len(data):
            data[pos] ^= 1 << draw(st.integers(0, 7))
        elif op == "truncate":
            del data[pos:]
    return bytes(data)


def _check(path, kind: str):
    """Load ``path``: a Samples (or table) result, or a FormatError naming file and place."""
    try:
        out = brdffit.load(path)
    except FormatError as err:
        msg = str(err)
        assert os.fspath(path) in msg, msg
        assert kind in msg, msg
        assert (err.line if kind == "line" else err.offset) is not None
        return None
    assert isinstance(out, Samples) and len(out) > 0
    assert np.all(np.isfinite(np.asarray(out.values)))
    return out


CSV = (
    b"theta_i,phi_i,theta_o,phi_o,r,g,b,weight\n"
    b"10,0,20,180,0.1,0.2,0.3,1\n"
    b"45.5,90,30,-90,1e-3,-0.001,2,0.5\n"
    b"# comment\n"
    b"0,0,89.9,359,0.5,0.5,0.5,2\n"
)


@SETTINGS
@given(data=mutated(CSV))
def test_csv_fuzz(tmp_path, data):
    p = tmp_path / "fuzz.csv"
    p.write_bytes(data)
    out = _check(p, "line")
    if out is not None:  # accepted: then every data row is there (no partial data)
        rows = [ln for ln in data.decode("utf-8-sig").split("\n") if ln.strip()]
        rows = [ln for ln in rows if not ln.strip().startswith("#")]
        assert len(out) == len(rows) - 1


BRDF = (
    b"# two wavelengths\n2\n500 600\n0.1 0.0 0.2 3.1 0.5 0.6\n0.3 1.0\n"
    b"0.4 -1.0 0.01 0.02 # x\n0.5 0 0.5 0 1 1\n"
)


@SETTINGS
@given(data=mutated(BRDF))
def test_pbrt_fuzz(tmp_path, data):
    p = tmp_path / "fuzz.brdf"
    p.write_bytes(data)
    _check(p, "byte")


@SETTINGS
@given(
    head=st.tuples(*[st.integers(-(2**31), 2**31 - 1) | st.sampled_from([90, 180])] * 3),
    tail=st.binary(max_size=200),
    cut=st.integers(0, 12),
)
def test_merl_short_file_fuzz(tmp_path, head, tail, cut):
    p = tmp_path / "fuzz.binary"
    p.write_bytes((struct.pack("<3i", *head) + tail)[cut:] if cut < 12 else tail)
    _check(p, "byte")


@settings(
    max_examples=8,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(
    where=st.lists(st.integers(0, 12 + 3 * 1_458_000 * 8 - 1), min_size=1, max_size=4),
    bit=st.integers(0, 7),
)
def test_merl_full_file_flips(tmp_path, where, bit):
    data = bytearray(struct.pack("<3i", 90, 90, 180) + bytes(3 * 1_458_000 * 8))
    for k in where:
        data[k] ^= 1 << bit
    p = tmp_path / "flip.binary"
    p.write_bytes(bytes(data))
    try:
        table = brdffit.load(p, table=True)
    except FormatError as err:
        assert os.fspath(p) in str(err) and "byte" in str(err)
    else:
        assert isinstance(table, brdffit.MerlTable)


def _npz_blob() -> bytes:
    rng = np.random.default_rng(0)
    s = Samples.from_angles(*rng.uniform(0, 1.2, (4, 6)), rng.uniform(size=(6, 3)))
    buf = io.BytesIO()
    np.savez(
        buf,
        wi=np.asarray(s.wi),
        wo=np.asarray(s.wo),
        values=np.asarray(s.values),
        header=np.asarray(
            '{"format_version": 1, "channels": ["r", "g", "b"], "meta": '
            '{"source": "", "format": "", "units": "sr^-1", "n_dropped": 0, '
            '"n_negative": 0, "notes": []}}'
        ),
    )
    return buf.getvalue()


NPZ = _npz_blob()


@SETTINGS
@given(data=mutated(NPZ))
def test_npz_fuzz(tmp_path, data):
    p = tmp_path / "fuzz.npz"
    p.write_bytes(data)
    _check(p, "byte")


def test_the_unmutated_bases_are_valid(tmp_path):
    """The fuzz bases load, so the fuzz tests start from real files."""
    for name, blob in [("a.csv", CSV), ("a.brdf", BRDF), ("a.npz", NPZ)]:
        p = tmp_path / name
        p.write_bytes(blob)
        assert len(brdffit.load(p)) == {"a.csv": 3, "a.brdf": 3, "a.npz": 6}[name]
