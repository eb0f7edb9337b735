"""pbrt/Cornell spectral ``.brdf``: the real cayman.brdf, colour conversion, bad streams."""

from __future__ import annotations

import os
import pathlib

import numpy as np
import pytest
from helpers import assert_allclose

import brdffit
from brdffit import FormatError

# The Cornell measurement, copied byte for byte into tests/data (see its SOURCE.md).
CAYMAN = pathlib.Path(__file__).resolve().parent / "data" / "cayman.brdf"
WLS = list(range(400, 701, 10))


def _cayman() -> pathlib.Path:
    assert CAYMAN.exists(), f"{CAYMAN} is missing (tests/data/cayman.brdf)"
    return CAYMAN


def _dir(t, p):
    return np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])


@pytest.fixture(scope="module")
def cayman_spectral():
    return brdffit.load(_cayman(), channels="spectral")


def test_cayman_parses_to_1439_samples_of_31_wavelengths(cayman_spectral):
    s = cayman_spectral
    assert len(s) == 1439 and s.n_channels == 31
    assert s.channels == tuple(float(w) for w in WLS)
    assert s.meta.format == "pbrt-brdf"
    # The first record of the file, read by eye: angles in radians, then the spectrum.
    assert_allclose(np.asarray(s.wi[0]), _dir(0.872665, 0.0), atol=1e-15)
    assert_allclose(np.asarray(s.wo[0]), _dir(0.573513, 0.0), atol=1e-15)
    assert np.asarray(s.values[0, :4]).tolist() == [0.000874, 0.001991, 0.003068, 0.003851]


def test_cayman_rgb_keeps_negative_channels(cayman_spectral):
    s = brdffit.load(_cayman())
    assert s.channels == ("r", "g", "b") and s.values.shape == (1439, 3)
    neg = int(np.sum(np.any(np.asarray(s.values) < 0, axis=1)))
    assert s.meta.n_negative == neg
    assert neg > 1439 // 2  # "a negative channel in most of its rows" (issue 3)
    again = brdffit.spectral_to_rgb(cayman_spectral)
    assert np.array_equal(np.asarray(again.values), np.asarray(s.values))
    assert again.meta.n_negative == neg


def _brdf_text(records, wls=WLS, comment=True):
    head = f"# test file\n{len(wls)}\n" + " ".join(str(w) for w in wls) + "\n"
    body = "\n".join(" ".join(repr(float(x)) for x in r) for r in records)
    return head + ("# records\n" if comment else "") + body + "\n"


def test_constant_spectrum_is_white_and_linear(tmp_path):
    recs = [[0.2, 0.0, 0.3, 3.0] + [1.0] * 31, [0.5, 1.0, 0.1, -2.0] + [0.25] * 31]
    p = tmp_path / "white.brdf"
    p.write_text(_brdf_text(recs))
    s = brdffit.load(p)
    # reflectance_to_srgb divides by the perfect reflector: 1 -> (1, 1, 1) to rounding.
    assert_allclose(np.asarray(s.values), [[1.0] * 3, [0.25] * 3], rtol=1e-12)
    assert s.meta.n_negative == 0
    assert_allclose(np.asarray(s.wo[1]), _dir(0.1, -2.0), atol=1e-15)


def test_records_cross_lines_and_comments(tmp_path):
    wls = [500, 600]
    text = "2 500 600\n0.1 0.2 # mid-record comment\n0.3\n0.4 5 6 0.5 0.6 0.7 0.8 7\n8\n"
    p = tmp_path / "stream.brdf"
    p.write_text(text)
    s = brdffit.load(p, channels="spectral")
    assert s.channels == tuple(float(w) for w in wls)
    assert np.asarray(s.values).tolist() == [[5.0, 6.0], [7.0, 8.0]]
    assert_allclose(np.asarray(s.wi[1]), _dir(0.5, 0.6), atol=1e-15)


def _error(path) -> FormatError:
    with pytest.raises(FormatError) as info:
        brdffit.load(path)
    assert os.fspath(path) in str(info.value) and "byte" in str(info.value)
    return info.value


def test_count_not_a_multiple_of_4_plus_numwls(tmp_path):
    text = "2 500 600\n0.1 0.2 0.3 0.4 5 6\n0.5 0.6 0.7"
    p = tmp_path / "short.brdf"
    p.write_text(text)
    err = _error(p)
    assert err.offset == text.index("0.5")  # where the incomplete record starts
    assert "not a multiple of 4 + numWls = 6" in str(err)


def test_other_bad_streams(tmp_path):
    p = tmp_path / "bad.brdf"
    cases = {
        "2 500 600\n0.1 0.2 0.3 x4 5 6\n": ("x4", "not a number"),
        "2 500 600\n0.1 0.2 0.3 0.4 nan 6\n": ("nan", "non-finite"),
        "2.5 500 600\n": ("2.5", "numWls"),
        "2 600 500\n0.1 0.2 0.3 0.4 5 6\n": ("500", "increasing"),
        "2 500 600\n0.1 0.2 1.7 0.4 5 6\n": ("1.7", "outside [0, pi/2]"),
    }
    for text, (token, words) in cases.items():
        p.write_text(text)
        err = _error(p)
        assert err.offset == text.index(token) and words in str(err), (text, str(err))
    for text in ("# nothing\n", "3 500 600", "2 500 600\n"):
        p.write_text(text)
        assert _error(p).offset == len(text)
    with pytest.raises(ValueError, match="channels"):
        brdffit.load(_cayman(), channels="xyz")
