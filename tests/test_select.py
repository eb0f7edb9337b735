"""Model selection (brdffit.select, brdffit select) and the scene JSON it renders in.

Independent facts used: CIEDE2000 by colour-science called here on hand-made pixels and on
the images select compared; ΔE00 of a chosen model against the *true* model, rendered by
the renderer and converted by colour-science in this file; AIC/BIC from residuals
recomputed in numpy; an environment map's irradiance against its integral in closed form.

The environment map of these tests is procedural (:func:`_sky`: a blue-white gradient sky
with a small warm sun), written as an EXR by OpenEXR; no photographic map is shipped.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import brdffit as bf
from brdffit.cli import main
from brdffit.select import DEFAULT_CANDIDATES, dropped_terms, model_terms, parse_candidates
from brdffit.select._selection import COST_TIE

GEOMETRY = dict(theta_i=(10.0, 30.0, 50.0, 70.0), n_theta_o=8, n_phi_o=12)
SIZE = 40  # image side of every comparison in this file: one compiled render per model
FOLDS = 3


def _geometry():
    """A hemisphere rig: 4 light elevations, the detector on an 8 x 12 grid (384 pairs)."""
    ti, to, po = np.meshgrid(
        np.radians(GEOMETRY["theta_i"]),
        np.radians((np.arange(GEOMETRY["n_theta_o"]) + 0.5) * 90.0 / GEOMETRY["n_theta_o"]),
        np.radians(np.arange(GEOMETRY["n_phi_o"]) * 360.0 / GEOMETRY["n_phi_o"]),
        indexing="ij",
    )
    ti, to, po = ti.ravel(), to.ravel(), po.ravel()
    wi = np.stack([np.sin(ti), np.zeros_like(ti), np.cos(ti)], -1)
    wo = np.stack([np.sin(to) * np.cos(po), np.sin(to) * np.sin(po), np.cos(to)], -1)
    return wi, wo


def _measure(model, noise: float, seed: int = 0) -> bf.Samples:
    """The model on the rig, times ``1 + noise * N(0, 1)`` per value (relative noise)."""
    wi, wo = _geometry()
    f = np.asarray(model(wi, wo), np.float64)
    f = np.broadcast_to(f, (len(wi), 3)) if f.shape[-1] == 1 else f
    f = f * (1.0 + noise * np.random.default_rng(seed).standard_normal(f.shape))
    return bf.Samples(wi, wo, f)


def _lab(rgb):
    import colour

    d65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    with colour.domain_range_scale("reference"):
        return colour.XYZ_to_Lab(colour.RGB_to_XYZ(rgb, "sRGB"), d65)


def _independent_p95(truth, model, scene=None) -> float:
    """p95 ΔE00 of ``model`` against ``truth`` in the default scene, computed here.

    Both rendered by the exact sphere; lit pixels from the sphere's analytic normal
    (``n.l > 0.02`` and ``n.v > 0.02``); one exposure putting the truth's 99th-percentile
    Y at 0.8; colour-science's CIE 2000 on the Lab of both.
    """
    import colour

    scene = scene or bf.default_scene()
    a = np.asarray(bf.exact(truth, None, scene, size=SIZE, dtype=np.float64))
    b = np.asarray(bf.exact(model, None, scene, size=SIZE, dtype=np.float64))
    a, b = (np.repeat(x, 3, -1) if x.shape[-1] == 1 else x for x in (a, b))  # grey -> RGB
    c = -1.1 + (np.arange(SIZE) + 0.5) * 2.2 / SIZE
    x, y = np.meshgrid(c, -c)
    z = np.sqrt(np.maximum(1 - x * x - y * y, 0.0))
    n = np.stack([x, y, z], -1)
    lit = np.zeros((SIZE, SIZE), bool)
    for light in scene.lights:
        lit |= (n @ np.asarray(light.direction) > 0.02) & (z > 0.02)
    lit &= x * x + y * y < 1
    with colour.domain_range_scale("reference"):
        ya = colour.RGB_to_XYZ(a[lit], "sRGB")[:, 1]
    k = 0.8 / np.percentile(ya, 99)
    de = colour.delta_E(_lab(a[lit] * k), _lab(b[lit] * k), method="CIE 2000")
    return float(np.percentile(de, 95))


# -- candidates and terms (no fits) ----------------------------------------------------------


def test_candidates_parse_names_pairs_and_command_line_forms():
    cands = parse_candidates(None)
    labels = [c.label for c in cands]
    assert labels == [
        "lambert",
        "oren-nayar",
        "blinn-phong",
        "cook-torrance[fresnel=schlick]",
        "cook-torrance",
        "cook-torrance[per_channel=eta]",
        "ggx",
        "ggx-conductor",
        "abc",
        "lambert+ggx+ggx",
    ]
    a = parse_candidates("lambert,cook-torrance:fresnel=schlick,cook-torrance:per_channel=eta")
    b = parse_candidates(["lambert", ("cook-torrance", {"fresnel": "schlick"}),
                          "cook-torrance[per_channel=eta]"])  # fmt: skip
    assert [c.label for c in a] == [c.label for c in b]
    assert a[2].fit_options == {"per_channel": ("eta",)} and a[1].model_options == {
        "fresnel": "schlick"
    }
    with pytest.raises(ValueError, match="empty"):
        parse_candidates([])
    with pytest.raises(ValueError, match="unknown model 'gxx'"):
        parse_candidates("lambert,gxx")
    with pytest.raises(ValueError, match="twice"):
        parse_candidates("ggx,ggx")


def test_dropped_terms_name_what_the_cheaper_model_leaves_out():
    schlick = bf.CookTorrance(fresnel="schlick")
    per_channel = bf.CookTorrance(eta=[1.5, 1.6, 1.7])
    two = bf.model_class("lambert+ggx+ggx")()
    conductor = bf.GGXConductor()
    union = {"diffuse": True, "rough_diffuse": True, "lobes": 2, "fresnel": "conductor",
             "eta_per_channel": True}  # fmt: skip
    assert model_terms(two)["lobes"] == 2 and model_terms(two)["fresnel"] == "full"
    assert model_terms(per_channel)["eta_per_channel"]
    assert model_terms(conductor)["fresnel"] == "conductor"
    assert model_terms(bf.OrenNayar())["rough_diffuse"]
    said = dropped_terms(model_terms(schlick), union)
    for words in ("Schlick suffices", "a shared eta suffices", "the second lobe is not needed",
                  "Lambertian diffuse suffices"):  # fmt: skip
        assert any(words in s for s in said), said
    assert dropped_terms(model_terms(bf.Lambert()), union)[-1] == "no specular lobe is needed"
    assert dropped_terms(model_terms(two), model_terms(two)) == []


# -- ΔE00 against colour-science --------------------------------------------------------------


def test_delta_e00_matches_colour_science_on_a_hand_made_pair():
    import colour

    a = np.array([[[0.2, 0.3, 0.4], [0.9, 0.1, 0.1]], [[0.05, 0.05, 0.05], [0.5, 0.5, 0.2]]])
    b = a * np.array([1.02, 1.0, 0.97]) + np.array([[[0.0, 0.01, 0.0]]])
    want = colour.delta_E(_lab(a), _lab(b), method="CIE 2000")
    assert np.allclose(bf.delta_e00(a, b), want, rtol=1e-12, atol=1e-12)
    # Sharma, Wu & Dalal (2005), pair 1: the published 2.0425
    got = colour.delta_E(np.array([50, 2.6772, -79.7751]), np.array([50, 0, -82.7485]),
                         method="CIE 2000")  # fmt: skip
    assert abs(float(got) - 2.0425) < 1e-4


# -- selections --------------------------------------------------------------------------------

# Two rungs, and one sample geometry for every table of this file: compiling a model's
# fit dominates the time (about 10 s per model on an idle 2-core machine, several times
# that on a loaded one), and the same model on the same shapes compiles once.
LADDER = ["lambert", "ggx"]
GGX_TRUTH = bf.GGX(kd=[0.35, 0.25, 0.15], ks=[0.8, 0.8, 0.8], alpha=0.15, eta=1.5)


@pytest.fixture(scope="module")
def ggx_selections():
    return {noise: bf.select(_measure(GGX_TRUTH, noise, seed=1), LADDER, folds=FOLDS, size=SIZE)
            for noise in (0.005, 0.02)}  # fmt: skip


@pytest.mark.parametrize("noise", [0.005, 0.02])
def test_picks_the_true_model_or_a_cheaper_one_that_looks_the_same(ggx_selections, noise):
    sel = ggx_selections[noise]
    assert sel.qualified and sel.chosen is not None
    chosen = sel.chosen
    assert chosen.converged and chosen.delta_e_p95 <= 1.0
    if chosen.label != "ggx":  # cheaper, and then it must look the same as the truth
        assert chosen.ns_per_sample <= sel["ggx"].ns_per_sample
        assert _independent_p95(GGX_TRUTH, chosen.fit.model) <= 1.0
    # Lambert misses the highlight: rejected, and by the independent measure too
    assert not sel["lambert"].qualifies
    assert _independent_p95(GGX_TRUTH, sel["lambert"].fit.model) > 1.0
    # no qualifying candidate is cheaper than the chosen one beyond the timing tie
    for c in sel.candidates:
        if c.qualifies:
            assert c.ns_per_sample * (1 + COST_TIE) >= chosen.ns_per_sample


def test_reported_figures_agree_with_independent_computations(ggx_selections):
    import colour

    sel = ggx_selections[0.02]
    s = _measure(GGX_TRUTH, 0.02, seed=1)
    for c in sel.candidates:
        fid = c.fidelity
        lit = np.isfinite(fid.delta_e)
        de = colour.delta_E(_lab(fid.measured_image[lit]), _lab(fid.fit_image[lit]),
                            method="CIE 2000")  # fmt: skip
        assert math.isclose(c.delta_e_p95, float(np.percentile(de, 95)), rel_tol=1e-9)
        assert math.isclose(c.delta_e_mean, float(np.mean(de)), rel_tol=1e-9)
        # AIC/BIC from the lightness residuals recomputed here (REFERENCE §10)
        wi, wo = np.asarray(s.wi), np.asarray(s.wo)
        inside = np.minimum(wi[:, 2], wo[:, 2]) >= math.cos(math.radians(80.0 + 1e-9))
        f = np.asarray(c.fit.model(wi[inside], wo[inside]), np.float64)
        cos_i = wi[inside, 2:3]
        r = np.cbrt(f * cos_i) - np.cbrt(np.asarray(s.values)[inside] * cos_i)
        n, rss = r.size, float(np.sum(r * r))
        k = sum(np.size(c.fit.params[p]) for p in c.fit.free)
        assert math.isclose(c.aic, n * math.log(rss / n) + 2 * k, rel_tol=1e-6)
        assert math.isclose(c.bic, n * math.log(rss / n) + k * math.log(n), rel_tol=1e-6)
        assert np.all(np.asarray(c.rmse_heldout) >= 0.9 * np.asarray(c.rmse_train))
    # chosen again at a loose threshold: everything qualifies and the cheapest wins
    loose = sel.with_threshold(1e3)
    assert loose.chosen.label == "lambert" and sel.chosen.label == "ggx"
    assert all(c.qualifies for c in loose.candidates) and loose.qualified
    d = sel.to_dict()
    json.dumps(d)  # JSON-ready
    assert d["chosen"] == sel.chosen.label and d["threshold"] == 1.0
    for row in d["candidates"]:
        for key in ("model", "converged", "params", "stderr", "rmse_train", "rmse_heldout",
                    "aic", "bic", "ns_per_sample", "delta_e_mean", "delta_e_p95"):  # fmt: skip
            assert key in row


def test_a_lambertian_table_picks_lambert():
    sel = bf.select(_measure(bf.Lambert(kd=[0.6, 0.5, 0.3]), 0.01, seed=2), LADDER,
                    folds=FOLDS, size=SIZE)  # fmt: skip
    assert sel.chosen.label == "lambert"
    assert sel.qualified
    assert "no specular lobe is needed" in sel.dropped


def _two_lobes():
    """Lambert, a sharp GGX highlight, and a broad second lobe with eta = 1.01: its Fresnel
    factor is ~2.5e-5 at normal incidence and near 1 only toward grazing theta_d, so the
    second lobe shows only where light and view are far apart."""
    return bf.model_class("lambert+ggx+ggx")(**{
        "lambert.kd": 0.3, "ggx.ks": 0.5, "ggx.alpha": 0.08, "ggx.eta": 1.5,
        "ggx2.ks": 40.0, "ggx2.alpha": 0.4, "ggx2.eta": 1.01,
    })  # fmt: skip


def test_one_lobe_is_accepted_only_where_the_scene_never_shows_the_second():
    truth = _two_lobes()
    samples = _measure(truth, 0.005, seed=3)
    camera = bf.default_scene().camera
    frontal = bf.Scene(camera=camera, lights=(bf.DirectionalLight((0, 0, 1), np.pi),))
    back = math.radians(150.0)  # a light behind the sphere: theta_d up to 75 degrees
    showing = bf.Scene(camera=camera, lights=(
        bf.DirectionalLight((math.sin(back), 0, math.cos(back)), np.pi),
        bf.DirectionalLight((0, 0, 1), np.pi),
    ))  # fmt: skip
    # the measurement itself is the reference image (as a MerlTable would be)
    kw = dict(folds=FOLDS, size=SIZE, reference=truth)
    hidden = bf.select(samples, ["ggx"], scene=frontal, **kw)
    shown = bf.select(samples, ["ggx"], scene=showing, **kw)
    # a frontal light sees theta_d = 0 at every pixel: the one-lobe fit looks the same
    assert hidden.qualified and hidden.chosen.label == "ggx"
    assert _independent_p95(truth, hidden.chosen.fit.model, frontal) <= 1.0
    # the light from behind shows the second lobe: the one-lobe fit is rejected
    assert not shown.qualified and "no candidate reaches" in shown.message
    assert _independent_p95(truth, shown.chosen.fit.model, showing) > 1.0


def test_bad_threshold_and_samples():
    s = _measure(bf.Lambert(), 0.0)
    with pytest.raises(ValueError, match="threshold"):
        bf.select(s, ["lambert"], threshold=0)
    with pytest.raises(ValueError, match="samples"):
        bf.select(np.zeros((3, 3)), ["lambert"])
    with pytest.raises(ValueError, match="empty"):
        bf.select(s, [])
    with pytest.raises(ValueError, match="scene"):
        bf.select(s, ["lambert"], scene="scene.json")


# -- the scene file ------------------------------------------------------------------------


def _sky(h=16, w=32):
    """A procedural equirectangular sky: zenith blue to horizon white, a warm sun, dark
    ground."""
    theta = np.pi * (np.arange(h) + 0.5) / h
    t = np.clip(np.cos(theta), 0, 1)[:, None, None]
    img = np.broadcast_to(t * np.array([0.3, 0.5, 1.0]) + (1 - t) * np.array([1.0, 1.0, 1.0]),
                          (h, w, 3)).copy()  # fmt: skip
    img[theta > np.pi / 2] = 0.05
    img[3, 10] = [40.0, 30.0, 20.0]  # the sun
    return img.astype(np.float32)


def _write_scene(tmp_path, d, name="scene.json"):
    p = tmp_path / name
    p.write_text(json.dumps(d))
    return p


def test_environment_lights_integrate_the_map():
    # a uniform map L = 1: the irradiance on any surface is pi (cos integrated over a
    # hemisphere); systematic sampling of 256 draws gets it within 3 %
    lights = bf.environment_lights(np.ones((32, 64, 3)), 256)
    assert len(lights) <= 256
    d = np.array([np.asarray(x.direction) for x in lights])
    e = np.array([np.asarray(x.irradiance) for x in lights])
    for n in ([0, 0, 1], [0, 1, 0], [1, 0, 0], [0, -0.6, 0.8]):
        got = (e * np.maximum(d @ np.asarray(n, float), 0)[:, None]).sum(0)
        assert np.allclose(got, np.pi, rtol=0.03), (n, got)
    # one bright pixel: one light, toward that pixel, E = L times the pixel's solid angle
    img = np.zeros((8, 16, 3))
    img[2, 5] = [3.0, 2.0, 1.0]
    (light,) = bf.environment_lights(img, 10)
    theta, phi = math.pi * 2.5 / 8, 2 * math.pi * 5.5 / 16 - math.pi
    want = [math.sin(theta) * math.sin(phi), math.cos(theta), math.sin(theta) * math.cos(phi)]
    assert np.allclose(np.asarray(light.direction), want)
    omega = (2 * math.pi / 16) * (math.pi / 8) * math.sin(theta)
    assert np.allclose(np.asarray(light.irradiance), np.array([3.0, 2.0, 1.0]) * omega)


def test_scene_file_reads_camera_lights_environment_and_object(tmp_path):
    bf.write_exr(_sky(), tmp_path / "sky.exr")
    p = _write_scene(tmp_path, {
        "camera": {"type": "perspective", "fov_deg": 35, "eye": [0, 0, 5]},
        "image": {"size": 32},
        "exposure": {"ev": 1},
        "lights": [
            {"type": "directional", "direction": [0, 0, 1], "irradiance": [3, 3, 3]},
            {"type": "point", "position": [2, 2, 4], "intensity": 10},
            {"type": "environment", "path": "sky.exr", "lights": 48},
        ],
    })  # fmt: skip
    spec = bf.read_scene(p)
    assert spec.size == 32 and spec.exposure == 2.0 and spec.mesh is None
    assert isinstance(spec.scene.camera, bf.PerspectiveCamera)
    n_env = spec.description["lights"]["environment"][0]["lights"]
    assert 1 <= n_env <= 48 and len(spec.scene.lights) == 2 + n_env
    assert isinstance(spec.scene.lights[1], bf.PointLight)
    # the sun's pixel carries the most irradiance of the environment's lights
    env = spec.scene.lights[2:]
    top = max(env, key=lambda x: float(np.sum(np.asarray(x.irradiance))))
    theta, phi = math.pi * 3.5 / 16, 2 * math.pi * 10.5 / 32 - math.pi
    want = [math.sin(theta) * math.sin(phi), math.cos(theta), math.sin(theta) * math.cos(phi)]
    assert np.allclose(np.asarray(top.direction), want)


@pytest.mark.parametrize(
    "scene, field",
    [
        ({"camera": {"type": "fisheye"}}, "camera.type"),
        ({"lights": [{"type": "directional", "direction": [0, 0]}]}, "lights[0].direction"),
        ({"lights": [{"type": "point", "intensity": -1}]}, "lights[0].intensity"),
        ({"lights": [{"type": "environment", "path": "sky.png"}]}, "lights[0].path"),
        ({"lights": [{"type": "environment", "path": "missing.exr"}]}, "lights[0].path"),
        ({"lights": []}, "lights"),
        ({"image": {"size": 2}}, "image.size"),
        ({"exposure": -1}, "exposure"),
        ({"object": {"type": "cube"}}, "object.type"),
        ({"colour": 1}, "colour"),
    ],
)
def test_bad_scene_fields_are_named(tmp_path, scene, field):
    p = _write_scene(tmp_path, scene)
    with pytest.raises(ValueError) as err:
        bf.read_scene(p)
    msg = str(err.value)
    assert msg.startswith(f"{p}: {field}:") and "\n" not in msg, msg


def test_not_an_exr_environment_is_refused(tmp_path):
    (tmp_path / "fake.exr").write_bytes(b"not an exr at all")
    p = _write_scene(tmp_path, {"lights": [{"type": "environment", "path": "fake.exr"}]})
    with pytest.raises(ValueError, match=r"lights\[0\]\.path: .*fake\.exr"):
        bf.read_scene(p)


# -- the command line --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--candidates", ""], "empty"),
        (["--candidates", "lambert,phong2"], "unknown model 'phong2'"),
        (["--scene", "SCENE_BAD"], "camera.type"),
        (["--scene", "SCENE_PNG"], "must be an EXR"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_1(tmp_path, capsys, extra, words):
    table = tmp_path / "t.npz"
    bf.save(_measure(bf.Lambert(), 0.0), table)
    bad = _write_scene(tmp_path, {"camera": {"type": "fisheye"}}, "bad.json")
    png = _write_scene(tmp_path, {"lights": [{"type": "environment", "path": "e.png"}]}, "p.json")
    extra = [{"SCENE_BAD": str(bad), "SCENE_PNG": str(png)}.get(x, x) for x in extra]
    assert main(["select", str(table), *extra]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("brdffit select: error:") and words in err[0]


def test_cli_writes_table_json_and_plots(tmp_path, capsys):
    table = tmp_path / "t.npz"
    bf.save(_measure(bf.Lambert(kd=[0.6, 0.5, 0.3]), 0.01, seed=2), table)
    out, plot, sheet = tmp_path / "s.json", tmp_path / "s.png", tmp_path / "sheet.png"
    rc = main(["select", str(table), "--candidates", "lambert,ggx", "--folds", str(FOLDS),
               "--size", str(SIZE), "--out", str(out), "--plot", str(plot), "--sheet", str(sheet),
               "--quiet"])  # fmt: skip
    assert rc == 0
    text = capsys.readouterr().out
    assert "* lambert" in text and "choice:" in text
    d = json.loads(out.read_text())
    assert d["chosen"] == "lambert" and [c["model"] for c in d["candidates"]] == LADDER
    for p in (plot, sheet):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cayman_runs_through_select():
    """The Cornell cayman.brdf measurement through the default ladder: a converged
    candidate is chosen, one that did not converge is reported so and not chosen, the JSON
    holds every field, every figure is finite. 336 samples: the shape of this file's
    other tables in the fit domain, so the compiled fits are reused."""
    samples = bf.load(Path(__file__).resolve().parent / "data" / "cayman.brdf")
    sel = bf.select(samples, folds=FOLDS, size=SIZE, n_samples=336)
    assert sel.n_samples == 336
    assert sel.chosen is not None and sel.chosen.converged
    d = json.loads(json.dumps(sel.to_dict()))
    names = [c["model"] for c in d["candidates"]]
    labels = [c["label"] for c in d["candidates"]]
    assert len(names) == len(DEFAULT_CANDIDATES) and len(set(labels)) == len(labels)
    # which candidate wins depends on the machine's timings; whichever it is, the JSON names
    # it by its label and its model by the model's name
    assert d["chosen"] == sel.chosen.label and d["chosen"] in labels
    assert d["chosen_model"] == names[labels.index(d["chosen"])]
    assert parse_candidates([d["chosen"]]) == (sel.chosen.candidate,)  # the label reads back
    for row in d["candidates"]:
        for key in ("aic", "bic", "ns_per_sample", "delta_e_mean", "delta_e_p95"):
            assert isinstance(row[key], float) and math.isfinite(row[key])
        for key in ("rmse_train", "rmse_heldout"):
            assert len(row[key]) == 3 and all(math.isfinite(x) and x > 0 for x in row[key])
        assert set(row["params"]) == set(row["stderr"])
    for c in sel.candidates:
        assert c.converged or not c.qualifies


def test_an_obj_object_is_compared_on_the_phong_shaded_mesh(tmp_path):
    from brdffit.select._mesh_fidelity import mesh_fidelity

    ball = bf.icosphere(2)
    v, f = np.asarray(ball.vertices), np.asarray(ball.faces)
    text = "".join(f"v {a:.9f} {b:.9f} {c:.9f}\n" for a, b, c in v)
    text += "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f)
    (tmp_path / "ball.obj").write_text(text)
    spec = bf.read_scene(_write_scene(tmp_path, {"size": 32, "object": {"type": "obj",
                                                                       "path": "ball.obj"}}))
    assert spec.mesh is not None and spec.mesh.n_faces == len(f)
    a, b = bf.Lambert(kd=[0.5, 0.5, 0.5]), bf.Lambert(kd=[0.5, 0.45, 0.5])
    fid = mesh_fidelity(a, b, spec)
    # independently: the Phong-shaded images, exposure from a's 99th-percentile Y over the
    # pixels a lights, colour-science's CIE 2000
    import colour

    ia = np.asarray(bf.phong_shading(a, spec.mesh, spec.scene, size=32, dtype=np.float32), float)
    ib = np.asarray(bf.phong_shading(b, spec.mesh, spec.scene, size=32, dtype=np.float32), float)
    lit = ia[..., 1] > 0
    with colour.domain_range_scale("reference"):
        k = 0.8 / np.percentile(colour.RGB_to_XYZ(ia[lit], "sRGB")[:, 1], 99)
    de = colour.delta_E(_lab(ia[lit] * k), _lab(ib[lit] * k), method="CIE 2000")
    # the probe's lit mask drops pixels with n.l or n.v at or below 0.02 (a thin rim)
    assert abs(fid.n_lit - lit.sum()) <= 0.05 * lit.sum()
    assert math.isclose(fid.delta_e_p95, float(np.percentile(de, 95)), rel_tol=0.03)
    assert fid.delta_e_p95 > 1.0  # a 10 % drop of green is visible


def test_a_merl_table_is_sampled_as_load_reads_the_file(tmp_path):
    from brdffit.select import table_samples

    table = bf.MerlTable.from_model(bf.Lambert(kd=[0.6, 0.5, 0.3]))
    path = tmp_path / "lambert.binary"
    bf.write_merl(np.asarray(table.table), path)
    want = bf.load(path, n=500, seed=4)
    got = table_samples(table, 500, seed=4)
    for name in ("wi", "wo", "values", "weight"):
        assert np.allclose(np.asarray(getattr(got, name)), np.asarray(getattr(want, name)))
