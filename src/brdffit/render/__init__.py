"""The software shading path: meshes, cameras, lights, a tiled rasterizer, shaders, sheets.

The main names are re-exported from :mod:`brdffit`; the README's rendering section
documents the default scene and the shading modes. Image and OBJ files are read
and written by :mod:`brdffit.io`.
"""

from .._srgb import to_srgb8 as to_srgb8
from ._camera import (
    OrthographicCamera as OrthographicCamera,
    PerspectiveCamera as PerspectiveCamera,
)
from ._fidelity import (
    Fidelity as Fidelity,
    delta_e00 as delta_e00,
    fidelity as fidelity,
    fidelity_scene as fidelity_scene,
)
from ._image import (
    comparison_figure as comparison_figure,
    comparison_sheet as comparison_sheet,
    relative_error as relative_error,
)
from ._lights import (
    AmbientLight as AmbientLight,
    DirectionalLight as DirectionalLight,
    PointLight as PointLight,
)
from ._mesh import (
    Mesh as Mesh,
    face_normals as face_normals,
    icosphere as icosphere,
    make_mesh as make_mesh,
    newell_normal as newell_normal,
    uv_sphere as uv_sphere,
    vertex_normals as vertex_normals,
)
from ._raster import Fragments as Fragments, interpolate as interpolate, rasterize as rasterize
from ._render import render as render
from ._scene import Scene as Scene, default_scene as default_scene
from ._scene_file import (
    SceneSpec as SceneSpec,
    environment_lights as environment_lights,
    scene_from_dict as scene_from_dict,
)
from ._shading import (
    SHADERS as SHADERS,
    exact as exact,
    flat_shading as flat_shading,
    gouraud_shading as gouraud_shading,
    phong_shading as phong_shading,
    surface_radiance as surface_radiance,
)
