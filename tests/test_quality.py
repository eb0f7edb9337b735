"""Quality presets of brdffit.fit and brdffit.render, and --quality on the CLI.

Independent facts used: the presets as the README's "Quality presets" table documents
them (written out here); the samples and starts a fit reports having used
(``FitResult.n_samples``, ``start_costs``); the true parameters of the measured model;
the renderer's shaders called directly on a mesh of the documented size, and the
ray-cast sphere as the reference image.
"""

import json

import numpy as np
import pytest

import brdffit as bf
from brdffit._quality import FIT_QUALITY, QUALITIES, RENDER_QUALITY, fit_quality, render_quality
from brdffit.cli import main

#: The presets as documented (README "Quality presets", docs/fitting.md, docs/rendering.md).
DOCUMENTED_FIT = {
    "draft": (np.float32, 10_000, 1),
    "default": (None, 100_000, 8),
    "exact": (np.float64, None, 8),
}
DOCUMENTED_RENDER = {
    "draft": ("phong", 8, 1),  # shading, UV-sphere rings, icosphere subdivisions
    "default": ("phong", 32, 3),
    "exact": ("exact", None, None),
}


def test_each_preset_resolves_to_its_documented_settings():
    assert QUALITIES == ("draft", "default", "exact")
    for q, (dtype, n, starts) in DOCUMENTED_FIT.items():
        got = fit_quality(q)
        assert got["dtype"] == (None if dtype is None else np.dtype(dtype))
        assert got["samples"] == n and got["multistart"] == starts
    assert fit_quality(None) == {"dtype": None, "samples": None, "multistart": 8}
    for q, (shading, rings, subdiv) in DOCUMENTED_RENDER.items():
        assert render_quality(q) == {"shading": shading, "tessellation": rings}
        assert render_quality(q, mesh="icosphere") == {"shading": shading, "tessellation": subdiv}
    assert render_quality(None) == {"shading": "phong", "tessellation": None}
    # a mesh the ray caster cannot draw is Phong-shaded by `exact`; its tessellation is its own
    ball = bf.uv_sphere(4)
    assert render_quality("exact", mesh=ball) == {"shading": "phong", "tessellation": None}
    # the CLI's copies, spelled out so that --help does not import JAX
    from brdffit.cli import _fit, _render
    from brdffit.cli._sampling import DEFAULT_SAMPLES

    assert tuple(_fit.QUALITY) == QUALITIES == _render.QUALITIES
    for q, p in _fit.QUALITY.items():
        want = FIT_QUALITY[q]
        assert p["float32"] == (want["dtype"] == "float32")
        assert p["multistart"] == want["multistart"]
        assert p["samples"] == want["samples"]
    assert DEFAULT_SAMPLES == FIT_QUALITY["default"]["samples"]
    assert set(RENDER_QUALITY) == set(QUALITIES)


def test_an_explicit_argument_wins_over_the_preset():
    got = fit_quality("draft", multistart=5, dtype=np.float64)
    assert got == {"dtype": np.float64, "samples": 10_000, "multistart": 5}
    assert fit_quality("exact", dtype=np.float32)["dtype"] == np.float32
    assert render_quality("exact", shading="flat") == {"shading": "flat", "tessellation": None}
    assert render_quality("draft", tessellation=20) == {"shading": "phong", "tessellation": 20}
    assert render_quality("default", shading="gouraud")["tessellation"] == 32


@pytest.mark.parametrize("api", ["fit", "render"])
def test_a_bad_name_is_a_one_line_error_naming_the_allowed_values(api):
    call = {
        "fit": lambda: bf.fit(bf.Samples(np.eye(3), np.eye(3), np.ones((3, 3))), quality="fast"),
        "render": lambda: bf.render(bf.Lambert(kd=[0.5, 0.5, 0.5]), quality="fast"),
    }[api]
    with pytest.raises(ValueError) as err:
        call()
    text = str(err.value)
    assert "\n" not in text and f"`{api}(quality=...)`" in text and "'fast'" in text
    assert all(f"'{q}'" in text for q in QUALITIES)


def _blinn_phong_table(n: int) -> tuple[bf.Samples, dict]:
    """A noiseless Blinn-Phong on ``n`` random upper-hemisphere pairs."""
    truth = {"kd": [0.3, 0.2, 0.1], "ks": [0.5, 0.5, 0.5], "shininess": 40.0}
    rng = np.random.default_rng(3)
    d = rng.normal(size=(2, n, 3))
    d[..., 2] = np.abs(d[..., 2]) + 0.6  # mostly inside the 80° fit domain
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    f = np.asarray(bf.BlinnPhong(**truth)(d[0], d[1]), np.float64)
    return bf.Samples(d[0], d[1], f), truth


def test_draft_fits_fewer_samples_from_fewer_starts_and_an_explicit_count_wins():
    samples, truth = _blinn_phong_table(12_000)
    n_domain = int(np.sum(np.minimum(samples.wi[:, 2], samples.wo[:, 2])
                          >= np.cos(np.radians(80.0 + 1e-9))))  # fmt: skip
    assert n_domain > 10_000  # so that the preset's count is what limits the fit
    draft = bf.fit(samples, "blinn-phong", quality="draft")
    assert draft.n_samples == 10_000 and len(draft.start_costs) == 1
    # a correct fit all the same (float32: to a float32 fit's precision)
    for k, v in truth.items():
        assert np.allclose(draft.params[k], v, rtol=2e-3), (k, draft.params[k])
    # an explicit multistart and dtype win; the preset's sample count still holds
    more = bf.fit(samples, "blinn-phong", quality="draft", multistart=4, dtype=np.float64)
    assert more.n_samples == 10_000 and len(more.start_costs) == 4
    for k, v in truth.items():
        assert np.allclose(more.params[k], v, rtol=1e-6), (k, more.params[k])


def _rel_error(img, ref, lit):
    return float(np.sqrt(np.mean((img[lit] - ref[lit]) ** 2) / np.mean(ref[lit] ** 2)))


def test_render_presets_draw_the_documented_mesh_and_err_in_order():
    model = bf.CookTorrance(kd=[0.1, 0.1, 0.1], ks=[0.9, 0.9, 0.9], m=0.3, eta=1.5)
    scene = bf.default_scene()
    kw = dict(size=32, dtype=np.float32)
    ref = np.asarray(bf.exact(model, None, scene, **kw))
    lit = ref.sum(-1) > 0
    draft = np.asarray(bf.render(model, quality="draft", **kw))
    default = np.asarray(bf.render(model, quality="default", **kw))
    exact = np.asarray(bf.render(model, quality="exact", **kw))
    # the documented meshes: 8 rings (224 faces) and 32 rings (3,968 faces)
    small, large = bf.uv_sphere(8), bf.uv_sphere(32)
    assert (small.n_faces, large.n_faces) == (224, 3968)
    assert np.allclose(draft, np.asarray(bf.phong_shading(model, small, scene, **kw)), atol=1e-6)
    assert np.allclose(default, np.asarray(bf.phong_shading(model, large, scene, **kw)), atol=1e-6)
    assert np.allclose(exact, ref, atol=1e-6)
    # the cheaper mesh errs more against the ray-cast sphere
    assert _rel_error(draft, ref, lit) > _rel_error(default, ref, lit) > 0
    # a given Mesh under `exact` is Phong-shaded, as it is
    on_mesh = np.asarray(bf.render(model, mesh=small, quality="exact", **kw))
    assert np.allclose(on_mesh, draft, atol=1e-6)


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """A CSV table of a Lambertian and its `brdffit fit --quality draft` JSON."""
    d = tmp_path_factory.mktemp("quality")
    rng = np.random.default_rng(0)
    wi = rng.normal(size=(300, 3))
    wo = rng.normal(size=(300, 3))
    wi[:, 2], wo[:, 2] = np.abs(wi[:, 2]) + 0.1, np.abs(wo[:, 2]) + 0.1
    wi /= np.linalg.norm(wi, axis=1, keepdims=True)
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    table = d / "matte.csv"
    bf.save(bf.Samples(wi, wo, np.tile([0.5 / np.pi, 0.4 / np.pi, 0.3 / np.pi], (300, 1))), table)
    out = d / "matte.json"
    rc = main(["fit", str(table), "--model", "lambert", "--quality", "draft", "--out", str(out),
               "--no-progress"])  # fmt: skip
    assert rc == 0
    return table, out


def test_cli_fit_records_the_preset_and_an_explicit_option_wins(fitted, tmp_path):
    table, out = fitted
    opts = json.loads(out.read_text())["source"]["options"]
    assert opts["dtype"] == "float32" and opts["multistart"] == 1
    kd = json.loads(out.read_text())["params"]["kd"]
    assert np.allclose(kd, [0.5, 0.4, 0.3], rtol=1e-4)
    again = tmp_path / "again.json"
    rc = main(["fit", str(table), "--model", "lambert", "--quality", "draft", "--multistart", "3",
               "--out", str(again), "--no-progress"])  # fmt: skip
    assert rc == 0
    opts = json.loads(again.read_text())["source"]["options"]
    assert opts["dtype"] == "float32" and opts["multistart"] == 3


def test_cli_render_applies_the_preset(fitted, tmp_path, capsys):
    _, source = fitted
    rc = main(["render", str(source), "--quality", "exact", "--size", "16",
               "--out", str(tmp_path / "a.exr")])  # fmt: skip
    assert rc == 0 and "exact shading" in capsys.readouterr().out
    rc = main(["render", str(source), "--quality", "exact", "--shading", "flat", "--size", "16",
               "--out", str(tmp_path / "b.exr")])  # fmt: skip
    assert rc == 0 and "flat shading" in capsys.readouterr().out


@pytest.mark.parametrize("cmd", ["fit", "render"])
def test_cli_bad_quality_is_one_line_and_exit_1(fitted, tmp_path, capsys, cmd):
    table, source = fitted
    args = {
        "fit": ["fit", str(table), "--quality", "best", "--out", str(tmp_path / "x.json")],
        "render": ["render", str(source), "--quality", "best", "--out", str(tmp_path / "x.exr")],
    }[cmd]
    assert main(args) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith(f"brdffit {cmd}: error: --quality")
    assert all(q in err for q in QUALITIES) and "'best'" in err


def test_cli_fit_quality_fills_only_the_options_left_unset():
    from argparse import Namespace

    from brdffit.cli._fit import apply_quality

    def args(**kw):
        base = dict(quality=None, multistart=None, samples=None, all_samples=False,
                    float32=False, tables=["gold.binary"])  # fmt: skip
        return Namespace(**{**base, **kw})

    a = args()
    apply_quality(a)  # no --quality: the command's defaults, as before presets existed
    assert (a.multistart, a.samples, a.all_samples, a.float32) == (8, 100_000, False, False)
    a = args(quality="draft")
    apply_quality(a)
    assert (a.multistart, a.samples, a.all_samples, a.float32) == (1, 10_000, False, True)
    a = args(quality="draft", samples=500, multistart=2)
    apply_quality(a)
    assert (a.multistart, a.samples, a.float32) == (2, 500, True)
    a = args(quality="exact")
    apply_quality(a)
    assert (a.multistart, a.samples, a.all_samples, a.float32) == (8, None, True, False)
    a = args(quality="exact", float32=True)
    apply_quality(a)
    assert a.float32 and a.all_samples
    with pytest.raises(ValueError, match=r"--quality exact: .*rgl\.bsdf is an RGL table"):
        apply_quality(args(quality="exact", tables=["gold.binary", "rgl.bsdf"]))
    a = args(quality="exact", samples=2000, tables=["rgl.bsdf"])
    apply_quality(a)
    assert (a.samples, a.all_samples) == (2000, False)
