"""Meshes: Newell normals, Gouraud vertex normals, spheres, bad input (OBJ files: test_io_obj)."""

import numpy as np
import pytest
from helpers import assert_allclose

import brdffit as bf
from brdffit.render import face_normals, make_mesh, vertex_normals


def test_newell_non_planar_quad_matches_hand_result():
    # p0..p3 = (0,0,0), (1,0,0), (1,1,1), (0,1,0). By hand, summing over the edges i -> i+1:
    # n_x = sum (y_i - y_i+1)(z_i + z_i+1) = 0 + (0-1)(0+1) + 0 + 0             = -1
    # n_y = sum (z_i - z_i+1)(x_i + x_i+1) = 0 + (0-1)(1+1) + (1-0)(1+0) + 0    = -1
    # n_z = sum (x_i - x_i+1)(y_i + y_i+1) = 0 + 0 + (1-0)(1+1) + 0              =  2
    quad = [(0, 0, 0), (1, 0, 0), (1, 1, 1), (0, 1, 0)]
    assert_allclose(bf.newell_normal(quad), [-1.0, -1.0, 2.0], rtol=0, atol=1e-15)


def test_newell_triangle_is_cross_product():
    rng = np.random.default_rng(1)
    tri = rng.normal(size=(5, 3, 3))
    want = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert_allclose(bf.newell_normal(tri), want, rtol=1e-12, atol=1e-14)


def test_vertex_normal_is_normalised_average_of_face_normals():
    # A vertex at the apex of four faces of a square pyramid: n = (n1+n2+n3+n4)/|...| = +z.
    v = [(0, 0, 1), (1, 0, 0), (0, 1, 0), (-1, 0, 0), (0, -1, 0)]
    f = [(0, 1, 2), (0, 2, 3), (0, 3, 4), (0, 4, 1)]
    vn = vertex_normals(v, f)
    assert_allclose(vn[0], [0.0, 0.0, 1.0], rtol=0, atol=1e-15)
    # Each base vertex touches two faces, e.g. vertex 1: faces (0,1,2) and (0,4,1).
    fn = face_normals(v, f)
    s = fn[0] + fn[3]
    assert_allclose(vn[1], s / np.linalg.norm(s), rtol=1e-12)


@pytest.mark.parametrize("k", [2, 5, 8])
def test_uv_sphere_counts_and_normals(k):
    mesh = bf.uv_sphere(k)
    assert mesh.n_faces == 4 * k * (k - 1)
    v = np.asarray(mesh.vertices)
    assert_allclose(np.linalg.norm(v, axis=1), np.ones(len(v)), rtol=1e-12)
    # Outward winding: every Newell face normal points away from the centre.
    centroid = v[np.asarray(mesh.faces)].mean(axis=1)
    assert np.all(np.sum(np.asarray(mesh.face_normals) * centroid, axis=1) > 0)
    analytic = bf.uv_sphere(k, normals="analytic")
    assert_allclose(np.asarray(analytic.normals), v, rtol=1e-12, atol=1e-15)  # n = p


def test_icosphere_counts_and_sphere():
    mesh = bf.icosphere(2, center=(1.0, 2.0, 3.0), radius=2.0)
    assert mesh.n_faces == 20 * 4**2
    assert mesh.n_vertices == 10 * 4**2 + 2  # Euler: V = F/2 + 2
    v = np.asarray(mesh.vertices) - [1.0, 2.0, 3.0]
    assert_allclose(np.linalg.norm(v, axis=1), np.full(len(v), 2.0), rtol=1e-12)
    assert mesh.sphere == ((1.0, 2.0, 3.0), 2.0)


def test_make_mesh_bad_input():
    v = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0)], float)
    with pytest.raises(ValueError, match="degenerate"):
        make_mesh(v, [(0, 1, 2), (0, 1, 1)])
    with pytest.raises(ValueError, match="not finite"):
        make_mesh(np.where(np.arange(12).reshape(4, 3) == 4, np.nan, v), [(0, 1, 2)])
    with pytest.raises(ValueError, match="out of range"):
        make_mesh(v, [(0, 1, 7)])
    with pytest.raises(ValueError, match="out of range"):
        make_mesh(v, [(0, -1, 2)])
    with pytest.raises(ValueError, match="tessellation"):
        bf.uv_sphere(1)
    with pytest.raises(ValueError, match="radius"):
        bf.icosphere(1, radius=0.0)
