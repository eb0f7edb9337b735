"""MERL ``.binary``: reader, writer and MerlTable, checked against REFERENCE §4 in plain numpy.

Everything here that decides a cell index, a file offset or a scale is written
again from the REFERENCE text with numpy (``_ref_*``), not taken from brdffit.
"""

from __future__ import annotations

import os
import struct

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_allclose, assert_finite

import brdffit
import brdffit as bf
from brdffit import FormatError, MerlTable

N = 90 * 90 * 180
SCALE = np.array([1.0 / 1500, 1.15 / 1500, 1.66 / 1500])
FILE_BYTES = 12 + 3 * N * 8


# -- an independent numpy transcription of REFERENCE §4 ---------------------------------------
def _ref_half_diff(wi, wo):
    """(theta_h, theta_d, phi_d) per REFERENCE §4: h, then rotate wi by -phi_h (z), -theta_h (y)."""
    h = wi + wo
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    theta_h = np.arccos(np.clip(h[..., 2], -1, 1))
    phi_h = np.arctan2(h[..., 1], h[..., 0])
    c, s = np.cos(-phi_h), np.sin(-phi_h)
    x = c * wi[..., 0] - s * wi[..., 1]
    y = s * wi[..., 0] + c * wi[..., 1]
    z = wi[..., 2]
    c, s = np.cos(-theta_h), np.sin(-theta_h)
    x, z = c * x + s * z, -s * x + c * z
    return theta_h, np.arccos(np.clip(z, -1, 1)), np.arctan2(y, x)


def _ref_index(theta_h, theta_d, phi_d):
    ith = np.where(
        theta_h <= 0,
        0,
        np.clip(np.floor(np.sqrt(np.maximum(theta_h, 0) / (np.pi / 2)) * 90), 0, 89),
    )
    itd = np.clip(np.floor(theta_d / (np.pi / 2) * 90), 0, 89)
    phi_d = np.where(phi_d < 0, phi_d + np.pi, phi_d)
    ipd = np.clip(np.floor(phi_d / np.pi * 180), 0, 179)
    return ith.astype(int), itd.astype(int), ipd.astype(int)


def _ref_centre(ith, itd, ipd):
    return (
        ((ith + 0.5) / 90) ** 2 * np.pi / 2,
        (itd + 0.5) / 90 * np.pi / 2,
        (ipd + 0.5) / 180 * np.pi,
    )


def _ref_dirs(theta_h, theta_d, phi_d):
    """(wi, wo) at phi_h = 0: d rotated by theta_h about y; wo is wi mirrored about h."""
    d = np.stack(
        [np.sin(theta_d) * np.cos(phi_d), np.sin(theta_d) * np.sin(phi_d), np.cos(theta_d)], -1
    )
    c, s = np.cos(theta_h), np.sin(theta_h)
    wi = np.stack([c * d[..., 0] + s * d[..., 2], d[..., 1], -s * d[..., 0] + c * d[..., 2]], -1)
    h = np.stack([s, np.zeros_like(s), c], -1)
    wo = 2 * np.sum(wi * h, -1, keepdims=True) * h - wi
    return wi, wo


def _write_raw(path, raw, dims=(90, 90, 180)):
    with open(path, "wb") as fh:
        fh.write(struct.pack("<3i", *dims))
        fh.write(np.asarray(raw, "<f8").tobytes())


# -- fixtures: one synthetic file with known raw values, one file written from a model ---------
@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    rng = np.random.default_rng(3)
    raw = rng.uniform(0.0, 1000.0, size=3 * N)
    invalid = rng.random(N) < 0.1  # 10% invalid cells, negative in one channel only
    raw[np.flatnonzero(invalid) + N * rng.integers(0, 3, invalid.sum())] = -1.0
    path = tmp_path_factory.mktemp("merl") / "synthetic.binary"
    _write_raw(path, raw)
    return path, raw


@pytest.fixture(scope="module")
def model():
    return brdffit.CookTorrance(kd=np.array([0.1, 0.2, 0.3]), ks=0.6, m=0.3, eta=1.5)


@pytest.fixture(scope="module")
def model_file(tmp_path_factory, model):
    path = tmp_path_factory.mktemp("merl") / "cooktorrance.binary"
    brdffit.save(model, path)
    return path


@pytest.fixture(scope="module")
def ref_grid():
    """Reference cell-centre directions of every cell, and whether both are above the horizon."""
    ith, itd, ipd = np.unravel_index(np.arange(N), (90, 90, 180))
    wi, wo = _ref_dirs(*_ref_centre(ith, itd, ipd))
    return wi, wo, (wi[:, 2] > 0) & (wo[:, 2] > 0)


@pytest.fixture(scope="module")
def all_samples(synthetic):
    return brdffit.load(synthetic[0])


# -- reader --------------------------------------------------------------------------------
def test_reader_hand_picked_cells_match_the_reference_layout(synthetic, all_samples):
    path, raw = synthetic
    s = all_samples
    wi, wo = np.asarray(s.wi), np.asarray(s.wo)
    ith, itd, ipd = _ref_index(*_ref_half_diff(wi, wo))
    cell = {(a, b, c): k for k, (a, b, c) in enumerate(zip(ith, itd, ipd))}
    assert len(cell) == len(s)  # every sample sits in its own cell
    blob = path.read_bytes()
    for ih, id_, ip in [(0, 0, 0), (0, 45, 90), (1, 2, 3), (45, 10, 179), (89, 0, 17), (30, 60, 5)]:
        k = cell[(ih, id_, ip)]
        flat = ip + 180 * id_ + 180 * 90 * ih
        for ch in range(3):
            (stored,) = struct.unpack_from("<d", blob, 12 + 8 * (ch * N + flat))
            assert s.values[k, ch] == stored * SCALE[ch]
    # Cell centres: the non-linear theta_h inverse, linear theta_d and phi_d.
    th, td, pd = _ref_half_diff(wi, wo)
    ch_h, ch_d, ch_p = _ref_centre(ith, itd, ipd)
    assert_allclose(th, ch_h, atol=1e-9)  # acos near theta_h = 0 keeps ~1e-9 rad
    assert_allclose(td, ch_d, atol=1e-9)
    assert_allclose(np.where(pd < 0, pd + np.pi, pd), ch_p, atol=1e-9)


def test_reader_drops_invalid_and_below_horizon_cells(synthetic, all_samples, ref_grid):
    _, raw = synthetic
    valid = np.all(raw.reshape(3, N) >= 0, axis=0)
    _, _, above = ref_grid
    assert len(all_samples) == np.sum(valid & above)
    assert all_samples.meta.n_dropped == N - np.sum(valid & above)
    assert all_samples.meta.format == "merl"
    assert dict(all_samples.meta.notes)["invalid"] == str(np.sum(~valid))
    assert np.all(np.asarray(all_samples.values) >= 0)


def test_stride_and_random_subset(synthetic):
    path, raw = synthetic
    valid = np.all(raw.reshape(3, N) >= 0, axis=0)
    s7 = brdffit.load(path, stride=7)
    idx = np.arange(0, N, 7)
    ith, itd, ipd = np.unravel_index(idx, (90, 90, 180))
    wi, wo = _ref_dirs(*_ref_centre(ith, itd, ipd))
    expect = valid[idx] & (wi[:, 2] > 0) & (wo[:, 2] > 0)
    assert len(s7) == expect.sum()
    assert_allclose(np.asarray(s7.wi), wi[expect], atol=1e-12)
    a = brdffit.load(path, stride=7, n=500, seed=1)
    b = brdffit.load(path, stride=7, n=500, seed=1)
    c = brdffit.load(path, stride=7, n=500, seed=2)
    assert len(a) == 500
    assert np.array_equal(np.asarray(a.values), np.asarray(b.values))
    assert not np.array_equal(np.asarray(a.values), np.asarray(c.values))
    with pytest.raises(ValueError, match="n="):
        brdffit.load(path, stride=7, n=int(expect.sum()) + 1)
    with pytest.raises(ValueError, match="stride"):
        brdffit.load(path, stride=0)


def test_write_then_read_round_trip(tmp_path, synthetic):
    path, raw = synthetic
    table = brdffit.read_merl(path)
    out = tmp_path / "copy.binary"
    brdffit.save(MerlTable(table), out)
    assert out.stat().st_size == FILE_BYTES
    raw2 = np.frombuffer(out.read_bytes()[12:], "<f8")
    # (raw * s) / s is raw up to one rounding each way: 2 ulp.
    assert_allclose(raw2, raw, rtol=4.5e-16)
    assert np.array_equal(raw2 < 0, raw < 0)
    assert_allclose(brdffit.read_merl(out), table, rtol=4.5e-16)  # 2 ulp, as above


def test_model_file_layout_and_horizon_cells(model_file, model, ref_grid):
    blob = model_file.read_bytes()
    assert len(blob) == FILE_BYTES
    assert struct.unpack_from("<3i", blob, 0) == (90, 90, 180)
    raw = np.frombuffer(blob[12:], "<f8").reshape(3, N)
    wi, wo, above = ref_grid
    assert np.all(raw[:, ~above] == -1.0)
    assert np.all(raw[:, above] >= 0)
    # A few valid cells: stored value * scale is the model at the cell centre.
    pick = np.flatnonzero(above)[::100_003]
    f = np.asarray(model(jnp.asarray(wi[pick]), jnp.asarray(wo[pick])))
    assert_allclose(raw[:, pick].T * SCALE, f, rtol=1e-12)  # centre dirs from two code paths


def test_merl_table_matches_model_within_cell_quantisation(model_file, model):
    table = brdffit.load(model_file, table=True)
    assert isinstance(table, MerlTable)
    rng = np.random.default_rng(0)
    n = 400
    t = np.deg2rad(rng.uniform(0, 80, (2, n)))
    p = rng.uniform(-np.pi, np.pi, (2, n))
    wi = np.stack([np.sin(t[0]) * np.cos(p[0]), np.sin(t[0]) * np.sin(p[0]), np.cos(t[0])], -1)
    wo = np.stack([np.sin(t[1]) * np.cos(p[1]), np.sin(t[1]) * np.sin(p[1]), np.cos(t[1])], -1)
    got = np.asarray(eqx.filter_jit(table)(jnp.asarray(wi), jnp.asarray(wo)))
    assert_finite(got)

    x = np.stack(_ref_half_diff(wi, wo), -1)
    x[:, 2] = np.where(x[:, 2] < 0, x[:, 2] + np.pi, x[:, 2])  # reciprocity fold
    idx = _ref_index(*x.T)
    c = np.stack(_ref_centre(*idx), -1)
    cwi, cwo = _ref_dirs(*c.T)
    centre_above = (cwi[:, 2] > 0) & (cwo[:, 2] > 0)
    # Below-horizon cell centres are written invalid: the table gives 0 there.
    assert np.all(got[~centre_above] == 0)
    # (a) Exactly the model at the snapped cell centre (isotropy: phi_h = 0).
    f_centre = np.asarray(model(jnp.asarray(cwi), jnp.asarray(cwo)))
    ok = centre_above
    assert ok.sum() > 300
    assert_allclose(got[ok], f_centre[ok], rtol=1e-12)  # scale round trip and centre dirs

    # (b) Within the quantisation error of the model at the true directions:
    # |g(x) - g(c)| <= sum_k max_cell |dg/dx_k| |x_k - c_k| (mean value theorem), with g the
    # model in (theta_h, theta_d, phi_d). The cell max of |dg/dx_k| is estimated from its 8
    # corners and centre and doubled to cover an interior maximum. Cells that straddle the
    # horizon are excluded: the model jumps to 0 there.
    def g(y):
        a, b = brdffit.half_diff_to_dirs(y[0], 0.0, y[1], y[2])
        return model(a, b)

    jac = jax.jit(jax.vmap(jax.jacfwd(g)))
    lo = np.stack(
        [(idx[0] / 90) ** 2 * np.pi / 2, idx[1] / 90 * np.pi / 2, idx[2] / 180 * np.pi], -1
    )
    hi = np.stack(
        [
            ((idx[0] + 1) / 90) ** 2 * np.pi / 2,
            (idx[1] + 1) / 90 * np.pi / 2,
            (idx[2] + 1) / 180 * np.pi,
        ],
        -1,
    )
    corners = [c] + [
        np.where(np.array([(k >> j) & 1 for j in range(3)], bool), hi, lo) for k in range(8)
    ]
    grad_max = np.zeros((n, 3, 3))
    straddles = ~ok
    for y in corners:
        a, b = _ref_dirs(*y.T)
        straddles |= (a[:, 2] <= 0) | (b[:, 2] <= 0)
        grad_max = np.maximum(grad_max, np.abs(np.asarray(jac(jnp.asarray(y)))))
    bound = 2.0 * np.einsum("nck,nk->nc", grad_max, np.abs(x - c))
    f_true = np.asarray(model(jnp.asarray(wi), jnp.asarray(wo)))
    keep = ~straddles
    assert keep.sum() > 250
    err = np.abs(got - f_true)[keep]
    assert np.all(err <= bound[keep] + 1e-12), np.max(err - bound[keep])
    # The bound is not vacuous: it is a small fraction of the value.
    assert np.median(bound[keep] / f_true[keep]) < 0.05


# -- MerlTable ------------------------------------------------------------------------------
def test_merl_table_at_the_pole_and_below_the_horizon(synthetic):
    path, raw = synthetic
    table = brdffit.load(path, table=True)
    z = jnp.array([0.0, 0.0, 1.0])
    f = table(z, z)
    # wi = wo = +z: theta_h = theta_d = 0 and atan2(0, 0) = 0: flat cell 0.
    r = raw.reshape(3, N)[:, 0] * SCALE
    expect = r if np.all(r >= 0) else np.zeros(3)
    assert np.array_equal(np.asarray(f), expect)
    grad = jax.grad(lambda w: jnp.sum(table(w, z)))(z)
    assert_finite(grad)
    below = jnp.array([0.6, 0.0, -0.8])
    assert np.all(np.asarray(table(below, z)) == 0)
    assert np.all(np.asarray(table(z, below)) == 0)


def test_merl_table_invalid_cells_are_zero(synthetic):
    path, raw = synthetic
    table = brdffit.load(path, table=True)
    bad = np.flatnonzero(np.any(raw.reshape(3, N) < 0, axis=0))
    ith, itd, ipd = np.unravel_index(bad[:50], (90, 90, 180))
    wi, wo = _ref_dirs(*_ref_centre(ith, itd, ipd))
    up = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    assert up.sum() > 10
    assert np.all(np.asarray(table(jnp.asarray(wi[up]), jnp.asarray(wo[up]))) == 0)


def test_merl_table_batches_jit_and_vmap(model_file):
    table = brdffit.load(model_file, table=True)
    w = brdffit.spherical_to_dir(jnp.linspace(0.1, 1.2, 10), jnp.linspace(-3, 3, 10))
    wi, wo = w.reshape(2, 5, 3), w[::-1].reshape(2, 5, 3)
    eager = table(wi, wo)
    assert eager.shape == (2, 5, 3)
    assert np.array_equal(np.asarray(eqx.filter_jit(table)(wi, wo)), np.asarray(eager))
    assert np.array_equal(np.asarray(jax.vmap(table)(wi, wo)), np.asarray(eager))
    assert table(wi.astype(jnp.float32), wo.astype(jnp.float32)).dtype == jnp.float32
    with pytest.raises(ValueError, match="shape"):
        MerlTable(np.zeros((3, 90, 90, 90)))


# -- bad files -------------------------------------------------------------------------------
def _error(path) -> FormatError:
    with pytest.raises(FormatError) as info:
        brdffit.load(path)
    assert os.fspath(path) in str(info.value)
    assert "byte" in str(info.value)
    return info.value


def test_truncated_file(tmp_path):
    p = tmp_path / "short.binary"
    _write_raw(p, np.zeros(1000))
    err = _error(p)
    assert err.offset == 12 + 8000
    assert "truncated" in str(err)
    p.write_bytes(b"\x5a\x00")
    assert _error(p).offset == 2


def test_wrong_dims(tmp_path):
    p = tmp_path / "dims.binary"
    _write_raw(p, np.zeros(3 * N), dims=(90, 90, 360))
    err = _error(p)
    assert err.offset == 8
    assert "(90, 90, 360)" in str(err)
    _write_raw(p, np.zeros(3 * N), dims=(180, 90, 90))  # same product, wrong order
    assert _error(p).offset == 0


def test_nan_and_trailing_bytes(tmp_path, synthetic):
    _, raw = synthetic
    p = tmp_path / "nan.binary"
    bad = raw.copy()
    bad[N + 12345] = np.nan
    _write_raw(p, bad)
    assert _error(p).offset == 12 + 8 * (N + 12345)
    _write_raw(p, np.r_[raw, 0.0])
    assert _error(p).offset == FILE_BYTES


# ---------------------------------------------------------------- solid-angle weights


def test_cell_measure_integrates_over_direction_pairs():
    # Sum over the cells above the horizon of Omega g(centre) against the integral over
    # both hemispheres, by hand: int int 1 = (2 pi)^2, int int cos_i cos_o = pi^2,
    # int int cos_i^2 cos_o^2 = (2 pi / 3)^2
    omega = bf.merl.cell_solid_angle()
    keep = bf.merl.above_horizon()
    wi, wo = bf.merl.cell_centre_dirs()
    ci, co = wi[keep, 2].astype(np.float64), wo[keep, 2].astype(np.float64)
    w = omega[keep]
    # the cells cut by the horizon count whole or not at all: 1-2 % of the measure
    assert_allclose(w.sum(), 4 * np.pi**2, rtol=2e-2)
    assert_allclose(np.sum(w * ci * co), np.pi**2, rtol=2e-3)
    assert_allclose(np.sum(w * (ci * co) ** 2), (2 * np.pi / 3) ** 2, rtol=2e-3)
    # every cell of the grid, horizon or not: the (h, d) domain has measure 8 pi^2 exactly
    assert_allclose(omega.sum(), 8 * np.pi**2, rtol=1e-12)


def test_cell_measure_against_a_hand_value():
    # cell (i_h, i_d, i_phi) = (0, 0, 0): theta_h in [0, (1/90)^2 pi/2], theta_d in
    # [0, pi/180], phi_d in [0, pi/180]
    h1, d1 = (1 / 90) ** 2 * np.pi / 2, np.pi / 180
    want = 16 * np.pi * (1 - np.cos(h1)) * 0.5 * np.sin(d1) ** 2 * (np.pi / 180)
    assert_allclose(bf.merl.cell_solid_angle([0]), [want], rtol=1e-13)
    # the last theta_h cell against the first at the same theta_d and phi_d
    first, last = bf.merl.cell_solid_angle([0, 89 * 90 * 180])
    want = (np.cos((89 / 90) ** 2 * np.pi / 2) - np.cos(np.pi / 2)) / (1 - np.cos(h1))
    assert_allclose(last / first, want, rtol=1e-12)


def test_loaded_samples_carry_the_square_root_of_the_cell_measure(tmp_path):
    path = tmp_path / "t.binary"
    bf.save(bf.Lambert(kd=0.5), path)
    s = bf.load(path, n=5000, seed=3)
    index = np.asarray(bf.merl.dirs_to_index(s.wi, s.wo))
    omega = bf.merl.cell_solid_angle(index)
    assert_allclose(np.asarray(s.weight) ** 2, omega / omega.mean(), rtol=1e-12)
    assert bf.load(path, n=5000, seed=3, weights="none").weight is None
    with pytest.raises(ValueError, match="weights"):
        bf.load(path, weights="cosine")
