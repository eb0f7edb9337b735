"""data_synth: geometries, instrument effects and reproducibility of ``synthesize``.

Expected values are computed independently here: hand-written directions, the
closed-form statistics of each noise model, and an analytic (numerically
integrated) fraction of half-vector-dense samples near the mirror direction.
"""

from __future__ import annotations

import equinox as eqx
import numpy as np
import pytest
from scipy import integrate

import brdffit
import data_synth
from tests.helpers import assert_allclose, assert_finite


@eqx.filter_jit
def _truth(model, wi, wo):
    """The model evaluated directly (jitted so that tests do not dispatch op by op)."""
    return model(wi, wo)


GOLD = brdffit.CookTorrance(kd=0.05, ks=1.0, m=0.2, eta=brdffit.material("gold").eta)


def _angle(a, b):
    """Angle between unit vectors, radians (plain arccos; independent of data_synth)."""
    return np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0))


def _np(samples):
    return np.asarray(samples.wi), np.asarray(samples.wo), np.asarray(samples.values)


# -- reproducibility -----------------------------------------------------------
ALL_EFFECTS = data_synth.Noise(
    relative=0.02, floor=1e-3, shot_exposure=5e3, jitter_deg=0.3, retro_cutoff_deg=3.0
)


def test_same_seed_same_arrays_different_seed_differs():
    geo = data_synth.uniform(3000, seed=4)
    a = data_synth.synthesize(GOLD, geo, noise=ALL_EFFECTS, seed=1)
    b = data_synth.synthesize(GOLD, data_synth.uniform(3000, seed=4), noise=ALL_EFFECTS, seed=1)
    c = data_synth.synthesize(GOLD, geo, noise=ALL_EFFECTS, seed=2)
    for x, y in zip(_np(a), _np(b), strict=True):
        assert x.tobytes() == y.tobytes()
    assert a.meta == b.meta
    assert not np.array_equal(_np(a)[2], _np(c)[2])
    assert_finite(_np(a))
    # The random rigs themselves: same seed, same bits; another seed, other directions.
    for rig in (data_synth.uniform, data_synth.cosine_weighted, data_synth.half_vector_dense):
        g1, g2, g3 = rig(500, seed=7), rig(500, seed=7), rig(500, seed=8)
        assert g1.wi.tobytes() == g2.wi.tobytes() and g1.wo.tobytes() == g2.wo.tobytes()
        assert not np.array_equal(g1.wi, g3.wi)
        # Prefix-stable: asking for more pairs extends the set, it does not reshuffle it.
        longer = rig(2000, seed=7)
        assert np.array_equal(longer.wi[:500], g1.wi) and np.array_equal(longer.wo[:500], g1.wo)


@pytest.mark.parametrize("ext", [".csv", ".npz"])
def test_same_seed_same_file_bytes(tmp_path, ext):
    def write(seed, name):
        s = data_synth.synthesize(GOLD, data_synth.uniform(400, 3), noise=ALL_EFFECTS, seed=seed)
        path = tmp_path / f"{name}{ext}"
        brdffit.save(s, path)
        return path.read_bytes()

    first, again, other = write(5, "a"), write(5, "b"), write(6, "c")
    assert first == again
    assert first != other


def test_effects_draw_from_independent_streams():
    # Adding a noise floor must not change the multiplicative draws: with the
    # floor's contribution removed, the values are bit-for-bit those without it.
    geo = data_synth.uniform(1000, seed=0)
    rel = data_synth.synthesize(GOLD, geo, noise=data_synth.Noise(relative=0.05), seed=3)
    both = data_synth.synthesize(
        GOLD, geo, noise=data_synth.Noise(relative=0.05, floor=1.0), seed=3
    )
    floor_only = data_synth.synthesize(GOLD, geo, noise=data_synth.Noise(floor=1.0), seed=3)
    exact = data_synth.synthesize(GOLD, geo, seed=3)
    floor_draws = _np(floor_only)[2] - _np(exact)[2]
    assert_allclose(_np(both)[2] - floor_draws, _np(rel)[2], atol=1e-12)


# -- noise statistics --------------------------------------------------------------
def test_multiplicative_noise_mean_and_std():
    sigma = 0.03
    geo = data_synth.uniform(20000, seed=1)
    s = data_synth.synthesize(GOLD, geo, noise=sigma, seed=0)
    truth = np.asarray(_truth(GOLD, geo.wi, geo.wo))  # the model itself, straight
    rel = (_np(s)[2] - truth) / truth
    m = rel.size  # 60000 independent errors
    # Tolerances: 5 standard errors of the sample mean (sigma/sqrt(M)) and of the
    # sample standard deviation (sigma/sqrt(2M) for Gaussian data).
    assert abs(rel.mean()) < 5 * sigma / np.sqrt(m)
    assert abs(rel.std() - sigma) < 5 * sigma / np.sqrt(2 * m)


def test_noise_floor_mean_and_std_and_negative_count():
    floor = 2e-3
    geo = data_synth.hemisphere(n_theta_o=30, n_phi_o=60)
    lam = brdffit.Lambert(kd=np.array([0.001, 0.002, 0.003]))
    s = data_synth.synthesize(lam, geo, noise={"floor": floor}, seed=0)
    err = _np(s)[2] - np.array([0.001, 0.002, 0.003]) / np.pi
    m = err.size
    assert abs(err.mean()) < 5 * floor / np.sqrt(m)  # 5 standard errors, as above
    assert abs(err.std() - floor) < 5 * floor / np.sqrt(2 * m)
    # Negative rows are kept (real data) and counted.
    assert s.meta.n_negative == int(np.sum(np.any(_np(s)[2] < 0, axis=1))) > 0


def test_shot_noise_variance_scales_as_f_over_cos_exposure():
    exposure = 2000.0
    kd = np.array([0.3, 0.6, 0.9])
    lam = brdffit.Lambert(kd=kd)
    theta_i = [0.0, 60.0, 80.0]
    geo = data_synth.hemisphere(theta_i_deg=theta_i, n_theta_o=30, n_phi_o=60)
    s = data_synth.synthesize(lam, geo, noise={"shot_exposure": exposure}, seed=0)
    values = _np(s)[2].reshape(len(theta_i), -1, 3)  # light-major order
    f = kd / np.pi
    for k, t in enumerate(theta_i):
        scale = np.cos(np.deg2rad(t)) * exposure
        counts = values[k] * scale
        assert_allclose(counts, np.round(counts), atol=1e-6)  # whole photon counts
        expected_var = f / scale  # Poisson: var(counts) = mean
        m = values.shape[1]  # 1800 detector positions per light and channel
        # Standard error of a sample variance ~ var sqrt(2/M) (Poisson with mean
        # >= 100 is close to Gaussian); 5 of them.
        assert_allclose(values[k].var(axis=0), expected_var, rtol=5 * np.sqrt(2 / m))
        assert np.all(np.abs(values[k].mean(axis=0) - f) < 5 * np.sqrt(expected_var / m))


# -- geometry of the instrument ------------------------------------------------------
def _identity_wi(wi, wo):
    """A "model" that reports the actual light direction it was evaluated at."""
    return wi


def _identity_wo(wi, wo):
    return wo


def test_jitter_magnitude_and_nominal_directions_recorded():
    sigma = 0.5
    geo = data_synth.hemisphere(theta_i_deg=[20.0, 40.0], n_theta_o=30, n_phi_o=60)
    noise = data_synth.Noise(jitter_deg=sigma)
    got_i = data_synth.synthesize(_identity_wi, geo, noise=noise, seed=0)
    got_o = data_synth.synthesize(_identity_wo, geo, noise=noise, seed=0)
    # Samples keep the nominal directions.
    assert np.array_equal(np.asarray(got_i.wi), geo.wi)
    assert np.array_equal(np.asarray(got_i.wo), geo.wo)
    for nominal, actual in ((geo.wi, _np(got_i)[2]), (geo.wo, _np(got_o)[2])):
        assert_allclose(np.linalg.norm(actual, axis=-1), 1.0, rtol=1e-12)
        delta = np.rad2deg(_angle(nominal, actual))
        m = delta.size
        # delta is Rayleigh(sigma): E[delta^2] = 2 sigma^2 with sd 2 sigma^2 per draw;
        # E[delta] = sigma sqrt(pi/2) with sd sigma sqrt(2 - pi/2). 5 standard errors.
        assert abs(np.mean(delta**2) - 2 * sigma**2) < 5 * 2 * sigma**2 / np.sqrt(m)
        assert abs(delta.mean() - sigma * np.sqrt(np.pi / 2)) < (
            5 * sigma * np.sqrt(2 - np.pi / 2) / np.sqrt(m)
        )
    # The light and the detector are jittered independently.
    d_i = _np(got_i)[2] - geo.wi
    d_o = _np(got_o)[2] - geo.wo
    corr = np.corrcoef(d_i[:, 0], d_o[:, 0])[0, 1]
    assert abs(corr) < 5 / np.sqrt(d_i.shape[0])


def test_retro_cutoff_removes_exactly_the_pairs_within_it():
    cutoff = 30.0
    geo = data_synth.uniform(5000, seed=2)
    s = data_synth.synthesize(GOLD, geo, noise={"retro_cutoff_deg": cutoff}, seed=0)
    keep = np.rad2deg(_angle(geo.wi, geo.wo)) >= cutoff
    assert 0 < (~keep).sum() < keep.sum()
    assert np.array_equal(np.asarray(s.wi), geo.wi[keep])
    assert np.array_equal(np.asarray(s.wo), geo.wo[keep])
    assert s.meta.n_dropped == int((~keep).sum())


def test_retro_cutoff_on_an_in_plane_scan_by_hand():
    # Light at theta_i; the detector at signed t collides when |t| is within 4.5
    # degrees of the light on its own side (t = -theta_i), or of the normal for
    # theta_i = 0: nine 1-degree steps per light.
    geo = data_synth.in_plane([0.0, 30.0, 60.0], np.arange(-85.0, 86.0))
    s = data_synth.synthesize(GOLD, geo, noise={"retro_cutoff_deg": 4.5}, seed=0)
    assert s.meta.n_dropped == 3 * 9
    ti, _, to, po = (np.asarray(a) for a in s.angles(degrees=True))
    signed = np.where(np.cos(np.deg2rad(po)) < 0, to, -to)  # phi_o = 180 -> t >= 0
    for light in (0.0, 30.0, 60.0):
        kept = np.sort(np.round(signed[np.isclose(ti, light)]))
        gone = sorted(set(np.arange(-85.0, 86.0)) - set(kept))
        assert gone == list(-light + np.arange(-4.0, 5.0))


def test_in_plane_directions_by_hand():
    geo = data_synth.in_plane([30.0], [-20.0, 0.0, 45.0])
    s30, c30 = np.sin(np.pi / 6), np.cos(np.pi / 6)
    assert_allclose(geo.wi, [[s30, 0, c30]] * 3, atol=1e-15)
    s20, c20 = np.sin(np.deg2rad(20)), np.cos(np.deg2rad(20))
    r = np.sqrt(0.5)
    want_o = [[s20, 0, c20], [0, 0, 1], [-r, 0, r]]  # light side, normal, far side
    assert_allclose(geo.wo, want_o, atol=1e-15)
    # The specular peak sits at t = theta_i: wo is the mirror of wi there.
    mirror = data_synth.in_plane([40.0], [40.0])
    assert_allclose(mirror.wo, mirror.wi * [-1, -1, 1], atol=1e-15)
    # Defaults: 6 lights x 171 detector angles (-85..85 by 1), light-major.
    default = data_synth.in_plane()
    assert default.wi.shape == default.wo.shape == (6 * 171, 3)
    theta_i = np.rad2deg(np.arccos(default.wi[:, 2])).reshape(6, 171)
    assert_allclose(theta_i, np.repeat([[0, 15, 30, 45, 60, 75]], 171, axis=0).T, atol=1e-6)
    assert_allclose(default.wi[:, 1], 0.0, atol=0) and assert_allclose(default.wo[:, 1], 0.0)


def test_hemisphere_grid_count_and_coverage():
    nt, npo = 9, 24
    geo = data_synth.hemisphere(
        theta_i_deg=[10.0, 50.0], phi_i_deg=[0.0, 90.0], n_theta_o=nt, n_phi_o=npo
    )
    assert geo.wi.shape == geo.wo.shape == (2 * 2 * nt * npo, 3)
    theta_o = np.rad2deg(np.arccos(geo.wo[:, 2]))
    phi_o = np.rad2deg(np.arctan2(geo.wo[:, 1], geo.wo[:, 0])) % 360.0
    per_light = geo.wo.reshape(4, nt * npo, 3)
    for k in range(4):  # every light sees the same detector grid
        assert_allclose(per_light[k], per_light[0], atol=0)
        assert len(np.unique(np.round(geo.wi.reshape(4, -1, 3)[k], 12), axis=0)) == 1
    cells = set(zip(np.round(theta_o[: nt * npo], 6), np.round(phi_o[: nt * npo], 6) % 360.0))
    want = {(round((k + 0.5) * 10.0, 6), round(j * 15.0, 6)) for k in range(nt) for j in range(npo)}
    assert cells == want  # each (theta_o, phi_o) cell centre exactly once
    # Midpoint quadrature over the grid integrates the hemisphere: sum sin dtheta dphi = 2 pi.
    t = np.deg2rad(theta_o[: nt * npo])
    solid = np.sum(np.sin(t) * np.deg2rad(10.0) * np.deg2rad(15.0))
    assert_allclose(solid, 2 * np.pi, rtol=2e-3)  # midpoint-rule error ~ dtheta^2/24
    lights = {
        (round(a, 6), round(b, 6))
        for a, b in zip(
            np.rad2deg(np.arccos(geo.wi[:, 2])),
            np.rad2deg(np.arctan2(geo.wi[:, 1], geo.wi[:, 0])) % 360.0,
            strict=True,
        )
    }
    assert lights == {(10.0, 0.0), (10.0, 90.0), (50.0, 0.0), (50.0, 90.0)}


def test_random_rigs_are_on_the_hemisphere_with_the_right_density():
    n = 20000
    for rig, mean_cos in ((data_synth.uniform, 0.5), (data_synth.cosine_weighted, 2.0 / 3.0)):
        geo = rig(n, seed=0)
        for w in geo:
            assert w.shape == (n, 3)
            assert_allclose(np.linalg.norm(w, axis=-1), 1.0, rtol=1e-13)
            assert np.all(w[:, 2] > 0)
            # E[cos] = 1/2 (uniform), 2/3 (cosine-weighted); sd <= 0.3 per draw.
            assert abs(w[:, 2].mean() - mean_cos) < 5 * 0.3 / np.sqrt(n)
            assert abs(np.mean(np.arctan2(w[:, 1], w[:, 0]))) < 5 * 1.82 / np.sqrt(n)


# -- half-vector-dense sampling -------------------------------------------------------
def _expected_fraction_within(delta0_deg: float) -> float:
    r"""P(angle(wo, mirror(wi)) < delta0) under half_vector_dense's mapping, by integration.

    For ``h`` at ``theta_h`` (``phi_h = 0``) and ``d = (theta_d, phi_d)``:
    ``wi_z = cos h cos d - sin h sin d cos phi``, ``wo_z = cos h cos d + sin h sin d cos phi``,
    so both are above the horizon iff ``tan theta_h tan theta_d |cos phi_d| < 1``.
    ``wo = R_h wi`` and ``mirror = R_z wi``; ``R_h R_z`` rotates by ``2 theta_h`` about
    ``y``, so ``cos angle = cos 2theta_h + (1 - cos 2theta_h) (wi_y)^2`` with
    ``wi_y = sin theta_d sin phi_d``: the angle is below ``delta0`` iff
    ``sin theta_h sqrt(1 - wi_y^2) < sin(delta0/2)``. With ``theta_h = u^2 pi/2``, the
    u-measure of ``theta_h < t`` is ``sqrt(t / (pi/2))``; ``theta_d``, ``phi_d`` uniform.
    """
    s0 = np.sin(np.deg2rad(delta0_deg) / 2)

    def horizon(td, pd):  # largest theta_h with both directions above the horizon
        c = np.tan(td) * abs(np.cos(pd))
        return np.pi / 2 if c == 0 else np.arctan(1.0 / c)

    def near(td, pd):
        wy2 = (np.sin(td) * np.sin(pd)) ** 2
        lim = np.pi / 2 if wy2 >= 1 else np.arcsin(min(1.0, s0 / np.sqrt(1 - wy2)))
        return np.sqrt(min(lim, horizon(td, pd)) / (np.pi / 2))

    def accepted(td, pd):
        return np.sqrt(horizon(td, pd) / (np.pi / 2))

    # By symmetry integrate phi_d over [0, pi/2]; both integrands share the weights.
    opts = {"epsabs": 1e-10, "epsrel": 1e-8}
    num = integrate.dblquad(near, 0, np.pi / 2, 0, np.pi / 2, **opts)[0]
    den = integrate.dblquad(accepted, 0, np.pi / 2, 0, np.pi / 2, **opts)[0]
    return num / den


def test_half_vector_dense_puts_the_stated_fraction_near_the_mirror_direction():
    n = 20000
    geo = data_synth.half_vector_dense(n, seed=0)
    assert geo.wi.shape == (n, 3) and np.all(geo.wi[:, 2] > 0) and np.all(geo.wo[:, 2] > 0)
    mirror = geo.wi * np.array([-1.0, -1.0, 1.0])
    frac = np.mean(np.rad2deg(_angle(geo.wo, mirror)) < 1.0)
    expected = _expected_fraction_within(1.0)
    assert 0.11 < expected < 0.115  # the stated fraction: 11.3 %
    # Binomial standard error sqrt(p (1 - p) / n); 5 of them.
    assert abs(frac - expected) < 5 * np.sqrt(expected * (1 - expected) / n)
    # A uniform rig puts the 1-degree cone's share there: (1 - cos 1°) ~ 1.5e-4.
    uni = data_synth.uniform(n, seed=0)
    frac_uniform = np.mean(np.rad2deg(_angle(uni.wo, uni.wi * [-1.0, -1.0, 1.0])) < 1.0)
    assert frac_uniform < 1e-3 < frac / 50


def test_half_vector_dense_theta_h_follows_the_sqrt_mapping():
    # Among kept pairs with theta_d < 30 degrees (never rejected while theta_h < 60),
    # theta_h < t has probability sqrt(t / 90°) for t < 60°: MERL's mapping.
    geo = data_synth.half_vector_dense(20000, seed=1)
    h = (geo.wi + geo.wo) / np.linalg.norm(geo.wi + geo.wo, axis=-1, keepdims=True)
    theta_h = np.rad2deg(np.arccos(np.clip(h[:, 2], -1, 1)))
    theta_d = np.rad2deg(_angle(geo.wi, h))
    sel = theta_h[(theta_d < 30.0)]
    sel = sel[sel < 60.0]
    for t in (0.5, 5.0, 20.0):
        p = np.sqrt(t / 90.0) / np.sqrt(60.0 / 90.0)
        got = np.mean(sel < t)
        assert abs(got - p) < 5 * np.sqrt(p * (1 - p) / sel.size)  # 5 binomial SEs


# -- the MERL grid --------------------------------------------------------------------------
def test_merl_grid_holds_the_cell_centres_above_the_horizon():
    stride = 97
    geo = data_synth.merl_grid(stride=stride)
    # Independent cell arithmetic (REFERENCE §4): centre angles of every stride-th cell.
    idx = np.arange(0, 90 * 90 * 180, stride)
    ih, itd, ipd = idx // (90 * 180), (idx // 180) % 90, idx % 180
    th = ((ih + 0.5) / 90) ** 2 * (np.pi / 2)
    td = (itd + 0.5) / 90 * (np.pi / 2)
    pd = (ipd + 0.5) / 180 * np.pi
    above = np.tan(th) * np.tan(td) * np.abs(np.cos(pd)) < 1  # see _expected_fraction_within
    assert geo.wi.shape[0] == int(above.sum())
    h = (geo.wi + geo.wo) / np.linalg.norm(geo.wi + geo.wo, axis=-1, keepdims=True)
    assert_allclose(np.arccos(np.clip(h[:, 2], -1, 1)), th[above], atol=1e-7)
    assert_allclose(_angle(geo.wi, h), td[above], atol=1e-12)
    assert np.all(geo.wi[:, 2] > 0) and np.all(geo.wo[:, 2] > 0)


# -- bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("call", "needle"),
    [
        (lambda: data_synth.in_plane([95.0]), "theta_i_deg"),
        (lambda: data_synth.in_plane([10.0], [90.0]), "theta_o_deg"),
        (lambda: data_synth.hemisphere(n_theta_o=0), "n_theta_o"),
        (lambda: data_synth.uniform(0), "n"),
        (lambda: data_synth.uniform(10, seed=-1), "seed"),
        (lambda: data_synth.half_vector_dense(10, power=0.5), "power"),
        (lambda: data_synth.Noise(relative=-0.01), "relative"),
        (lambda: data_synth.Noise(floor=float("nan")), "floor"),
        (lambda: data_synth.Noise(shot_exposure=0.0), "shot_exposure"),
        (lambda: data_synth.Noise.of({"sigma": 0.1}), "sigma"),
        (lambda: data_synth.synthesize(GOLD, data_synth.uniform(10), seed=1.5), "seed"),
        (
            lambda: data_synth.synthesize(GOLD, (np.array([[0, 0, 1.0]]), np.array([[1, 0, 0.0]]))),
            "horizon",
        ),
        (lambda: data_synth.synthesize(GOLD, (np.zeros((3, 2)), np.zeros((3, 2)))), "(N, 3)"),
    ],
)
def test_bad_input_raises_value_error_naming_it(call, needle):
    with pytest.raises(ValueError, match=None) as err:
        call()
    assert needle in str(err.value)


def test_synthesize_meta_records_the_run():
    s = data_synth.synthesize(
        GOLD, data_synth.uniform(50, 0), noise=0.01, seed=9, notes=(("k", "v"),)
    )
    notes = dict(s.meta.notes)
    assert s.meta.format == "synthetic" and s.meta.units == "sr^-1"
    assert notes["seed"] == "9" and notes["noise"] == "relative=0.01" and notes["k"] == "v"
    assert notes["model"].startswith("CookTorrance(kd=0.05, ks=1, m=0.2, eta=[")
    assert s.channels == ("r", "g", "b")
    one = data_synth.synthesize(brdffit.Lambert(0.5), data_synth.uniform(50, 0))
    assert one.channels == ("value",)
    assert_allclose(np.asarray(one.values), 0.5 / np.pi, rtol=1e-15)
