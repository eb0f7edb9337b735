"""The rasterizer: pixel centres, z-buffer, Gouraud's interpolation, perspective-correct weights."""

import jax.numpy as jnp
import numpy as np
from helpers import assert_allclose

import brdffit as bf
from brdffit.render import interpolate, rasterize


def _cross2(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _raster(xy, z, faces, size, w=None):
    xy = jnp.asarray(xy, jnp.float64)
    z = jnp.asarray(z, jnp.float64)
    w = jnp.ones_like(z) if w is None else jnp.asarray(w, jnp.float64)
    return rasterize(xy, z, w, jnp.asarray(faces, jnp.int32), size, cull_backfaces=False)


def test_pixel_centres_are_at_half_integers():
    # Right triangle (0,0), (4,0), (0,4): centre (i+.5, j+.5) is inside iff i + j <= 3
    # (edges inclusive): 1 + 2 + 3 + 4 = 10 pixels, in the top-left corner (row 0 at the top).
    frags = _raster([(0, 0), (4, 0), (0, 4)], [1, 1, 1], [(0, 1, 2)], 8)
    covered = np.asarray(frags.mask)
    i, j = np.meshgrid(np.arange(8), np.arange(8))
    assert covered.sum() == 10
    assert np.array_equal(covered, i + j <= 3)


def test_zbuffer_keeps_the_nearer_face_in_either_order():
    xy = [(0, 0), (8, 0), (0, 8), (0, 0), (8, 0), (0, 8)]
    z = [2, 2, 2, 1, 1, 1]  # the second copy is nearer
    for faces, near in (([(0, 1, 2), (3, 4, 5)], 1), ([(3, 4, 5), (0, 1, 2)], 0)):
        frags = _raster(xy, z, faces, 8)
        ids = np.asarray(frags.face)[np.asarray(frags.mask)]
        assert ids.size == 36 and np.all(ids == near)
        assert_allclose(np.asarray(frags.depth)[np.asarray(frags.mask)], np.ones(36), rtol=1e-12)


def test_gouraud_interpolation_reproduces_lecture_example():
    # v1 = (0.5, 10.5), v2 = (100.5, 10.5): the pixel centre x = (60.5, 10.5) lies on the
    # edge a = 60 from v1 and b = 40 from v2. Lecture: red = 40/100*0.1 + 60/100*0.15 = 0.13.
    xy = [(0.5, 10.5), (100.5, 10.5), (50.5, 60.5)]
    frags = _raster(xy, [1, 1, 1], [(0, 1, 2)], 128)
    red = jnp.asarray([[0.1], [0.15], [0.9]])
    img = np.asarray(interpolate(frags, jnp.asarray([(0, 1, 2)], jnp.int32), red))
    assert bool(frags.mask[10, 60])
    assert_allclose(img[10, 60, 0], 0.13, rtol=1e-12)
    # Inside the face the interpolation is affine in x along the row too.
    assert_allclose(img[10, 30, 0], 0.7 * 0.1 + 0.3 * 0.15, rtol=1e-12)


def test_perspective_correct_interpolation_matches_ray_plane_intersection():
    cam = bf.PerspectiveCamera(fov_deg=60.0, eye=(0.0, 0.0, 5.0))
    size = 32
    tri = np.array([(-1.5, -1.5, 1.0), (1.5, -1.0, -4.0), (-0.5, 1.5, -1.0)])
    xy, z, w = cam.project(jnp.asarray(tri), size)
    frags = rasterize(xy, z, w, jnp.asarray([(0, 1, 2)], jnp.int32), size, cull_backfaces=False)
    mask = np.asarray(frags.mask)
    assert mask.sum() > 50
    got = np.asarray(interpolate(frags, jnp.asarray([(0, 1, 2)], jnp.int32), jnp.asarray(tri)))

    # Analytic: the pixel ray through (i + 0.5, j + 0.5) meets the triangle's plane at P.
    j, i = np.nonzero(mask)
    t = np.tan(np.radians(30.0))
    d = np.stack(
        [(2 * (i + 0.5) / size - 1) * t, (1 - 2 * (j + 0.5) / size) * t, -np.ones(i.size)], 1
    )
    eye = np.array([0.0, 0.0, 5.0])
    nrm = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    s = ((tri[0] - eye) @ nrm) / (d @ nrm)
    want = eye + s[:, None] * d
    assert_allclose(got[j, i], want, rtol=1e-9, atol=1e-9)

    # Affine (screen-space) weights give visibly different points on the same pixels.
    p = np.stack([i + 0.5, j + 0.5], 1)
    v = np.asarray(xy)
    area = _cross2(v[1] - v[0], v[2] - v[0])
    l1 = _cross2(v[2] - v[1], p - v[1]) / area
    l2 = _cross2(v[0] - v[2], p - v[2]) / area
    affine = l1[:, None] * tri[0] + l2[:, None] * tri[1] + (1 - l1 - l2)[:, None] * tri[2]
    assert np.max(np.abs(affine - want)) > 0.05
