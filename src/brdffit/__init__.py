"""brdffit: differentiable BRDF fitting in JAX.

Every public name is re-exported here; the implementation lives in private
modules. Conventions (local frame, normal ``+z``, ``wi`` toward the light,
``wo`` toward the viewer, ``f`` in sr^-1 without the cosine) are stated in
:mod:`brdffit._frame` and the README.

Every name loads its module on first use (PEP 562, :mod:`brdffit._lazy`): ``import
brdffit`` imports neither JAX nor NumPy, ``brdffit --version`` answers at once, and a
command that only renders does not import optimistix.
"""

import typing

from . import _lazy

if typing.TYPE_CHECKING:  # the public names; at run time each loads through __getattr__
    from . import (
        io as io,  # the readers and writers
        merl as merl,  # the MERL grid: shape, scale, cell index mappings
    )
    from ._abc import ABC as ABC
    from ._albedo import albedo as albedo
    from ._ashikhmin_shirley import AshikhminShirley as AshikhminShirley
    from ._frame import (
        cos_theta as cos_theta,
        dir_to_spherical as dir_to_spherical,
        dirs_to_half_diff as dirs_to_half_diff,
        half_diff_to_dirs as half_diff_to_dirs,
        spherical_to_dir as spherical_to_dir,
        tangent_frame as tangent_frame,
        world_to_local as world_to_local,
    )
    from ._materials import Material as Material, material as material, materials as materials
    from ._merl_table import MerlTable as MerlTable
    from ._microfacet import GGX as GGX, GGXConductor as GGXConductor, Microfacet as Microfacet
    from ._models import (
        AbstractBRDF as AbstractBRDF,
        BlinnPhong as BlinnPhong,
        CookTorrance as CookTorrance,
        CoupledCookTorrance as CoupledCookTorrance,
        Geometry as Geometry,
        Lambert as Lambert,
        Phong as Phong,
    )
    from ._ngan import ngan2005 as ngan2005
    from ._oren_nayar import OrenNayar as OrenNayar
    from ._parameters import (
        Above as Above,
        Constraint as Constraint,
        Interval as Interval,
        IorFromF0 as IorFromF0,
        NonNegative as NonNegative,
        Param as Param,
        Positive as Positive,
        parameter as parameter,
    )
    from ._registry import (
        model_class as model_class,
        model_from_dict as model_from_dict,
        model_names as model_names,
        register_model as register_model,
    )
    from ._samples import SampleMeta as SampleMeta, Samples as Samples
    from ._sum import Sum as Sum
    from ._terms import (
        abc_d as abc_d,
        ashikhmin_shirley_diffuse as ashikhmin_shirley_diffuse,
        ashikhmin_shirley_specular as ashikhmin_shirley_specular,
        beckmann_d as beckmann_d,
        eta_from_f0 as eta_from_f0,
        f0_from_eta as f0_from_eta,
        f0_from_nk as f0_from_nk,
        fresnel_conductor as fresnel_conductor,
        fresnel_dielectric as fresnel_dielectric,
        fresnel_schlick as fresnel_schlick,
        ggx_d as ggx_d,
        gulbrandsen_nk as gulbrandsen_nk,
        gulbrandsen_rg as gulbrandsen_rg,
        oren_nayar as oren_nayar,
        phong_d as phong_d,
        smith_g1_beckmann as smith_g1_beckmann,
        smith_g1_beckmann_walter as smith_g1_beckmann_walter,
        smith_g1_ggx as smith_g1_ggx,
        smith_g_height_correlated as smith_g_height_correlated,
        smith_g_separable as smith_g_separable,
        smith_lambda_beckmann as smith_lambda_beckmann,
        smith_lambda_ggx as smith_lambda_ggx,
        vcavity_g as vcavity_g,
    )
    from ._version import __version__ as __version__
    from .fit import (
        FitResult as FitResult,
        FitWarning as FitWarning,
        fit as fit,
        fit_many as fit_many,
    )
    from .io import (
        FormatError as FormatError,
        RglTable as RglTable,
        load as load,
        load_obj as load_obj,
        read_exr as read_exr,
        read_merl as read_merl,
        read_rgl as read_rgl,
        read_scene as read_scene,
        save as save,
        spectral_to_rgb as spectral_to_rgb,
        write_exr as write_exr,
        write_merl as write_merl,
        write_png as write_png,
    )
    from .render import (
        AmbientLight as AmbientLight,
        DirectionalLight as DirectionalLight,
        Fidelity as Fidelity,
        Mesh as Mesh,
        OrthographicCamera as OrthographicCamera,
        PerspectiveCamera as PerspectiveCamera,
        PointLight as PointLight,
        Scene as Scene,
        SceneSpec as SceneSpec,
        comparison_sheet as comparison_sheet,
        default_scene as default_scene,
        delta_e00 as delta_e00,
        environment_lights as environment_lights,
        exact as exact,
        fidelity as fidelity,
        fidelity_scene as fidelity_scene,
        flat_shading as flat_shading,
        gouraud_shading as gouraud_shading,
        icosphere as icosphere,
        newell_normal as newell_normal,
        phong_shading as phong_shading,
        render as render,
        uv_sphere as uv_sphere,
    )
    from .select import Selection as Selection, select as select

_NAMES = _lazy.static_imports(__file__)
__getattr__, __dir__ = _lazy.lazy_names(__name__, _NAMES)
_lazy.keep_functions(__name__, _NAMES)


def explore(model_or_fit, data=None, **options):
    """Sliders for a model's parameters in Jupyter: :func:`brdffit.plot.explore`.

    Imported on first call, so that ``import brdffit`` loads neither matplotlib nor ipywidgets.
    """
    from .plot import explore as explore_

    return explore_(model_or_fit, data, **options)
