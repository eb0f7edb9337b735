"""The jaxtyping shape annotations are checked in the tests (conftest's import hook).

Each case passes a wrongly shaped array to an annotated function and expects
jaxtyping's ``TypeCheckError``; the same call with the right shapes passes. If the
hook were not installed for a module, its case here would fail.
"""

import jax.numpy as jnp
import numpy as np
import pytest
from jaxtyping import TypeCheckError

import brdffit as bf
from brdffit._safe import safe_div, safe_normalize  # the annotated kernels' own module

Z3 = np.zeros((4, 3))


def _mesh(n_normals: int) -> bf.Mesh:
    tri = jnp.asarray([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return bf.Mesh(
        vertices=tri,
        faces=jnp.asarray([[0, 1, 2]], jnp.int32),
        normals=jnp.tile(jnp.asarray([0.0, 0.0, 1.0]), (n_normals, 1)),
        face_normals=jnp.asarray([[0.0, 0.0, 1.0]]),
    )


@pytest.mark.parametrize(
    "good, bad",
    [
        # the last axis of a direction is 3
        (lambda: bf.cos_theta(Z3), lambda: bf.cos_theta(np.zeros((4, 2)))),
        (lambda: safe_normalize(Z3), lambda: safe_normalize(np.zeros(4))),
        # *#batch arguments broadcast: (4, 3) with (3,) does, (4, 3) with (5, 3) does not
        (
            lambda: bf.world_to_local(Z3, np.array([0.0, 0.0, 1.0])),
            lambda: bf.world_to_local(Z3, np.zeros((5, 3))),
        ),
        (lambda: bf.dirs_to_half_diff(Z3, Z3[:1]), lambda: bf.dirs_to_half_diff(Z3, Z3[:2])),
        (lambda: safe_div(np.ones(4), np.ones(1)), lambda: safe_div(np.ones(4), np.ones(3))),
        # an angle is a float
        (lambda: bf.spherical_to_dir(0.5, 0.0), lambda: bf.spherical_to_dir(np.arange(3), 0.0)),
        # render: a mesh's normals match its vertices; cameras take points (..., 3)
        (lambda: _mesh(3), lambda: _mesh(4)),
        (
            lambda: bf.OrthographicCamera().project(jnp.zeros((4, 3)), 8),
            lambda: bf.OrthographicCamera().project(jnp.zeros((4, 2)), 8),
        ),
        (
            lambda: bf.DirectionalLight().incident(jnp.zeros((2, 3))),
            lambda: bf.DirectionalLight().incident(jnp.zeros((2, 4))),
        ),
    ],
    ids=[
        "cos_theta",
        "safe_normalize",
        "world_to_local",
        "dirs_to_half_diff",
        "safe_div",
        "spherical_to_dir",
        "Mesh",
        "camera.project",
        "light.incident",
    ],
)
def test_a_wrong_shape_is_a_type_error(good, bad):
    good()
    with pytest.raises(TypeCheckError):
        bad()
