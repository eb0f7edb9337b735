"""NPZ: a lossless cache of any Samples; corrupt archives raise FormatError."""

from __future__ import annotations

import io
import os

import jax.numpy as jnp
import numpy as np
import pytest

import brdffit
from brdffit import FormatError, SampleMeta, Samples


def _samples(channels=("r", "g", "b"), weight=True, dtype=np.float64):
    rng = np.random.default_rng(5)
    n = 50
    s = Samples.from_angles(
        rng.uniform(0, 1.5, n),
        rng.uniform(-3, 3, n),
        rng.uniform(0, 1.5, n),
        rng.uniform(-3, 3, n),
        rng.normal(size=(n, len(channels))),
        weight=jnp.asarray(rng.uniform(size=n)) if weight else None,
        channels=channels,
        meta=SampleMeta(
            source="lab/run 7",
            format="csv",
            n_dropped=3,
            n_negative=11,
            notes=(("seed", "0"), ("rig", "hemisphere")),
        ),
    )
    return Samples(
        s.wi.astype(dtype),
        s.wo.astype(dtype),
        s.values.astype(dtype),
        None if s.weight is None else s.weight.astype(dtype),
        channels=s.channels,
        meta=s.meta,
    )


@pytest.mark.parametrize(
    "kw",
    [
        {},
        {"weight": False},
        {"channels": (400.0, 550.5, 700.0, 710.0)},
        {"dtype": np.float32},
        {"channels": ("value",)},
    ],
)
def test_lossless_round_trip(tmp_path, kw):
    s = _samples(**kw)
    p = tmp_path / "s.npz"
    brdffit.save(s, p)
    t = brdffit.load(p)
    for name in ("wi", "wo", "values", "weight"):
        a, b = getattr(s, name), getattr(t, name)
        if a is None:
            assert b is None
            continue
        assert np.asarray(b).dtype == np.asarray(a).dtype
        assert np.array_equal(np.asarray(a), np.asarray(b))
    assert t.channels == s.channels and [type(c) for c in t.channels] == [
        type(c) for c in s.channels
    ]
    assert t.meta == s.meta


def _error(path) -> FormatError:
    with pytest.raises(FormatError) as info:
        brdffit.load(path)
    assert os.fspath(path) in str(info.value) and "byte" in str(info.value)
    return info.value


def test_corrupt_and_foreign_archives(tmp_path):
    p = tmp_path / "s.npz"
    brdffit.save(_samples(), p)
    blob = p.read_bytes()
    bad = tmp_path / "bad.npz"
    bad.write_bytes(blob[: len(blob) // 2])
    _error(bad)
    bad.write_bytes(b"not a zip at all")
    assert _error(bad).offset == 0
    buf = io.BytesIO()
    np.save(buf, np.zeros(3))
    bad.write_bytes(buf.getvalue())
    assert "single .npy" in str(_error(bad))
    np.savez(bad, wi=np.zeros((2, 3)), wo=np.zeros((2, 3)), values=np.zeros((2, 1)))
    assert "missing member 'header'" in str(_error(bad))
    with np.load(p) as z:
        members = {k: z[k] for k in z.files}
    members["values"] = members["values"][:-1]
    np.savez(bad, **members)
    assert "inconsistent" in str(_error(bad))
    members["values"] = np.full((50, 3), np.nan)
    np.savez(bad, **members)
    assert "NaN" in str(_error(bad))
