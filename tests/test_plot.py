"""brdffit.plot and 'brdffit plot' / 'brdffit report': the data under each figure, headless.

The figures are checked through their data, never their pixels: the arrays a view keeps
in ``fig.plot_data`` and the arrays of the matplotlib artists it drew must equal the
sources evaluated independently at the plotted angles (the model called directly on
directions built here from the geometry of each view's docstring, a constant MERL table's
known value, a midpoint quadrature of the albedo).
"""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from helpers import assert_allclose, hemisphere_grid

import brdffit as bf
from brdffit import plot
from brdffit.cli import main

KINDS = ("slice", "polar", "lobe3d", "halfdiff", "albedo")
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def _ct():
    return bf.CookTorrance(kd=[0.1, 0.2, 0.3], ks=[0.9, 0.7, 0.5], m=0.3, eta=1.5)


def _fit_dict(model, max_theta=70.0):
    """A fit JSON's dict around ``model`` (the schema 'brdffit fit' writes)."""
    d = model.to_dict()
    d.update(
        stderr={k: np.full(np.shape(v), 0.01).tolist() for k, v in model.values().items()},
        rmse=[0.01, 0.01, 0.01],
        metric="cosine-weighted",
        converged=True,
        message="successful",
        iterations=3,
        n_samples=100,
        settings={"max_theta": max_theta, "channels": ["r", "g", "b"]},
    )
    return d


def _dir(theta, phi):
    t, p = np.radians(theta), np.radians(phi)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t) + 0 * p], -1)


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    """One source of every type a view takes."""
    import data_synth

    ct = _ct()
    path = tmp_path_factory.mktemp("plot") / "ct.json"
    path.write_text(json.dumps(_fit_dict(ct)))
    table = np.broadcast_to(np.array([0.05, 0.1, 0.2])[:, None, None, None], (3, 90, 90, 180))
    samples = data_synth.synthesize(ct, data_synth.hemisphere(), noise=0.02, seed=0)
    return {
        "model": ct,
        "fit": bf.FitResult.from_json(path),
        "fit-json": str(path),
        "fit-dict": _fit_dict(ct),
        "merl": bf.MerlTable(np.array(table)),
        "rgl": bf.load("tests/data/cc_ibiza_sunset_rgb.bsdf", table=True),
        "samples": samples,
    }


@pytest.mark.parametrize("kind", KINDS)
def test_every_kind_draws_every_source_type(kind, sources):
    """Each view draws a model, a fit JSON, a table and samples at once, headless, to a
    PNG (the slice every source type); albedo refuses samples."""
    names = ["model", "fit-json", "merl", "samples"]
    if kind == "slice":  # the other source types, once
        names[2:2] = ["fit", "fit-dict", "rgl"]
    if kind == "albedo":
        names.remove("samples")
    view = getattr(plot, kind)
    fig = view(*[sources[n] for n in names])
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    assert buf.getvalue()[:8] == b"\x89PNG\r\n\x1a\n"
    data = fig.plot_data
    n_curves = len(names) - ("samples" in names)
    measured = [n in ("merl", "rgl") for n in names if n != "samples"]
    if kind in ("slice", "polar"):
        (panel,) = data.panels[:1]
        assert [c.measured for c in panel.curves] == measured and len(panel.points) == 1
    elif kind == "lobe3d":
        assert [lobe.index is None for lobe in data.lobes] == [True] * n_curves + [False]
    elif kind == "halfdiff":  # the first measured source (the MERL table) is the reference
        kinds = [p.kind for p in data.panels]
        assert kinds == ["map"] * n_curves + ["points"] + ["ratio"] * n_curves
        assert all("merl" in p.label for p in data.panels[n_curves + 1 :])
    else:
        assert len(data.curves) == n_curves
        with pytest.raises(ValueError, match="scattered samples"):
            view(sources["samples"])


def test_slice_curves_are_the_model_at_the_plotted_angles():
    ct = _ct()
    lam = bf.Lambert(kd=[0.2, 0.4, 0.6])
    fig = plot.slice(ct, lam, theta_i=(20.0, 65.0), log=True)
    data = fig.plot_data
    assert [p.theta_i for p in data.panels] == [20.0, 65.0]
    axes = fig.axes
    for ax, panel in zip(axes, data.panels, strict=True):
        c_ct, c_lam = panel.curves
        # the slice's geometry: wi at (theta_i, phi 0), wo in the plane at signed angle x
        wi = _dir(np.full_like(c_ct.x, panel.theta_i), 0.0)
        wo = _dir(np.abs(c_ct.x), np.where(c_ct.x >= 0, 180.0, 0.0))
        assert_allclose(c_ct.y, np.asarray(ct(wi, wo)), rtol=1e-12, atol=1e-14)
        lit = (np.abs(c_lam.x) < 90.0)[:, None]  # 0 at the horizon itself
        assert_allclose(c_lam.y, np.where(lit, np.array([0.2, 0.4, 0.6]) / np.pi, 0.0), rtol=1e-12)
        assert c_ct.x.min() == -90.0 and c_ct.x.max() == 90.0
        assert np.any(np.abs(c_ct.x - panel.theta_i) < 1e-2)  # the crowd at the mirror direction
        # the artists draw exactly those arrays: 2 sources x 3 channels, source-major
        lines = [ln for ln in ax.lines if len(ln.get_xdata()) == c_ct.x.size]
        assert len(lines) == 6
        for k, (curve, ch) in enumerate((c, ch) for c in (c_ct, c_lam) for ch in range(3)):
            assert_allclose(lines[k].get_xdata(), curve.x)
            assert_allclose(lines[k].get_ydata(), curve.y[:, ch])
        assert ax.get_yscale() == "log"
        assert "sr" in axes[0].get_ylabel() and "degrees" in ax.get_xlabel()


def test_slice_points_are_exactly_the_samples_within_the_plane_tolerance():
    """Samples built at known offsets from the plane: those within 2° in theta_i and in
    the angle to the plane of incidence are drawn, at their signed theta_o, and no other."""
    rng = np.random.default_rng(3)
    d_theta = np.array([0.0, 1.5, -1.9, 2.5, -3.0, 0.5, 0.0, 1.0])  # theta_i - 40°
    d_plane = np.array([0.0, -1.5, 1.9, 0.0, 0.0, 2.6, -4.0, 0.5])  # wo's angle to the plane
    t = np.array([35.0, -20.0, 60.0, 10.0, 45.0, 5.0, 70.0, -75.0])  # signed in-plane angle
    phi = rng.uniform(0.0, 360.0, t.size)  # the light's azimuth (isotropy: immaterial)
    wi = _dir(40.0 + d_theta, phi)
    # wo: the in-plane direction at t (mirror side > 0), tilted out of the plane by d_plane
    p, d = np.radians(phi), np.radians(d_plane)
    along = np.stack([np.cos(p), np.sin(p), 0 * p], -1)  # horizontal unit toward the light
    across = np.stack([-np.sin(p), np.cos(p), 0 * p], -1)
    up = np.array([0.0, 0.0, 1.0])
    tr = np.radians(t)[:, None]
    in_plane = -np.sin(tr) * along + np.cos(tr) * up
    wo = np.cos(d)[:, None] * in_plane + np.sin(d)[:, None] * across
    values = rng.uniform(0.1, 1.0, (t.size, 3))
    weight = rng.uniform(0.5, 2.0, t.size)
    s = bf.Samples(wi, wo, values, weight=weight)
    fig = plot.slice(s, _ct(), theta_i=40.0, tol=2.0)
    (panel,) = fig.plot_data.panels
    (points,) = panel.points
    expected = np.flatnonzero((np.abs(d_theta) <= 2.0) & (np.abs(d_plane) <= 2.0))
    np.testing.assert_array_equal(points.index, expected)
    theta_o = np.degrees(np.arccos(np.cos(tr[:, 0]) * np.cos(d)))
    assert_allclose(points.x, (np.sign(t) * theta_o)[expected], rtol=1e-9)
    assert_allclose(points.y, values[expected])
    assert_allclose(points.weight, weight[expected])
    # the scatter artists: one per channel, at (signed theta_o, value)
    scatters = fig.axes[0].collections
    assert len(scatters) == 3
    for ch, sc in enumerate(scatters):
        assert_allclose(sc.get_offsets(), np.stack([points.x, values[expected, ch]], -1))


def test_polar_draws_f_cos_theta_o():
    ct = _ct()
    fig = plot.polar(ct, theta_i=50.0, channel="g")
    (panel,) = fig.plot_data.panels
    (curve,) = panel.curves
    wi = _dir(np.full_like(curve.x, 50.0), 0.0)
    wo = _dir(np.abs(curve.x), np.where(curve.x >= 0, 180.0, 0.0))
    expected = np.asarray(ct(wi, wo)) * np.cos(np.radians(curve.x))[:, None]
    assert_allclose(curve.y, expected, rtol=1e-12, atol=1e-14)
    (line,) = [ln for ln in fig.axes[0].lines if len(ln.get_xdata()) == curve.x.size]
    assert_allclose(line.get_xdata(), np.radians(curve.x))
    assert_allclose(line.get_ydata(), expected[:, 1])  # channel g only


def test_halfdiff_map_is_the_model_at_merl_cell_centres():
    ct, lam = _ct(), bf.Lambert(kd=[0.2, 0.4, 0.6])
    fig = plot.halfdiff(lam, ct)
    data = fig.plot_data
    # MERL's cell centres: theta_h on the square-root scale, theta_d uniform
    th = ((np.arange(90) + 0.5) / 90) ** 2 * 90.0
    td = np.arange(90) + 0.5
    assert_allclose(data.theta_h, th)
    assert_allclose(data.theta_d, td)
    # Rusinkiewicz at phi_h = 0, phi_d = 90°: wi is the difference vector (0, sin td, cos td)
    # rotated by theta_h about y, wo its mirror image about the half vector
    T, D = np.meshgrid(np.radians(th), np.radians(td))
    wi = np.stack([np.cos(D) * np.sin(T), np.sin(D), np.cos(D) * np.cos(T)], -1)
    h = np.stack([np.sin(T), 0 * T, np.cos(T)], -1)
    wo = 2 * np.sum(wi * h, -1, keepdims=True) * h - wi
    above = (wi[..., 2] > 0) & (wo[..., 2] > 0)
    ref, fit, ratio = data.panels
    assert (ref.kind, fit.kind, ratio.kind) == ("map", "map", "ratio")
    f_ct = np.asarray(ct(wi, wo))
    assert_allclose(fit.f[above], f_ct[above], rtol=1e-10, atol=1e-14)
    assert np.all(np.isnan(fit.f[~above]))
    assert_allclose(fit.y[above], f_ct[above] @ LUMINANCE, rtol=1e-10, atol=1e-14)
    y_lam = np.full(above.shape, 0.2126 * 0.2 + 0.7152 * 0.4 + 0.0722 * 0.6) / np.pi
    ok = above & (f_ct @ LUMINANCE > 0)
    assert_allclose(ratio.y[ok], np.log10(f_ct[ok] @ LUMINANCE / y_lam[ok]), rtol=1e-9)
    # the meshes drawn hold those values (the value maps masked where not positive)
    meshes = [a.collections[0] for a in fig.axes[:3]]
    assert_allclose(np.asarray(meshes[1].get_array()).reshape(90, 90)[above], fit.y[above])
    assert_allclose(np.asarray(meshes[2].get_array()).reshape(90, 90)[ok], ratio.y[ok])


def test_lobe3d_is_f_cos_theta_o_about_the_mirror_direction():
    ct = _ct()
    data = plot.lobe_data(ct, theta_i=35.0)  # what lobe3d draws (the matrix above draws it)
    (lobe,) = data.lobes
    assert_allclose(data.wi, _dir(35.0, 0.0))
    mirror = _dir(35.0, 180.0)
    # rows at angle alpha from the mirror direction, unit vectors
    assert_allclose(np.linalg.norm(lobe.wo, axis=-1), 1.0, rtol=1e-12)
    angle = np.degrees(np.arccos(np.clip(lobe.wo @ mirror, -1, 1)))
    assert_allclose(angle, np.broadcast_to(data.alpha[:, None], angle.shape), atol=1e-5)
    f = np.asarray(ct(np.broadcast_to(data.wi, lobe.wo.shape), lobe.wo))
    assert_allclose(lobe.f, f, rtol=1e-12, atol=1e-14)
    assert_allclose(lobe.rho, np.maximum(f @ LUMINANCE * lobe.wo[..., 2], 0.0), atol=1e-14)
    assert np.all(lobe.rho[lobe.wo[..., 2] <= 0] == 0)


def test_albedo_curve_matches_an_independent_quadrature():
    ct = bf.CookTorrance(kd=[0.1, 0.3, 0.5], ks=[0.9, 0.7, 0.5], m=0.4, eta=1.5)
    lam = bf.Lambert(kd=[0.2, 0.4, 0.6])
    angles = np.array([0.0, 25.0, 50.0, 70.0])
    fig = plot.albedo(ct, lam, theta_i=angles)
    c_ct, c_lam = fig.plot_data.curves
    wo, dw = hemisphere_grid(180, 180)  # midpoint rule over the viewer's hemisphere
    wi = np.broadcast_to(_dir(angles, 0.0)[:, None], (angles.size,) + wo.shape)
    f = np.asarray(ct(wi, np.broadcast_to(wo, wi.shape)))  # (V, n, C), one call
    expected = np.einsum("vnc,n->vc", f, wo[:, 2] * dw)
    assert_allclose(c_ct.y, expected, atol=1e-3)
    assert_allclose(c_lam.y, np.broadcast_to([0.2, 0.4, 0.6], (4, 3)), atol=1e-3)
    assert_allclose(c_ct.x, angles)
    ax = fig.axes[0]
    assert_allclose(ax.lines[0].get_ydata(), c_ct.y[:, 0])
    bound = [ln for ln in ax.lines if ln.get_label() == "energy bound"]
    assert len(bound) == 1 and np.all(np.asarray(bound[0].get_ydata()) == 1.0)


def test_a_constant_merl_table_slices_to_its_value():
    value = np.array([0.05, 0.1, 0.2])
    table = bf.MerlTable(np.array(np.broadcast_to(value[:, None, None, None], (3, 90, 90, 180))))
    (panel,) = plot.slice(table, theta_i=30.0).plot_data.panels
    (curve,) = panel.curves
    assert curve.measured
    inside = np.abs(curve.x) < 89.9  # cells at the horizon itself read 0
    assert_allclose(curve.y[inside], np.broadcast_to(value, curve.y[inside].shape))


def test_residuals_are_the_weighted_metric_residuals_over_the_fit_domain(sources):
    ct = _ct()
    fit = sources["fit"]  # max_theta 70, metric cosine-weighted, the model ct itself
    rng = np.random.default_rng(5)
    n = 400
    wi = _dir(rng.uniform(0, 85, n), rng.uniform(0, 360, n))
    wo = _dir(rng.uniform(0, 85, n), rng.uniform(0, 360, n))
    values = rng.uniform(0.05, 1.0, (n, 3))
    weight = rng.uniform(0.5, 2.0, n)
    s = bf.Samples(wi, wo, values, weight=weight)
    fig = plot.residuals(fit, s)
    data = fig.plot_data
    low = np.minimum(wi[:, 2], wo[:, 2])
    inside = np.flatnonzero(low >= np.cos(np.radians(70.0)))
    np.testing.assert_array_equal(data.index, inside)
    cos_i = wi[inside, 2][:, None]
    r = weight[inside, None] * (np.asarray(ct(wi[inside], wo[inside])) - values[inside]) * cos_i
    assert_allclose(data.r, r, rtol=1e-10, atol=1e-14)
    assert_allclose(data.rms, np.sqrt(np.mean(r**2, axis=0)), rtol=1e-10)
    assert_allclose(data.y, r @ LUMINANCE, rtol=1e-10, atol=1e-14)
    order = np.argsort(np.abs(data.y))
    scatter = fig.axes[0].collections[0]
    assert_allclose(scatter.get_array(), data.y[order])
    assert data.metric == "cosine-weighted" and data.max_theta == 70.0


def test_save_writes_png_svg_pdf_and_refuses_other_extensions(tmp_path):
    fig = plot.slice(bf.Lambert(), theta_i=30.0)
    magic = {".png": b"\x89PNG", ".svg": b"<?xml", ".pdf": b"%PDF"}
    for ext, head in magic.items():
        out = plot.save(fig, tmp_path / f"f{ext}")
        with open(out, "rb") as fh:
            assert fh.read(len(head)) == head
    with pytest.raises(ValueError, match="extension"):
        plot.save(fig, tmp_path / "f.jpg")


# -- the command line --------------------------------------------------------------------


@pytest.fixture(scope="module")
def files(tmp_path_factory, sources):
    """A fit JSON and a CSV of the samples it describes."""
    root = tmp_path_factory.mktemp("cli")
    fit = root / "ct.json"
    fit.write_text(json.dumps(_fit_dict(_ct(), max_theta=80.0)))
    csv = root / "scan.csv"
    bf.save(sources["samples"], csv)
    return {"fit": str(fit), "csv": str(csv), "root": root}


def test_cli_plot_draws_each_kind(files, capsys):
    root = files["root"]
    cases = [
        ["slice", files["fit"], files["csv"], "--theta-i", "30,60", "--log"],
        ["polar", files["fit"], "--channel", "g"],
        ["lobe3d", files["fit"], "--theta-i", "45"],
        ["halfdiff", files["csv"], files["fit"]],
        ["albedo", files["fit"]],
        ["residuals", files["fit"], files["csv"]],
    ]
    for k, argv in enumerate(cases):
        out = root / f"{argv[0]}{k}.png"  # SVG and PDF: test_save_writes_png_svg_pdf...
        assert main(["plot", *argv, "--out", str(out)]) == 0, argv
        assert out.stat().st_size > 0
        assert f"wrote {out}" in capsys.readouterr().out


def test_cli_report_writes_one_page(files, capsys):
    out = files["root"] / "report.png"
    argv = ["report", files["fit"], "--data", files["csv"], "--size", "24", "--out", str(out)]
    assert main(argv) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, words",
    [
        (["plot", "spiral", "{fit}", "--out", "{root}/x.png"], "unknown kind 'spiral'"),
        (["plot", "slice", "{root}/missing.json", "--out", "{root}/x.png"], "no such file"),
        (["plot", "slice", "{fit}", "--theta-i", "95", "--out", "{root}/x.png"], "[0, 90)"),
        (["plot", "slice", "{fit}", "--theta-i", "a,b", "--out", "{root}/x.png"], "--theta-i"),
        (["plot", "slice", "{fit}", "--out", "{root}/x.jpg"], "extension"),
        (["plot", "slice", "{fit}", "--channel", "q", "--out", "{root}/x.png"], "channel"),
        (["plot", "residuals", "{fit}", "--out", "{root}/x.png"], "two sources"),
        (["plot", "albedo", "{csv}", "--out", "{root}/x.png"], "scattered samples"),
        (["report", "{root}/missing.json", "--out", "{root}/r.png"], "no such file"),
        (["report", "{fit}", "--data", "{root}/none.csv", "--out", "{root}/r.png"], "no such"),
        (["report", "{csv}", "--out", "{root}/r.png"], "fit JSON"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_status_1(argv, words, files, capsys):
    argv = [a.format(**files) for a in argv]
    assert main(argv) == 1
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"brdffit {argv[0]}: error: ")
    assert words in lines[0]
