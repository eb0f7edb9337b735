"""Shading modes: Gouraud at the vertices, flat per face, convergence to exact, gradients."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_allclose, assert_finite, central_difference

import brdffit as bf
from brdffit.render import SHADERS, make_mesh, rasterize

GLOSSY = bf.CookTorrance(kd=0.1, ks=0.9, m=0.1, eta=1.5)
L = np.array([1.0, 1.0, 2.0]) / np.sqrt(6.0)


def _any_frame(n):
    """Some orthonormal (t, b, n), built here (isotropic models ignore the tangent choice)."""
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t = np.cross(a, n)
    t /= np.linalg.norm(t)
    return np.stack([t, np.cross(n, t), n])


def test_gouraud_equals_model_at_the_vertices():
    # A patch of the unit sphere whose vertices project exactly onto pixel centres.
    size = 32
    cols = [10, 14, 18, 22]
    x = -1.1 + (np.array(cols) + 0.5) * 2.2 / size  # column centres; rows mirror them
    grid = [(xi, -xj) for xj in x for xi in x]  # row-major, y decreasing down the image
    v = np.array([(a, b, np.sqrt(1 - a * a - b * b)) for a, b in grid])
    faces = []
    for r in range(3):
        for c in range(3):
            p, q = 4 * r + c, 4 * r + c + 1
            faces += [(p, p + 4, q), (q, p + 4, q + 4)]  # counter-clockwise seen from +z
    mesh = make_mesh(v, faces, normals=v)  # analytic n = p
    img = np.asarray(bf.gouraud_shading(GLOSSY, mesh, size=size))
    for k, (a, b) in enumerate(grid):
        i, j = cols[k % 4], cols[k // 4]
        frame = _any_frame(v[k])
        f = np.asarray(GLOSSY(jnp.asarray(frame @ L), jnp.asarray(frame @ [0.0, 0.0, 1.0])))
        want = f * np.pi * max(v[k] @ L, 0.0)
        # The barycentrics at a vertex are (1, 0, 0) up to rounding of the edge functions.
        assert_allclose(img[j, i], want, rtol=1e-9)


def test_flat_shading_is_constant_within_each_face():
    mesh = bf.uv_sphere(6)
    size = 48
    img = np.asarray(bf.flat_shading(GLOSSY, mesh, size=size))[..., 0]
    scene = bf.default_scene()
    xy, z, w = scene.camera.project(mesh.vertices, size)
    face = np.asarray(rasterize(xy, z, w, mesh.faces, size).face)
    seen = np.unique(face[face >= 0])
    assert seen.size > 30
    values = []
    for f in seen:
        vals = img[face == f]
        assert np.ptp(vals) == 0.0, f"face {f} is not flat"
        values.append(vals[0])
    assert np.unique(values).size > 20  # and faces do differ from each other


def _rel_rms(img, ref):
    lit = ref[..., 0] > 0
    return np.sqrt(np.mean((img[lit] - ref[lit]) ** 2) / np.mean(ref[lit] ** 2))


def test_phong_and_gouraud_converge_and_phong_beats_gouraud_on_glossy():
    size = 48
    ref = np.asarray(bf.exact(GLOSSY, size=size))
    err = {}
    for k in (6, 12, 24):
        mesh = bf.uv_sphere(k)
        err["phong", k] = _rel_rms(np.asarray(bf.phong_shading(GLOSSY, mesh, size=size)), ref)
        err["gouraud", k] = _rel_rms(np.asarray(bf.gouraud_shading(GLOSSY, mesh, size=size)), ref)
    for mode in ("phong", "gouraud"):
        assert err[mode, 6] > err[mode, 12] > err[mode, 24], err
    for k in (6, 12, 24):
        assert err["phong", k] < err["gouraud", k], err
    assert err["phong", 24] < 0.05, err  # converges toward exact


def test_gradient_through_phong_shading_matches_finite_differences():
    mesh = bf.uv_sphere(6)
    target = np.asarray(bf.phong_shading(bf.CookTorrance(0.2, 0.7, 0.25, 1.6), mesh, size=24))

    @jax.jit
    def loss(x):
        model = bf.CookTorrance(kd=x[0], ks=x[1], m=x[2], eta=x[3])
        img = bf.phong_shading(model, mesh, size=24)
        return jnp.sum((img - target) ** 2)[None]

    x0 = np.array([0.3, 0.5, 0.18, 1.4])
    grad = np.asarray(jax.jacrev(loss)(jnp.asarray(x0)))
    assert_finite(grad)
    fd = central_difference(loss, x0, h=1e-6)
    assert np.all(np.abs(grad) > 0)
    assert_allclose(grad, fd, rtol=1e-5, atol=1e-9)  # FD truncation ~h^2, roundoff ~1e-10/h


def test_measured_table_renders_in_every_mode():
    lambert = bf.Lambert(kd=[0.8, 0.5, 0.3])
    table = bf.MerlTable.from_model(lambert)  # constant table: shading must match Lambert
    # 7 rings (14 segments) put no vertex exactly on the silhouette (n.wo = 0), where the
    # table's and the model's horizon tests may round differently.
    mesh = bf.uv_sphere(7)
    for name, shader in SHADERS.items():
        got = np.asarray(shader(table, mesh, size=16))
        want = np.asarray(shader(lambert, mesh, size=16))
        assert got.shape == (16, 16, 3), name
        assert np.count_nonzero(want[..., 0]) > 40
        # A Lambert table holds the same constant in every cell, so the images agree exactly
        # up to rounding in the table's float64 values.
        assert_allclose(got, want, rtol=1e-12, atol=1e-15, err_msg=name)


def test_point_light_inverse_square_and_ambient():
    # Light straight above the pole at distance d: L = kd/pi * I/d^2 * cos(0) at the centre pixel.
    scene = bf.Scene(
        camera=bf.OrthographicCamera(),
        lights=(bf.PointLight(position=(0.0, 0.0, 3.0), intensity=8.0),),
        ambient=bf.AmbientLight(ia=0.05, ka=0.5),
    )
    img = np.asarray(bf.exact(bf.Lambert(1.0), scene=scene, size=33))[..., 0]
    # Centre pixel (16, 16): x = y = 0, surface point (0, 0, 1), d = 2.
    assert_allclose(img[16, 16], 1.0 / np.pi * 8.0 / 4.0 + 0.05 * 0.5, rtol=1e-12)
    assert img[0, 0] == 0.0  # background gets no ambient


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong", "exact"])
def test_bad_input_is_a_clear_error(shading):
    with pytest.raises(ValueError, match="size"):
        bf.render(GLOSSY, shading, size=0)
    with pytest.raises(ValueError, match="non-zero"):
        bf.default_scene(light_dir=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="shading"):
        bf.render(GLOSSY, "toon")
