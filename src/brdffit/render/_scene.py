"""The scene a shader draws: a camera, lights and an optional ambient term.

The default scene (the README documents it so that images can be checked by hand):

- a unit sphere at the origin (the ``mesh`` argument of the shaders; ``None`` means
  this sphere);
- an orthographic camera looking down ``-z`` from ``+z``, so ``wo = (0, 0, 1)`` in
  world space at every pixel; the square image covers ``x, y`` in ``[-1.1, 1.1]``,
  row 0 at the top (``y = +1.1``), and the centre of column ``i`` is
  ``x = -1.1 + (i + 0.5) * 2.2 / size`` (row ``j``: ``y = 1.1 - (j + 0.5) * 2.2 / size``);
- one directional light from ``normalize(1, 1, 2)`` with irradiance ``E = pi``, so a
  white Lambertian (``kd = 1``) renders ``max(0, n . l)``;
- no ambient term; background 0.
"""

from __future__ import annotations

import equinox as eqx
import numpy as np

from ._camera import OrthographicCamera, PerspectiveCamera
from ._lights import AmbientLight, DirectionalLight, PointLight

__all__ = ["Scene", "default_scene"]


class Scene(eqx.Module):
    """Camera, lights (a tuple of :class:`DirectionalLight` / :class:`PointLight`) and ambient."""

    camera: OrthographicCamera | PerspectiveCamera
    lights: tuple
    ambient: AmbientLight | None = None

    def __check_init__(self):
        if not isinstance(self.camera, OrthographicCamera | PerspectiveCamera):
            raise ValueError(f"`Scene(camera)` must be a camera, got {type(self.camera).__name__}.")
        if not isinstance(self.lights, tuple) or not all(
            isinstance(light, DirectionalLight | PointLight) for light in self.lights
        ):
            raise ValueError(
                "`Scene(lights)` must be a tuple of DirectionalLight/PointLight, "
                f"got {self.lights!r}."
            )
        if self.ambient is not None and not isinstance(self.ambient, AmbientLight):
            raise ValueError(
                f"`Scene(ambient)` must be an AmbientLight or None, got {self.ambient!r}."
            )


def default_scene(light_dir=(1.0, 1.0, 2.0), irradiance=np.pi, ambient=None) -> Scene:
    """The default scene (module docstring); ``light_dir`` and ``irradiance`` may be changed.

    ``ambient`` is ``None`` or an :class:`AmbientLight`.
    """
    return Scene(
        camera=OrthographicCamera(half_width=1.1, eye=(0.0, 0.0, 10.0), target=(0.0, 0.0, 0.0)),
        lights=(DirectionalLight(light_dir, irradiance),),
        ambient=ambient,
    )
