"""data_synth: a synthetic gonioreflectometer for brdffit models.

It measures any ``brdffit`` model the way a real instrument would: on a rig's
geometry (:func:`in_plane`, :func:`hemisphere`, :func:`uniform`,
:func:`cosine_weighted`, :func:`half_vector_dense`, :func:`merl_grid`), with
instrument effects (:class:`Noise`), reproducibly from a ``seed``. Named data sets
live in TOML recipes (:func:`recipes`, :func:`build`). It uses brdffit's public
API only, like a user's script (the MERL grid through :mod:`brdffit.merl`).

    >>> import brdffit, data_synth
    >>> gold = brdffit.CookTorrance(kd=0.0, ks=1.0, m=0.2, eta=brdffit.material("gold").eta)
    >>> s = data_synth.synthesize(gold, data_synth.hemisphere(), noise=0.01, seed=0)
"""

from ._noise import Noise as Noise
from ._output import merl_table as merl_table, save as save
from ._recipes import (
    Recipe as Recipe,
    build as build,
    read_recipe as read_recipe,
    recipe as recipe,
    recipes as recipes,
)
from ._rigs import (
    GEOMETRIES as GEOMETRIES,
    Geometry as Geometry,
    cosine_weighted as cosine_weighted,
    half_vector_dense as half_vector_dense,
    hemisphere as hemisphere,
    in_plane as in_plane,
    merl_grid as merl_grid,
    uniform as uniform,
)
from ._specs import (
    make_geometry as make_geometry,
    make_model as make_model,
    model_keys as model_keys,
    models as models,
)
from ._synthesize import summary as summary, synthesize as synthesize
