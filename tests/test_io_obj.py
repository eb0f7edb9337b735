"""OBJ meshes: every face form, the normals they name, errors that name the file and line."""

import numpy as np
import pytest
from helpers import assert_allclose

import brdffit as bf


def test_load_obj_all_face_forms(tmp_path):
    path = tmp_path / "quad.obj"
    path.write_text(
        "# a unit square as a quad and a triangle, all index forms\n"
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\n"
        "vt 0 0\nvn 0 0 1\n"
        "f 1/1/1 2/1/1 3/1/1 4/1/1\n"  # quad -> two triangles (fan)
        "f 2//1 5//1 -3//1\n"  # negative index: -3 is vertex 3
    )
    mesh = bf.load_obj(path)
    assert mesh.n_faces == 3
    assert np.asarray(mesh.faces).tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 2]]
    assert_allclose(np.asarray(mesh.normals), np.tile([0.0, 0.0, 1.0], (5, 1)), rtol=0, atol=0)
    assert mesh.sphere is None


def _obj(tmp_path, text):
    p = tmp_path / "bad.obj"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "text, line, words",
    [
        ("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", 4, "degenerate"),
        ("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", 2, "non-finite"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, "out of range"),
        ("v 0 0 0\nv 1 0\n", 2, "needs 3"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", 4, "bad index"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", 4, ">= 3 vertices"),
    ],
)
def test_load_obj_bad_input_is_a_format_error_naming_file_and_line(tmp_path, text, line, words):
    p = _obj(tmp_path, text)
    with pytest.raises(bf.FormatError, match=rf"bad\.obj: line {line}: .*{words}") as err:
        bf.load_obj(p)
    assert err.value.path == str(p) and err.value.line == line


def test_load_obj_without_faces_names_the_file(tmp_path):
    with pytest.raises(bf.FormatError, match=r"bad\.obj: no vertices or no faces") as err:
        bf.load_obj(_obj(tmp_path, "v 0 0 0\n"))
    assert err.value.line is None


def test_obj_mesh_renders_like_the_mesh_it_was_written_from(tmp_path):
    # An icosphere written out as OBJ (positions and its Gouraud normals as vn records), read
    # back and rendered: the same image as the in-memory mesh, to float64 printing precision.
    ico = bf.icosphere(1)
    v, f, n = (np.asarray(a) for a in (ico.vertices, ico.faces, ico.normals))
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in v.tolist()]
    lines += [f"vn {x!r} {y!r} {z!r}" for x, y, z in n.tolist()]
    lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in (f + 1).tolist()]
    path = tmp_path / "ico.obj"
    path.write_text("\n".join(lines) + "\n")
    mesh = bf.load_obj(path)
    assert np.array_equal(np.asarray(mesh.faces), f)
    model = bf.Lambert(kd=0.8)
    got = np.asarray(bf.render(model, "gouraud", mesh, size=24))
    want = np.asarray(bf.render(model, "gouraud", ico, size=24))
    assert np.all(np.isfinite(got)) and got.max() > 0.1
    assert_allclose(got, want, rtol=1e-12, atol=1e-14)


def test_render_refuses_an_obj_path_and_says_how_to_load_it(tmp_path):
    with pytest.raises(ValueError, match=r"brdffit\.load_obj\(path\)"):
        bf.render(bf.Lambert(kd=0.5), "flat", str(tmp_path / "x.obj"), size=8)


def test_cli_render_reads_an_obj_mesh(tmp_path):
    from brdffit.cli import main

    path = tmp_path / "tri.obj"
    path.write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n")  # faces the camera (+z)
    fit = tmp_path / "fit.json"
    # a fit JSON written by hand, as in test_render_cli
    fit.write_text(
        '{"model": "lambert", "params": {"kd": 1.0}, "stderr": {"kd": 0.0}, "rmse": [0.0], '
        '"metric": "cosine", "converged": true, "message": "successful", "iterations": 1, '
        '"n_samples": 1, "seconds": 0.0, "brdffit_version": "test", "options": {}}'
    )
    out = tmp_path / "tri.exr"
    rc = main(["render", str(fit), "--shading", "flat", "--mesh", str(path), "--size", "16",
               "--out", str(out)])  # fmt: skip
    assert rc == 0
    img = bf.read_exr(out)
    # flat shading of a +z facing triangle under the default light: kd n.l = 2/sqrt(6)
    lit = img[..., 0] > 0
    assert 0 < lit.sum() < 16 * 16
    assert_allclose(img[lit], np.full((lit.sum(), 3), 2 / np.sqrt(6)), rtol=1e-6)
