"""RGL-EPFL ``.bsdf``: RglTable against REFERENCE §9.1 known answers, a numpy transcription, errors.

The anchor is the REFERENCE's Mitsuba 3 values for ``cc_ibiza_sunset_rgb.bsdf``.
A second, plain numpy transcription of the §9.1 steps (``_ref_*``: its own parser,
whole-slice blending, ``arccos`` angles) checks many more pairs. Malformed files
are built from the real file by a small test-side writer and header walker.

Reciprocity is *not* expected: the table is measured per viewing direction and
brdffit conditions on the viewer (``wo``), as Mitsuba and pbrt do; swapping the
roles changes ``f`` by several per cent (tested, so that the convention is pinned).
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_allclose, assert_finite
from hypothesis import HealthCheck, given, settings, strategies as st

import brdffit
from brdffit import FormatError, RglTable, Samples

DATA = Path(__file__).parent / "data" / "cc_ibiza_sunset_rgb.bsdf"
RAW = DATA.read_bytes()

# REFERENCE §9.1: conditioned direction a, other direction b, (theta, phi) in degrees;
# values are linear-sRGB f cos(theta_b) (Mitsuba 3.9.1 scalar_rgb)
KNOWN = [
    ((33, 27), (51, 214), (0.19037, 0.06394, 0.03655)),
    ((17, -40), (23, 128), (0.99992, 0.39985, 0.59060)),
    ((61, 75), (48, -110), (0.63555, 0.28861, 0.07917)),
]


def _dir(theta_deg, phi_deg):
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])


@pytest.fixture(scope="module")
def table():
    return brdffit.load(DATA, table=True)


# -- known answers --------------------------------------------------------------------------------
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_known_answers_conditioned_on_the_viewer(table, dtype):
    """brdffit ``wo`` is the table's conditioned direction ``a``; ``f cos theta_i`` is the value."""
    for a, b, want in KNOWN:
        wo, wi = _dir(*a).astype(dtype), _dir(*b).astype(dtype)
        f = table(wi, wo)
        assert f.dtype == dtype and f.shape == (3,)
        # the REFERENCE gives five significant figures
        assert_allclose(np.asarray(f, np.float64) * wi[2], want, rtol=1e-4)


def test_the_conditioning_is_pinned(table):
    """Swapped roles miss the known answers by more than 1 % (the table is not reciprocal)."""
    for a, b, want in KNOWN:
        swapped = np.asarray(table(_dir(*a), _dir(*b))) * _dir(*a)[2]
        assert_finite(swapped)
        assert np.max(np.abs(swapped / np.asarray(want) - 1)) > 1e-2


# -- an independent numpy transcription of REFERENCE §9.1 ---------------------------------------
_REF_DTYPES = {1: "u1", 2: "i1", 3: "<u2", 4: "<i2", 5: "<u4", 6: "<i4", 7: "<u8", 8: "<i8"}
_REF_DTYPES.update({9: "<f2", 10: "<f4", 11: "<f8"})


def _ref_entries(raw):
    """Walk the field table: name -> entry, dtype_at, offset_at, shape_at, code, offset, shape."""
    (n,) = struct.unpack("<I", raw[14:18])
    pos, out = 18, {}
    for _ in range(n):
        e = {"entry": pos}
        (ln,) = struct.unpack("<H", raw[pos : pos + 2])
        name = raw[pos + 2 : pos + 2 + ln].decode()
        pos += 2 + ln
        (ndim,) = struct.unpack("<H", raw[pos : pos + 2])
        e["dtype_at"], e["offset_at"], e["shape_at"] = pos + 2, pos + 3, pos + 11
        e["code"] = raw[pos + 2]
        (e["offset"],) = struct.unpack("<Q", raw[pos + 3 : pos + 11])
        e["shape"] = struct.unpack(f"<{ndim}Q", raw[pos + 11 : pos + 11 + 8 * ndim])
        pos += 11 + 8 * ndim
        out[name] = e
    return out


def _ref_fields(raw):
    out = {}
    for name, e in _ref_entries(raw).items():
        dt = np.dtype(_REF_DTYPES[e["code"]])
        count = int(np.prod(e["shape"]))
        out[name] = np.frombuffer(raw[e["offset"] : e["offset"] + dt.itemsize * count], dt)
        out[name] = out[name].reshape(e["shape"]).astype(np.float64)
    return out


def _ref_weights(grid, x):
    """[(index, weight)] of linear interpolation in a parameter grid, weights clamped."""
    if len(grid) == 1:
        return [(0, 1.0)]
    i = 0
    while i + 1 < len(grid) - 1 and grid[i + 1] <= x:
        i += 1
    w = min(max((x - grid[i]) / (grid[i + 1] - grid[i]), 0.0), 1.0)
    return [(i, 1 - w), (i + 1, w)]


def _ref_bilinear(g, u1, u2):
    ny, nx = g.shape
    px, py = u1 * (nx - 1), u2 * (ny - 1)
    ox, oy = min(int(np.floor(px)), nx - 2), min(int(np.floor(py)), ny - 2)
    x, y = px - ox, py - oy
    return (
        (1 - x) * (1 - y) * g[oy, ox]
        + x * (1 - y) * g[oy, ox + 1]
        + (1 - x) * y * g[oy + 1, ox]
        + x * y * g[oy + 1, ox + 1]
    )


class _Ref:
    """REFERENCE §9.1 evaluation of ``f cos theta_b`` conditioned on ``a``, one pair at a time."""

    def __init__(self, raw):
        F = _ref_fields(raw)
        self.F = F
        P, T, ny, nx = F["vndf"].shape
        self.d = np.empty_like(F["vndf"])
        self.C = np.empty_like(F["vndf"])
        self.M = np.empty((P, T, ny))
        for p in range(P):
            for t in range(T):
                d = F["vndf"][p, t]
                C = np.zeros((ny, nx))
                for j in range(1, nx):  # trapezoid along u1, cell units
                    C[:, j] = C[:, j - 1] + 0.5 * (d[:, j - 1] + d[:, j])
                M = np.zeros(ny)
                for k in range(1, ny):  # trapezoid over the row totals
                    M[k] = M[k - 1] + 0.5 * (C[k - 1, -1] + C[k, -1])
                tot = M[-1]
                self.d[p, t], self.C[p, t], self.M[p, t] = d / tot, C / tot, M / tot

    def value(self, a, b):
        F = self.F
        m = (a + b) / np.linalg.norm(a + b)
        th_a, ph_a = np.arccos(a[2]), np.arctan2(a[1], a[0])
        th_m, ph_m = np.arccos(m[2]), np.arctan2(m[1], m[0])
        u_a = (np.sqrt(2 * th_a / np.pi), (ph_a + np.pi) / (2 * np.pi))
        v = (ph_m - ph_a + np.pi) / (2 * np.pi)
        u_m = (np.sqrt(2 * th_m / np.pi), v - np.floor(v))
        slices = [
            (p, t, wp * wt)
            for p, wp in _ref_weights(F["phi_i"], ph_a)
            for t, wt in _ref_weights(F["theta_i"], th_a)
        ]
        d = sum(w * self.d[p, t] for p, t, w in slices)  # whole slices blended
        C = sum(w * self.C[p, t] for p, t, w in slices)
        M = sum(w * self.M[p, t] for p, t, w in slices)
        ny, nx = d.shape
        px, py = u_m[0] * (nx - 1), u_m[1] * (ny - 1)
        ox, oy = min(int(px), nx - 2), min(int(py), ny - 2)
        x, y = px - ox, py - oy
        c0 = (1 - y) * d[oy, ox] + y * d[oy + 1, ox]
        c1 = (1 - y) * d[oy, ox + 1] + y * d[oy + 1, ox + 1]
        R0, R1 = C[oy, -1], C[oy + 1, -1]
        s1 = (x * (c0 + x * (c1 - c0) / 2) + (1 - y) * C[oy, ox] + y * C[oy + 1, ox]) / (
            (1 - y) * R0 + y * R1
        )
        s2 = y * (R0 + y * (R1 - R0) / 2) + M[oy]
        rgb = np.array(
            [
                sum(w * _ref_bilinear(F["rgb"][p, t, c], s1, s2) for p, t, w in slices)
                for c in range(3)
            ]
        )
        rgb = np.maximum(rgb, 0)
        return rgb * _ref_bilinear(F["ndf"], *u_m) / (4 * _ref_bilinear(F["sigma"], *u_a))


def test_against_a_numpy_transcription(table):
    ref = _Ref(RAW)
    rng = np.random.default_rng(7)
    th = rng.uniform(0.02, 1.5, (200, 2))
    ph = rng.uniform(-np.pi, np.pi, (200, 2))
    wi = np.stack([np.sin(th[:, 0]) * np.cos(ph[:, 0]), np.sin(th[:, 0]) * np.sin(ph[:, 0])], -1)
    wi = np.concatenate([wi, np.cos(th[:, :1])], -1)
    wo = np.stack([np.sin(th[:, 1]) * np.cos(ph[:, 1]), np.sin(th[:, 1]) * np.sin(ph[:, 1])], -1)
    wo = np.concatenate([wo, np.cos(th[:, 1:])], -1)
    want = np.array([ref.value(o, i) / i[2] for i, o in zip(wi, wo)])
    got = np.asarray(table(wi, wo))
    # red is lit almost everywhere; blue is often clipped to 0 (the film is orange)
    assert np.mean(want[:, 0] > 0) > 0.9 and np.any(want[:, 2] == 0)
    # arccos here, 2 asin in the module: a few ulp apart in the angles
    assert_allclose(got, want, rtol=1e-9)
    for a, b, v in KNOWN:  # the transcription itself meets the known answers
        assert_allclose(ref.value(_dir(*a), _dir(*b)), v, rtol=1e-4)


# -- synthetic tables: the factors one by one ----------------------------------------------------
def _flat(rgb=(0.2, 0.4, 0.6), ndf=3.0, sigma=0.5, **kw):
    theta = np.array([0.0, 0.7, np.pi / 2])
    return RglTable(
        theta,
        np.array([0.0]),
        np.full((2, 8), ndf),
        np.full((2, 8), sigma),
        np.ones((1, 3, 16, 16)),
        np.broadcast_to(np.asarray(rgb)[:, None, None], (1, 3, 3, 4, 4)),
        **kw,
    )


def test_constant_table_is_rgb_ndf_over_four_sigma_over_cos():
    wi, wo = _dir(50, 10), _dir(20, 200)
    f = _flat()(wi, wo)
    assert_allclose(f, np.array([0.2, 0.4, 0.6]) * 3.0 / (4 * 0.5) / wi[2], rtol=1e-12)
    g = _flat(jacobian=False)(wi, wo)
    assert_allclose(g, np.array([0.2, 0.4, 0.6]) / wi[2], rtol=1e-12)


def test_negative_rgb_clipped_unless_asked():
    wi, wo = _dir(30, 0), _dir(30, 180)
    assert_allclose(_flat(rgb=(-0.1, 0.3, 0.0))(wi, wo)[0], 0.0)
    kept = _flat(rgb=(-0.1, 0.3, 0.0), clip=False)(wi, wo)
    assert_allclose(kept[0], -0.1 * 3.0 / 2.0 / wi[2], rtol=1e-12)


def test_constructor_rejects_bad_arrays():
    good = dict(
        theta_i=[0.0, 1.0],
        phi_i=[0.0],
        ndf=np.ones((2, 4)),
        sigma=np.ones((2, 4)),
        vndf=np.ones((1, 2, 4, 4)),
        rgb=np.ones((1, 2, 3, 4, 4)),
    )
    RglTable(**good)
    for key, bad in [
        ("theta_i", [1.0, 0.0]),
        ("vndf", np.zeros((1, 2, 4, 4))),
        ("sigma", np.zeros((2, 4))),
        ("rgb", np.ones((1, 2, 4, 4, 4))),
        ("phi_i", [0.0, 1.0, 2.0]),
    ]:
        with pytest.raises(ValueError, match="RglTable"):
            RglTable(**{**good, key: bad})


# -- invariants, extremes, gradients -------------------------------------------------------------
EXTREMES = {
    "both at the normal": (_dir(0, 0), _dir(0, 0)),
    "viewer at the normal": (_dir(40, 10), _dir(0, 0)),
    "light at the normal": (_dir(0, 0), _dir(40, 10)),
    "mirror": (_dir(40, 0), _dir(40, 180)),
    "light grazing": (_dir(90, 0), _dir(30, 180)),
    "viewer grazing": (_dir(30, 0), _dir(90, 180)),
    "both nearly grazing": (_dir(89.99, 0), _dir(89.99, 180)),
    "wi = -wo": (_dir(30, 20), -_dir(30, 20)),
    "wi = -wo, horizon": (np.array([1.0, 0, 0]), np.array([-1.0, 0, 0])),
    "light below": (_dir(120, 0), _dir(30, 0)),
}


# the table as a jit argument (a pytree of arrays): values and jax.grad of the channel sum
# w.r.t. both directions (a NaN in any channel's gradient would reach the sum)
_value_and_grad = eqx.filter_jit(
    lambda t, wi, wo: (t(wi, wo), jax.grad(lambda a, b: jnp.sum(t(a, b)), argnums=(0, 1))(wi, wo))
)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_values_and_gradients_finite_at_the_extremes(table, dtype):
    for name, (wi, wo) in EXTREMES.items():
        wi, wo = jnp.asarray(wi, dtype), jnp.asarray(wo, dtype)
        val, grads = _value_and_grad(table, wi, wo)
        assert val.dtype == dtype and grads[0].dtype == dtype, name
        assert_finite(val, grads)
        assert np.all(np.asarray(val) >= 0), name
        if wi[2] <= 0 or wo[2] <= 0:
            assert np.all(np.asarray(val) == 0), name
    # a lit pair has a gradient (the test above would pass on a constant table)
    lit = jnp.asarray(_dir(35, 50), dtype), jnp.asarray(_dir(62, 190), dtype)
    _, (gi, go) = _value_and_grad(table, *lit)
    assert np.max(np.abs(np.asarray(gi))) > 0 and np.max(np.abs(np.asarray(go))) > 0


def test_forward_and_reverse_mode_agree_with_finite_differences(table):
    """1^T J v by jax.jvp, by jax.grad of the channel sum, and by central differences."""
    wi, wo = _dir(35, 50), _dir(62, 190)
    vi, vo = np.random.default_rng(2).normal(size=(2, 3))
    fwd = np.sum(np.asarray(jax.jvp(table, (wi, wo), (vi, vo))[1]))
    _, (gi, go) = _value_and_grad(table, jnp.asarray(wi), jnp.asarray(wo))
    rev = np.asarray(gi) @ vi + np.asarray(go) @ vo
    assert_allclose(fwd, rev, rtol=1e-12)
    h = 1e-6
    plus, minus = table(wi + h * vi, wo + h * vo), table(wi - h * vi, wo - h * vo)
    fd = np.sum(np.asarray(plus) - np.asarray(minus)) / (2 * h)
    # central differences: O(h^2) truncation on a smooth bilinear piece, O(eps/h) rounding
    assert_allclose(fwd, fd, rtol=1e-6)
    assert abs(fwd) > 1e-3


ANGLE = st.sampled_from([0.0, 1e-7, 0.3, 1.0, np.pi / 2 - 1e-7, np.pi / 2, np.pi / 2 + 1e-3, 2.5])
ANGLE = ANGLE | st.floats(0, np.pi)
AZIMUTH = st.sampled_from([0.0, np.pi, -np.pi, 1e-9]) | st.floats(-np.pi, np.pi)


@settings(
    max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(ti=ANGLE, pi_=AZIMUTH, to=ANGLE, po=AZIMUTH)
def test_positive_finite_and_zero_below_the_horizon(table, ti, pi_, to, po):
    wi = np.array([np.sin(ti) * np.cos(pi_), np.sin(ti) * np.sin(pi_), np.cos(ti)])
    wo = np.array([np.sin(to) * np.cos(po), np.sin(to) * np.sin(po), np.cos(to)])
    f = np.asarray(table(wi, wo))
    assert_finite(f)
    assert np.all(f >= 0)
    if wi[2] <= 0 or wo[2] <= 0:
        assert np.all(f == 0)


def test_not_reciprocal_but_close(table):
    """f(wi, wo) != f(wo, wi) (conditioned on wo), yet both describe the same material."""
    rng = np.random.default_rng(3)
    th = rng.uniform(0.1, 1.2, (200, 2))
    ph = rng.uniform(-np.pi, np.pi, (200, 2))
    wi = np.stack([np.sin(th[:, 0]) * np.cos(ph[:, 0]), np.sin(th[:, 0]) * np.sin(ph[:, 0])], -1)
    wo = np.stack([np.sin(th[:, 1]) * np.cos(ph[:, 1]), np.sin(th[:, 1]) * np.sin(ph[:, 1])], -1)
    wi = np.concatenate([wi, np.cos(th[:, :1])], -1)
    wo = np.concatenate([wo, np.cos(th[:, 1:])], -1)
    f, g = np.asarray(table(wi, wo)), np.asarray(table(wo, wi))
    assert_finite(f, g)
    # red and green: blue is clipped to 0 in much of this orange film's table
    f, g = f[:, :2], g[:, :2]
    lit = np.all(np.minimum(f, g) > 0, axis=-1)
    assert np.mean(lit) > 0.9
    rel = np.abs(f - g)[lit] / np.maximum(f, g)[lit]
    assert np.max(rel) > 1e-3  # not symmetric
    assert np.median(rel) < 0.2  # REFERENCE: up to ~20 %


def test_batched_broadcast_jit_and_vmap(table):
    rng = np.random.default_rng(0)
    wi = rng.normal(size=(4, 1, 3))
    wo = rng.normal(size=(1, 5, 3))
    wi /= np.linalg.norm(wi, axis=-1, keepdims=True)
    wo /= np.linalg.norm(wo, axis=-1, keepdims=True)
    f = table(wi, wo)
    assert f.shape == (4, 5, 3)
    wib, wob = np.broadcast_arrays(wi, wo)
    vm = jax.vmap(jax.vmap(table))(wib, wob)
    one = np.array([[np.asarray(table(wib[i, j], wob[i, j])) for j in range(5)] for i in range(4)])
    assert_allclose(vm, one, rtol=1e-12)
    assert_allclose(f, one, rtol=1e-12)
    assert table.channels == ("r", "g", "b")
    assert table.channels_first(wi, wo).shape == (3, 4, 5)


# -- load ----------------------------------------------------------------------------------------
def test_load_returns_samples_of_the_table(table):
    s = brdffit.load(DATA, n=3000, seed=5)
    assert isinstance(s, Samples) and len(s) == 3000 and s.channels == ("r", "g", "b")
    assert s.meta.format == "rgl" and s.meta.source == os.fspath(DATA)
    wi, wo, vals = np.asarray(s.wi), np.asarray(s.wo), np.asarray(s.values)
    assert_allclose(np.linalg.norm(wi, axis=-1), 1.0, rtol=1e-12)
    assert np.all(wi[:, 2] > 0) and np.all(wo[:, 2] > 0)
    # evaluated here, one pair at a time, against the values load returned
    want = np.array([np.asarray(table(a, b)) for a, b in zip(wi[:40], wo[:40])])
    assert_allclose(vals[:40], want, rtol=1e-12)
    assert np.all(vals >= 0) and np.any(vals > 0)


def test_load_is_uniform_in_solid_angle_and_reproducible():
    a = brdffit.load(DATA, n=3000, seed=11)
    b = brdffit.load(DATA, n=3000, seed=11)
    c = brdffit.load(DATA, n=3000, seed=12)
    assert_allclose(a.wi, b.wi, rtol=0)
    assert_allclose(a.values, b.values, rtol=0)
    assert not np.allclose(np.asarray(a.wi), np.asarray(c.wi))
    # uniform in solid angle: E[cos theta] = 1/2 (uniform in theta would give 2/pi); sd 0.005
    for w in (a.wi, a.wo):
        assert abs(float(np.mean(np.asarray(w)[:, 2])) - 0.5) < 0.025
        assert abs(float(np.mean(np.asarray(w)[:, 0]))) < 0.04  # no azimuthal bias; sd 0.01


def test_load_options():
    assert isinstance(brdffit.load(DATA, table=True), RglTable)
    assert isinstance(brdffit.read_rgl(DATA), RglTable)
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="n="):
            brdffit.load(DATA, n=bad)
    with pytest.raises(ValueError, match="not an option"):
        brdffit.load(DATA, stride=2)


# -- malformed files ----------------------------------------------------------------------------
ENTRIES = _ref_entries(RAW)


def _write(tmp_path, data, name="bad_rgb.bsdf"):
    p = tmp_path / name
    p.write_bytes(bytes(data))
    return p


def _raises(path, match=None) -> FormatError:
    with pytest.raises(FormatError, match=match) as info:
        brdffit.load(path, table=True)
    err = info.value
    assert os.fspath(path) in str(err) and "byte" in str(err)
    assert err.offset is not None and 0 <= err.offset <= max(os.path.getsize(path), 18)
    return err


def _pack(fields):
    """A tensor file of ``[(name, code, array)]``, data aligned to 8 bytes."""
    header = sum(2 + len(n) + 2 + 1 + 8 + 8 * a.ndim for n, _, a in fields)
    pos = -(-(18 + header) // 8) * 8
    head, blobs = bytearray(b"tensor_file\0\x01\x00" + struct.pack("<I", len(fields))), b""
    for name, code, arr in fields:
        head += struct.pack("<H", len(name)) + name.encode()
        head += struct.pack("<HBQ", arr.ndim, code, pos) + struct.pack(f"<{arr.ndim}Q", *arr.shape)
        blob = np.ascontiguousarray(arr, np.dtype(_REF_DTYPES[code])).tobytes()
        blob += b"\0" * (-len(blob) % 8)
        blobs += blob
        pos += len(blob)
    head += b"\0" * (-len(head) % 8)
    return bytes(head) + blobs


def _fields():
    """The real file's fields as ``[(name, code, array)]`` in file order."""
    out = []
    for name, e in ENTRIES.items():
        dt = np.dtype(_REF_DTYPES[e["code"]])
        n = int(np.prod(e["shape"]))
        arr = np.frombuffer(RAW, dt, n, e["offset"]).reshape(e["shape"])
        out.append((name, e["code"], arr))
    return out


def test_the_test_writer_round_trips(tmp_path, table):
    """A file rebuilt by _pack reads back to the same table (so the bad files below differ only
    where they are made to)."""
    t2 = brdffit.load(_write(tmp_path, _pack(_fields()), "same_rgb.bsdf"), table=True)
    wi, wo = _dir(33, 27), _dir(51, 214)
    assert_allclose(t2(wi, wo), table(wi, wo), rtol=1e-14)


def test_truncations_anywhere(tmp_path):
    hdr = max(e["shape_at"] + 8 * len(e["shape"]) for e in ENTRIES.values())
    cuts = {0, 1, 11, 12, 13, 14, 17, 18, 19, 20, 25, hdr - 1, hdr, hdr + 1, len(RAW) - 1}
    cuts |= {e[k] + j for e in ENTRIES.values() for k in ("dtype_at", "offset_at") for j in (0, 1)}
    cuts |= set(np.linspace(0, len(RAW) - 1, 40).astype(int).tolist())
    for cut in sorted(cuts):
        err = _raises(_write(tmp_path, RAW[:cut]))
        # a short header names its end; a short table or data names a byte before the cut
        assert err.offset == cut if cut < 18 else err.offset <= cut, (cut, str(err))


def test_bad_magic_and_version(tmp_path):
    data = bytearray(RAW)
    data[3] ^= 0x20
    assert _raises(_write(tmp_path, data), "magic").offset == 3
    data = bytearray(RAW)
    data[12] = 2
    assert _raises(_write(tmp_path, data), "version").offset == 12
    assert _raises(_write(tmp_path, b"PK\x03\x04" + RAW[4:]), "magic").offset == 0


@pytest.mark.parametrize("code", [0, 12, 255])
def test_bad_dtype_code(tmp_path, code):
    data = bytearray(RAW)
    data[ENTRIES["vndf"]["dtype_at"]] = code
    err = _raises(_write(tmp_path, data), "dtype code")
    assert err.offset == ENTRIES["vndf"]["dtype_at"]


def test_integer_dtype_where_floats_belong(tmp_path):
    data = bytearray(RAW)
    data[ENTRIES["ndf"]["dtype_at"]] = 6  # i32: same item size, so the extent still fits
    err = _raises(_write(tmp_path, data), "floating point")
    assert err.offset == ENTRIES["ndf"]["dtype_at"]


def test_extents_beyond_the_file(tmp_path):
    e = ENTRIES["vndf"]
    data = bytearray(RAW)
    data[e["offset_at"] : e["offset_at"] + 8] = struct.pack("<Q", len(RAW) - 10)
    assert _raises(_write(tmp_path, data), "past the end").offset == e["offset_at"]
    data = bytearray(RAW)
    data[e["offset_at"] : e["offset_at"] + 8] = struct.pack("<Q", 2**64 - 1)
    assert _raises(_write(tmp_path, data), "past the end").offset == e["offset_at"]
    e = ENTRIES["rgb"]
    data = bytearray(RAW)
    data[e["shape_at"] : e["shape_at"] + 8] = struct.pack("<Q", 2**40)  # a huge leading size
    assert _raises(_write(tmp_path, data), "past the end").offset == e["offset_at"]


def test_huge_shape_product_regression(tmp_path):
    """300 sizes of 2^64 - 1: once a 5800-digit byte count that could not be printed."""
    raw = b"tensor_file\0\x01\x00" + struct.pack("<I", 1)
    raw += struct.pack("<H", 1) + b"x" + struct.pack("<HBQ", 300, 1, 0)
    raw += struct.pack("<300Q", *[2**64 - 1] * 300)
    err = _raises(_write(tmp_path, raw), "past the end")
    assert err.offset == 18 + 2 + 1 + 3 and len(str(err)) < 400


def _replace(name, arr, code=None):
    return [(n, code or c, arr if n == name else a) for n, c, a in _fields()]


@pytest.mark.parametrize(
    "name,shape",
    [
        ("rgb", (1, 8, 4, 32, 32)),
        ("rgb", (1, 8, 3, 32)),
        ("vndf", (1, 7, 128, 128)),
        ("vndf", (1, 8, 128, 1)),
        ("ndf", (256,)),
        ("sigma", (1, 128)),
        ("jacobian", (2,)),
        ("theta_i", (2, 4)),
    ],
)
def test_wrong_shapes(tmp_path, name, shape):
    arr = np.ones(shape)
    fields = [(n, c, arr if n == name else a) for n, c, a in _fields()]
    raw = _pack(fields)
    err = _raises(_write(tmp_path, raw), "shape")
    assert err.offset == _ref_entries(raw)[name]["shape_at"]


def test_missing_field(tmp_path):
    raw = _pack([f for f in _fields() if f[0] != "sigma"])
    err = _raises(_write(tmp_path, raw), "no field 'sigma'")
    assert err.offset == 14


def test_spectral_and_anisotropic_files_are_unsupported(tmp_path):
    fields = [("spectra" if n == "rgb" else n, c, a) for n, c, a in _fields()]
    fields.append(("wavelengths", 10, np.linspace(360, 830, 3).astype(np.float32)))
    raw = _pack(fields)
    err = _raises(_write(tmp_path, raw), "spectral .* not supported")
    assert err.offset == _ref_entries(raw)["spectra"]["entry"]
    raw = _pack(_replace("phi_i", np.array([0.0, 1.0, 2.0, 3.0], np.float32)))
    err = _raises(_write(tmp_path, raw), "anisotropic .* not supported")
    assert err.offset == _ref_entries(raw)["phi_i"]["shape_at"]


@pytest.mark.parametrize(
    "name,index,value,match",
    [
        ("vndf", 1000, np.nan, "non-finite"),
        ("rgb", 7, np.inf, "non-finite"),
        ("sigma", 3, -np.inf, "non-finite"),
        ("theta_i", 4, 0.6, "strictly increasing"),
        ("theta_i", 7, 2.0, "outside"),
        ("sigma", 5, 0.0, "not positive"),
        ("vndf", 17, -1.0, "negative"),
        ("ndf", 2, -1e-3, "negative"),
    ],
)
def test_bad_values_name_their_byte(tmp_path, name, index, value, match):
    e = ENTRIES[name]
    data = bytearray(RAW)
    at = e["offset"] + 4 * index  # all float fields are f32
    data[at : at + 4] = struct.pack("<f", value)
    assert _raises(_write(tmp_path, data), match).offset == at


def test_a_vndf_slice_without_mass(tmp_path):
    vndf = np.frombuffer(RAW, "<f4", 8 * 128 * 128, ENTRIES["vndf"]["offset"]).copy()
    vndf = vndf.reshape(1, 8, 128, 128)
    vndf[0, 3] = 0
    raw = _pack(_replace("vndf", vndf))
    err = _raises(_write(tmp_path, raw), "no mass")
    assert err.offset == _ref_entries(raw)["vndf"]["offset"] + 4 * 3 * 128 * 128


# -- fuzz (in the style of test_io_fuzz.py) -------------------------------------------------------
HEADER_END = max(e["shape_at"] + 8 * len(e["shape"]) for e in ENTRIES.values())
TOKENS = [b"\x00", b"\xff", b"\xff\xff\xff\xff", b"\x00\x00\xc0\x7f", b"\x00\x00\x80\xff", b"\x01"]


@st.composite
def mutated(draw, max_edits: int = 4):
    data = bytearray(RAW)
    for _ in range(draw(st.integers(1, max_edits))):
        op = draw(st.sampled_from(["delete", "insert", "flip", "truncate", "overwrite"]))
        # half the edits land in the header and field table, where parsers break
        pos = draw(st.integers(0, HEADER_END) | st.integers(0, len(data)))
        if op == "delete":
            del data[pos : pos + draw(st.integers(1, 12))]
        elif op == "insert":
            data[pos:pos] = draw(st.sampled_from(TOKENS) | st.binary(min_size=1, max_size=6))
        elif op == "flip" and pos < len(data):
            data[pos] ^= 1 << draw(st.integers(0, 7))
        elif op == "overwrite":
            blob = draw(st.sampled_from(TOKENS) | st.binary(min_size=1, max_size=8))
            data[pos : pos + len(blob)] = blob
        elif op == "truncate":
            del data[pos:]
    return bytes(data)


@settings(
    max_examples=100,
    deadline=None,
    suppress_health_check=[
        HealthCheck.function_scoped_fixture,
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
    ],
)
@given(data=mutated())
def test_rgl_fuzz(tmp_path, data):
    p = _write(tmp_path, data, "fuzz_rgb.bsdf")
    try:
        tab = brdffit.load(p, table=True)
    except FormatError as err:
        assert os.fspath(p) in str(err) and "byte" in str(err)
        assert err.offset is not None
        return
    assert isinstance(tab, RglTable)  # accepted: a table that evaluates to finite values
    f = np.asarray(tab(_dir(33, 27), _dir(51, 214)))
    assert f.shape == (3,)
    assert_finite(f)
