"""The models: physics invariants, golden values, shapes, dtypes and transformations.

Golden values are worked out here from REFERENCE §2 with ``math`` scalars.
"""

from __future__ import annotations

import math

import hypothesis.strategies as st
import jax
import jax.extend
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_allclose, assert_finite, hemisphere_grid
from hypothesis import given, settings

import brdffit as bf

RGB_KD = np.array([0.1, 0.3, 0.5])
RGB_KS = np.array([0.6, 0.4, 0.2])
RGB_ETA = np.array([1.4, 2.0, 8.0])

# The zoo: every model and every option, with per-channel (RGB) parameters.
ZOO = {
    "lambert": lambda: bf.Lambert(RGB_KD),
    "phong": lambda: bf.Phong(RGB_KD, RGB_KS, 30.0),
    "blinn-phong": lambda: bf.BlinnPhong(RGB_KD, RGB_KS, 30.0),
    "ct-beckmann-dielectric": lambda: bf.CookTorrance(RGB_KD, RGB_KS, 0.3, RGB_ETA),
    "ct-beckmann-schlick": lambda: bf.CookTorrance(RGB_KD, RGB_KS, 0.3, RGB_ETA, fresnel="schlick"),
    "ct-phong-dielectric": lambda: bf.CookTorrance(
        RGB_KD, RGB_KS, 0.3, RGB_ETA, distribution="phong"
    ),
    "ct-phong-schlick": lambda: bf.CookTorrance(
        RGB_KD, RGB_KS, 0.3, RGB_ETA, distribution="phong", fresnel="schlick"
    ),
    "ct-coupled": lambda: bf.CookTorrance.coupled(RGB_KS, 0.3, RGB_ETA),
}


def sph(theta_deg: float, phi_deg: float) -> np.ndarray:
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


@jax.jit
def evaluate(model, wi, wo):
    """``model(wi, wo)`` under jit; compiled once per model structure and input shape."""
    return model(wi, wo)


@pytest.fixture(scope="module")
def jitted():
    """One jitted evaluator per zoo entry."""
    return {name: jax.tree_util.Partial(evaluate, make()) for name, make in ZOO.items()}


# ---------------------------------------------------------------- reciprocity

_angle = st.floats(0.0, 89.0, allow_nan=False)
_azimuth = st.floats(0.0, 360.0, allow_nan=False)


@pytest.mark.parametrize("name", list(ZOO))
@settings(max_examples=40, deadline=None)
@given(ti=_angle, pi_=_azimuth, to=_angle, po=_azimuth)
def test_reciprocity(jitted, name, ti, pi_, to, po):
    f = jitted[name]
    wi, wo = sph(ti, pi_), sph(to, po)
    a, b = f(wi, wo), f(wo, wi)
    # rtol: the two orders round differently (a few ulp of a value up to ~1e3)
    assert_allclose(a, b, rtol=1e-10, atol=1e-13)


# ---------------------------------------------------------------- positivity and horizon


def _sphere_directions(n: int, seed: int) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.mark.parametrize("name", list(ZOO))
def test_positive_and_zero_below_horizon(jitted, name):
    wi, wo = _sphere_directions(4000, 1), _sphere_directions(4000, 2)
    f = np.asarray(jitted[name](wi, wo))
    assert_finite(f)
    assert np.all(f >= 0)
    below = (wi[:, 2] <= 0) | (wo[:, 2] <= 0)
    assert below.sum() > 2000  # three quarters of random pairs
    assert np.all(f[below] == 0)
    assert np.all(f[~below].sum(-1) > 0)  # every model has a diffuse part here


def test_horizon_exactly_at_90_degrees(jitted):
    wi = np.array([[1.0, 0.0, 0.0], sph(30, 0)])
    wo = np.array([sph(30, 180), [0.0, 1.0, 0.0]])
    for f in jitted.values():
        assert np.all(np.asarray(f(wi, wo)) == 0)


# ---------------------------------------------------------------- albedo


_GRID_W, _GRID_DW = hemisphere_grid(96, 192)


def _albedo(model, theta_o_deg: float) -> np.ndarray:
    """Directional albedo int f(wi, wo) cos(theta_i) dw_i by midpoint quadrature."""
    wo = np.broadcast_to(sph(theta_o_deg, 0.0), _GRID_W.shape)
    f = np.asarray(evaluate(model, _GRID_W, wo))
    return np.sum(f * (_GRID_W[:, 2] * _GRID_DW)[:, None], axis=0)


_VIEW_ANGLES = [0.0, 30.0, 60.0, 80.0, 88.0]


@pytest.mark.parametrize(
    "model",
    [
        bf.CookTorrance(0.0, 1.0, 0.2, 1e3),  # F ~ 1 everywhere: the worst case
        bf.CookTorrance(0.0, 1.0, 0.6, 1e3, fresnel="schlick"),
        bf.CookTorrance(0.0, 1.0, 0.3, 1e3, distribution="phong"),
        bf.CookTorrance.coupled(np.array([1.0, 0.5, 0.0]), 0.4, 1.5),
        bf.Phong(0.0, 1.0, 10.0),
        bf.Phong(0.0, 1.0, 0.0),
        # (n+8)/(8 pi) is approximate: lobe albedo peaks at 1.075 (n ~ 8), so ks <= 0.93
        bf.BlinnPhong(0.0, 0.93, 8.0),
        bf.BlinnPhong(0.0, 0.93, 50.0),
        bf.Phong(0.5, 0.5, 5.0),
    ],
    ids=["ct", "ct-schlick", "ct-phong", "ct-coupled", "phong", "phong-n0", "bp8", "bp50", "mix"],
)
def test_albedo_at_most_one(model):
    for t in _VIEW_ANGLES:
        a = _albedo(model, t)
        assert np.all(a >= 0)
        # 1e-3: the 96 x 192 midpoint rule; its error is below 1e-4 for Lambert
        assert np.all(a <= 1.0 + 1e-3), f"albedo {a} at theta_o = {t}"


def test_lambert_albedo_is_kd():
    for t in _VIEW_ANGLES:
        # 1e-4: midpoint-rule error of the 96 x 192 grid on cos(theta)
        assert_allclose(_albedo(bf.Lambert(RGB_KD), t), RGB_KD, rtol=1e-4)


def test_phong_albedo_at_normal_view_is_ks():
    # At wo = z the mirror lobe lies wholly above the horizon: albedo = ks exactly.
    assert_allclose(_albedo(bf.Phong(0.0, RGB_KS, 10.0), 0.0), RGB_KS, rtol=1e-3)


# ---------------------------------------------------------------- golden values


def test_lambert_golden():
    f = evaluate(bf.Lambert(RGB_KD), sph(10, 0), sph(70, 120))
    assert_allclose(f, RGB_KD / math.pi, rtol=1e-14)


def test_phong_golden():
    # wi at 30 deg (phi 0); its mirror r is at 30 deg, phi 180; wo at 40 deg, phi 180:
    # r.wo = cos(10 deg).
    kd, ks, n = 0.2, 0.7, 25.0
    f = evaluate(bf.Phong(kd, ks, n), sph(30, 0), sph(40, 180))
    expected = kd / math.pi + ks * (n + 2) / (2 * math.pi) * math.cos(math.radians(10)) ** n
    assert_allclose(f, [expected], rtol=1e-12)


def test_phong_golden_off_plane():
    # wi = (0,0,1): r = (0,0,1), r.wo = cos(theta_o) whatever phi_o is.
    kd, ks, n = 0.0, 1.0, 4.0
    f = evaluate(bf.Phong(kd, ks, n), sph(0, 0), sph(60, 77))
    assert_allclose(f, [3 / math.pi * 0.5**4], rtol=1e-12)  # (4+2)/(2 pi) cos(60)^4


def test_blinn_phong_golden():
    # wi at 20 deg, wo at 50 deg on the same side (phi 0): h is at 35 deg.
    kd, ks, n = 0.1, 0.5, 12.0
    f = evaluate(bf.BlinnPhong(kd, ks, n), sph(20, 0), sph(50, 0))
    expected = kd / math.pi + ks * (n + 8) / (8 * math.pi) * math.cos(math.radians(35)) ** n
    assert_allclose(f, [expected], rtol=1e-12)


def _ct_by_hand(kd, ks, m, eta, ti, to, distribution="beckmann", fresnel="dielectric"):
    """Cook-Torrance for wi at ti (phi 180), wo at to (phi 0), written out by hand.

    In the plane the half vector is at (to - ti)/2 from z and theta_d = (ti + to)/2.
    """
    th = math.radians((to - ti) / 2)
    td = math.radians((ti + to) / 2)
    ci, co, ch, c = (
        math.cos(math.radians(ti)),
        math.cos(math.radians(to)),
        math.cos(th),
        math.cos(td),
    )
    if distribution == "beckmann":
        d = math.exp(-(math.tan(th) ** 2) / m**2) / (math.pi * m**2 * ch**4)
    else:
        n = 2 / m**2 - 2
        d = (n + 2) / (2 * math.pi) * ch**n
    g = min(1.0, 2 * ch * co / c, 2 * ch * ci / c)
    if fresnel == "dielectric":
        gg = math.sqrt(eta**2 + c**2 - 1)
        f = (
            0.5
            * (gg - c) ** 2
            / (gg + c) ** 2
            * (1 + ((c * (gg + c) - 1) / (c * (gg - c) + 1)) ** 2)
        )
    else:
        f0 = ((eta - 1) / (eta + 1)) ** 2
        f = f0 + (1 - f0) * (1 - c) ** 5
    return kd / math.pi + ks * f * d * g / (4 * ci * co)


@pytest.mark.parametrize("distribution", ["beckmann", "phong"])
@pytest.mark.parametrize("fresnel", ["dielectric", "schlick"])
@pytest.mark.parametrize("ti, to", [(30.0, 40.0), (10.0, 75.0), (60.0, 5.0)])
def test_cook_torrance_golden(distribution, fresnel, ti, to):
    kd, ks, m, eta = 0.15, 0.8, 0.35, 1.7
    model = bf.CookTorrance(kd, ks, m, eta, distribution=distribution, fresnel=fresnel)
    f = evaluate(model, sph(ti, 180), sph(to, 0))
    expected = _ct_by_hand(kd, ks, m, eta, ti, to, distribution, fresnel)
    assert_allclose(f, [expected], rtol=1e-11)


def test_cook_torrance_golden_numbers():
    # Written-out arithmetic for one configuration (ti = to = 30 deg, mirror geometry):
    # h = z, theta_d = 30 deg, D = 1/(pi m^2), G = min(1, 2 cos30 / cos30) = 1.
    # F(c = cos 30 = 0.8660254; eta = 1.5): g^2 = 2.25 + 0.75 - 1 = 2, g = 1.4142136,
    #   (g-c)/(g+c) = 0.5481882/2.2802390 = 0.2404082,
    #   (c(g+c)-1)/(c(g-c)+1) = 0.9747449/1.4747449 = 0.6609583,
    #   F = 0.5 * 0.2404082^2 * (1 + 0.6609583^2) = 0.0415226.
    # f = kd/pi + ks F D / (4 cos^2 30) = 0.0415226 / (pi 0.04 * 3) = 0.1101422.
    got = float(evaluate(bf.CookTorrance(0.0, 1.0, 0.2, 1.5), sph(30, 180), sph(30, 0))[0])
    # 1e-6: the arithmetic above is rounded to 7 digits
    assert_allclose(got, 0.1101422, rtol=1e-6)


def test_coupled_kd():
    model = bf.CookTorrance.coupled(RGB_KS, 0.3, RGB_ETA)
    f0 = ((RGB_ETA - 1) / (RGB_ETA + 1)) ** 2
    assert_allclose(model.kd, (1 - RGB_KS) * f0, rtol=1e-14)
    assert_allclose(model.ks, RGB_KS)
    # e.g. eta = 1.5, ks = 0.75: kd = 0.25 * 0.04 = 0.01
    assert_allclose(bf.CookTorrance.coupled(0.75, 0.3, 1.5).kd, 0.01, rtol=1e-12)


def test_phong_distribution_uses_walter_shininess():
    m = 0.3
    n = 2 / m**2 - 2  # 20.222...
    ct = bf.CookTorrance(0.0, 1.0, m, 1.5, distribution="phong")
    wi, wo = sph(20, 180), sph(30, 0)  # h at 5 deg
    ch = math.cos(math.radians(5))
    d_ratio = float(evaluate(ct, wi, wo)[0]) / float(
        evaluate(bf.CookTorrance(0.0, 1.0, m, 1.5), wi, wo)[0]
    )
    beck = math.exp(-(math.tan(math.radians(5)) ** 2) / m**2) / (math.pi * m**2 * ch**4)
    assert_allclose(d_ratio, (n + 2) / (2 * math.pi) * ch**n / beck, rtol=1e-11)


# ---------------------------------------------------------------- shapes and broadcasting


def test_output_shape_per_channel_and_scalar():
    wi = np.stack([sph(t, 0) for t in (10, 20, 30, 40, 50)])
    wo = np.stack([sph(t, 180) for t in (15, 25, 35, 45, 55)])
    assert evaluate(bf.CookTorrance(RGB_KD, RGB_KS, 0.3, RGB_ETA), wi, wo).shape == (5, 3)
    assert evaluate(bf.CookTorrance(0.1, 0.5, 0.3, 1.5), wi, wo).shape == (5, 1)
    assert evaluate(bf.Lambert(0.5), wi, wo).shape == (5, 1)
    assert evaluate(bf.Phong(np.array([0.1, 0.2]), 0.5, 10.0), wi, wo).shape == (5, 2)
    assert evaluate(bf.CookTorrance(0.1, 0.5, 0.3, RGB_ETA), wi[0], wo[0]).shape == (3,)


def test_leading_dimensions_broadcast():
    wi = np.stack([sph(t, 0) for t in (10, 40, 70, 85)])[:, None, :]  # (4, 1, 3)
    wo = np.stack([sph(t, 180) for t in (0, 20, 30, 50, 60, 80)])[None]  # (1, 6, 3)
    model = bf.CookTorrance(RGB_KD, RGB_KS, 0.3, RGB_ETA)
    f = evaluate(model, wi, wo)
    assert f.shape == (4, 6, 3)
    # each entry equals the unbroadcast single-pair evaluation
    assert_allclose(f[2, 3], evaluate(model, wi[2, 0], wo[0, 3]), rtol=1e-13)


def test_channels_are_independent():
    # Channel c of an RGB model equals the scalar model built from channel c's parameters.
    wi, wo = sph(25, 10), sph(50, 200)
    rgb = evaluate(bf.CookTorrance(RGB_KD, RGB_KS, 0.3, RGB_ETA), wi, wo)
    for c in range(3):
        one = evaluate(bf.CookTorrance(RGB_KD[c], RGB_KS[c], 0.3, RGB_ETA[c]), wi, wo)
        assert_allclose(rgb[c], one[0], rtol=1e-13)


@pytest.mark.parametrize("n_channels", [2, 8, 9, 31])  # both sides of the unroll limit (8)
def test_many_channels_match_single_channel_models(n_channels):
    rng = np.random.default_rng(n_channels)
    kd, ks = rng.uniform(0, 0.5, n_channels), rng.uniform(0, 0.5, n_channels)
    eta = rng.uniform(1.1, 5.0, n_channels)
    wi = np.stack([sph(t, 0) for t in (10, 40, 70)])
    wo = np.stack([sph(t, 180) for t in (20, 35, 60)])
    for fresnel in ("dielectric", "schlick"):
        f = evaluate(bf.CookTorrance(kd, ks, 0.3, eta, fresnel=fresnel), wi, wo)
        assert f.shape == (3, n_channels)
        for c in (0, n_channels - 1):
            one = bf.CookTorrance(kd[c], ks[c], 0.3, eta[c], fresnel=fresnel)
            assert_allclose(f[:, c], evaluate(one, wi, wo)[:, 0], rtol=1e-13)
    f = evaluate(bf.Phong(kd, ks, 20.0), wi, wo)
    for c in (0, n_channels - 1):
        assert_allclose(f[:, c], evaluate(bf.Phong(kd[c], ks[c], 20.0), wi, wo)[:, 0], rtol=1e-13)
    assert_allclose(evaluate(bf.Lambert(kd), wi, wo), np.tile(kd / math.pi, (3, 1)), rtol=1e-14)


@pytest.mark.parametrize("fresnel", ["dielectric", "schlick"])
def test_rgb_against_hand_values(fresnel):
    # column c is channel c at every direction pair, against the written-out formula
    angles = [(30.0, 40.0), (10.0, 75.0), (60.0, 5.0)]
    wi = np.stack([sph(ti, 180) for ti, _ in angles] + [sph(95, 180)])  # the last one below
    wo = np.stack([sph(to, 0) for _, to in angles] + [sph(30, 0)])  # the horizon: f = 0
    model = bf.CookTorrance(RGB_KD, RGB_KS, 0.3, RGB_ETA, fresnel=fresnel)
    first = np.asarray(jax.jit(lambda m, a, b: m(a, b))(model, wi, wo)).T
    assert first.shape == (3, 4)
    for c in range(3):
        want = [
            _ct_by_hand(RGB_KD[c], RGB_KS[c], 0.3, RGB_ETA[c], ti, to, fresnel=fresnel)
            for ti, to in angles
        ]
        assert_allclose(first[c, :3], want, rtol=1e-11)
    assert np.all(first[:, 3] == 0.0)


@pytest.mark.parametrize("n_channels", [1, 9])  # the unrolled and the broadcast path
def test_many_channels_and_leading_dims(n_channels):
    kd = np.linspace(0.05, 0.5, n_channels)
    wi = np.stack([[sph(t, 0) for t in (10, 40, 70)]] * 2)  # leading dims (2, 3)
    wo = np.stack([[sph(t, 180) for t in (20, 35, 60)]] * 2)
    first = np.moveaxis(np.asarray(bf.Lambert(kd)(wi, wo)), -1, 0)
    assert first.shape == (n_channels, 2, 3)
    assert_allclose(first, np.broadcast_to((kd / math.pi)[:, None, None], first.shape), rtol=1e-15)
    ks, eta = np.linspace(0.1, 0.6, n_channels), np.linspace(1.2, 3.0, n_channels)
    ct = np.asarray(bf.CookTorrance(kd, ks, 0.3, eta)(wi[0], wo[0])).T
    for c in (0, n_channels - 1):
        want = [
            _ct_by_hand(kd[c], ks[c], 0.3, eta[c], ti, to)
            for ti, to in ((10, 20), (40, 35), (70, 60))
        ]
        assert_allclose(np.asarray(ct)[c], want, rtol=1e-11)


# ---------------------------------------------------------------- transformations and dtypes


def test_vmap_over_a_batch_of_models():
    ms = [0.1, 0.3, 0.6]
    etas = [1.3, 1.5, 4.0]
    models = [bf.CookTorrance(RGB_KD, RGB_KS, m, e) for m, e in zip(ms, etas, strict=True)]
    batch = jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *models)
    wi = np.stack([sph(t, 0) for t in (10, 30, 50)])
    wo = np.stack([sph(t, 180) for t in (20, 35, 60)])
    out = jax.jit(jax.vmap(lambda mdl: mdl(wi, wo)))(batch)
    assert out.shape == (3, 3, 3)
    for k, (m, e) in enumerate(zip(ms, etas, strict=True)):
        for j, (ti, to) in enumerate([(10, 20), (30, 35), (50, 60)]):
            expected = [_ct_by_hand(RGB_KD[c], RGB_KS[c], m, e, ti, to) for c in range(3)]
            assert_allclose(out[k, j], expected, rtol=1e-11)


def test_vmap_constructs_models_from_parameter_batches():
    ms = jnp.array([0.1, 0.3, 0.6])
    wi, wo = sph(20, 180), sph(30, 0)
    out = jax.jit(jax.vmap(lambda m: bf.CookTorrance(0.1, 0.5, m, 1.5)(wi, wo)))(ms)
    expected = [_ct_by_hand(0.1, 0.5, float(m), 1.5, 20, 30) for m in ms]
    assert_allclose(out[:, 0], expected, rtol=1e-11)


@pytest.mark.parametrize("name", list(ZOO))
def test_jit_matches_eager(jitted, name):
    wi = np.stack([sph(t, 30) for t in (0, 20, 45, 70)])
    wo = np.stack([sph(t, 200) for t in (5, 30, 40, 85)])
    assert_allclose(jitted[name](wi, wo), ZOO[name]()(wi, wo), rtol=1e-12)


@pytest.mark.parametrize("name", list(ZOO))
def test_float32_in_float32_out(name):
    assert jax.config.jax_enable_x64  # the test is about x64 being on
    wi = np.stack([sph(t, 30) for t in (0, 20, 45, 70)]).astype(np.float32)
    wo = np.stack([sph(t, 200) for t in (5, 30, 40, 85)]).astype(np.float32)
    model = ZOO[name]()
    f32 = evaluate(model, wi, wo)
    assert f32.dtype == jnp.float32
    f64 = evaluate(model, wi.astype(np.float64), wo.astype(np.float64))
    assert f64.dtype == jnp.float64
    # 1e-4: float32 arithmetic through exp/log/sqrt (a few hundred ulp at 1.2e-7)
    assert_allclose(f32, f64, rtol=1e-4, atol=1e-7)
    g = jax.jit(jax.grad(lambda mdl: jnp.sum(mdl(wi, wo))))(model)
    for leaf in jax.tree_util.tree_leaves(g):
        assert_finite(leaf)


def test_half_vector_precision_near_grazing_mirror_float32():
    # Regression: |wi + wo| was formed as sqrt(2 + 2 wi.wo), which cancels when
    # wi ~ -wo, i.e. the mirror configuration near grazing; f had a float32
    # relative error of 2e-3 there.
    rng = np.random.default_rng(3)
    t = np.radians(rng.uniform(85.0, 89.9, 256))
    p = rng.uniform(0, 2 * np.pi, 256)
    wi = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    t2 = np.minimum(t + np.radians(rng.uniform(-0.5, 0.5, 256)), np.radians(89.95))
    p2 = p + np.pi
    wo = np.stack([np.sin(t2) * np.cos(p2), np.sin(t2) * np.sin(p2), np.cos(t2)], -1)
    model = bf.CookTorrance(0.0, 1.0, 0.2, 1.5)
    f64 = evaluate(model, wi, wo)
    f32 = evaluate(model, wi.astype(np.float32), wo.astype(np.float32))
    # The float32 inputs are themselves rounded: compare with float64 evaluated on them.
    f64_of_32 = evaluate(
        model, wi.astype(np.float32).astype(np.float64), wo.astype(np.float32).astype(np.float64)
    )
    assert np.all(np.asarray(f64) > 0)
    # 1e-4: the exp(-tan^2/m^2) argument reaches ~1e3 here, amplifying float32 rounding
    assert_allclose(f32, f64_of_32, rtol=1e-4)


# ---------------------------------------------------------------- static options


def _count_primitives(jaxpr, name: str) -> int:
    """Occurrences of primitive ``name`` in a closed jaxpr, recursing into sub-jaxprs."""
    count = 0
    for eqn in jaxpr.eqns:
        count += eqn.primitive.name == name
        for sub in jax.extend.core.jaxprs_in_params(eqn.params):
            count += _count_primitives(sub, name)
    return count


def _primitives(model, name: str) -> int:
    wi, wo = sph(20, 180), sph(30, 0)
    return _count_primitives(jax.make_jaxpr(model)(wi, wo).jaxpr, name)


def test_unchosen_fresnel_is_not_computed():
    # The geometry (|wi + wo|) takes one sqrt in every model; the dielectric F adds one
    # (g = sqrt(eta^2 + c^2 - 1)); Schlick adds none.
    base = _primitives(bf.Lambert(0.5), "sqrt")
    schlick = bf.CookTorrance(0.1, 0.5, 0.3, 1.5, fresnel="schlick")
    dielectric = bf.CookTorrance(0.1, 0.5, 0.3, 1.5, fresnel="dielectric")
    assert _primitives(schlick, "sqrt") == base
    assert _primitives(dielectric, "sqrt") == base + 1


def test_unchosen_distribution_is_not_computed():
    # Beckmann takes two logs (log(pi m^2), log cos^2) and divides by m^2; the Phong
    # cosine takes one log (cos^n = exp(n log cos)) and never forms tan^2 / m^2.
    beck = bf.CookTorrance(0.1, 0.5, 0.3, 1.5, fresnel="schlick")
    phong = bf.CookTorrance(0.1, 0.5, 0.3, 1.5, distribution="phong", fresnel="schlick")
    base = _primitives(bf.Lambert(0.5), "log")
    assert _primitives(beck, "log") == base + 2
    assert _primitives(phong, "log") == base + 1


def test_options_are_static_fields():
    model = bf.CookTorrance(0.1, 0.5, 0.3, 1.5, distribution="phong", fresnel="schlick")
    leaves = jax.tree_util.tree_leaves(model)
    assert len(leaves) == 4  # kd, ks, m, eta: the strings are not pytree leaves
    # numbers become float64 numpy arrays (no device transfer when a model is built)
    assert all(isinstance(x, np.ndarray | jax.Array) and x.dtype == np.float64 for x in leaves)


# ---------------------------------------------------------------- shape annotations


def test_call_annotations_hold_and_reject_wrong_shapes():
    # the model call's jaxtyping annotation, checked by beartype: broadcastable batches of
    # 3-vectors in, the same batch of C channels out. (brdffit._models is not under the
    # suite-wide import hook: its bad-input tests expect the ValueError that names the
    # API, which the hook would pre-empt.)
    import beartype
    import jaxtyping

    call = jaxtyping.jaxtyped(typechecker=beartype.beartype)(bf.AbstractBRDF.__call__)
    model = bf.CookTorrance(RGB_KD, RGB_KS, 0.3, RGB_ETA)
    wi = np.stack([sph(10, 0), sph(40, 0)])
    assert np.asarray(call(model, wi, sph(30, 180))).shape == (2, 3)
    assert np.asarray(call(model, wi[None], wi[:, None])).shape == (2, 2, 3)
    with pytest.raises(jaxtyping.TypeCheckError):
        call(model, np.zeros((4, 2)), np.zeros((4, 2)))
    with pytest.raises(jaxtyping.TypeCheckError):
        call(model, np.zeros((4, 3)), np.zeros((5, 3)))  # batches that do not broadcast


def test_an_eager_call_is_one_program_per_shape(caplog):
    """Outside a transformation, ``model(wi, wo)`` runs as one compiled program per model
    structure and input shape: a new shape compiles one program (op by op, it compiled
    every primitive again), the same shape with other values compiles nothing, and the
    values are those of the call under ``jax.jit``."""
    a = bf.CookTorrance([0.1, 0.2, 0.3], [0.4, 0.5, 0.6], 0.21, 1.45)
    b = bf.CookTorrance([0.3, 0.2, 0.1], [0.6, 0.5, 0.4], 0.33, 1.7)
    rng = np.random.default_rng(0)
    wi, wo = (np.abs(rng.normal(size=(37, 3))) + 0.1 for _ in range(2))
    wi, wo = wi / np.linalg.norm(wi, axis=1, keepdims=True), wo / np.linalg.norm(wo, axis=1,
                                                                              keepdims=True)

    def compiles(fn):
        with jax.log_compiles(True), caplog.at_level("WARNING", logger="jax"):
            caplog.clear()
            out = fn()
            return out, sum("Compiling" in r.getMessage() for r in caplog.records)

    _, n_new = compiles(lambda: a(wi, wo))
    got, n_same = compiles(lambda: b(wo, wi))
    assert n_new <= 1 and n_same == 0  # 0 if another test compiled this shape already
    ref = jax.jit(lambda m, x, y: m(x, y))(b, jnp.asarray(wo), jnp.asarray(wi))
    assert_allclose(got, ref, rtol=1e-14)
