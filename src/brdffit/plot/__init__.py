"""``brdffit.plot``: see a BRDF. One function per view, each returning a matplotlib Figure.

Views (each takes any mix of models, fits, measured tables and Samples; see
:mod:`brdffit.plot._sources`):

- :func:`slice`: the in-plane slice ``f(theta_o)`` at chosen ``theta_i``;
- :func:`polar`: the same slice as a polar lobe ``f cos theta_o``;
- :func:`lobe3d`: the 3-D lobe ``f(wi, .) cos theta_o`` for one ``wi``;
- :func:`halfdiff`: the ``(theta_h, theta_d)`` map at ``phi_d = 90°``, and the log
  ratio of two sources;
- :func:`albedo`: directional albedo against ``theta_i``, with the energy bound;
- :func:`residuals`: a fit's residuals over ``(theta_i, theta_o)`` and their histogram;
- :func:`report`: one page of a fit against its data;
- :func:`explore`: sliders over a model's parameters moving its slice, lobe and sphere
  (Jupyter; also ``brdffit.explore``).

Each figure keeps what it drew in ``fig.plot_data`` (the ``*_data`` functions return
the same without drawing), and ``out=`` writes PNG, SVG or PDF.
"""

from ._albedo import AlbedoData as AlbedoData, albedo as albedo, albedo_data as albedo_data
from ._explore import Explorer as Explorer, explore as explore
from ._halfdiff import (
    HalfDiffData as HalfDiffData,
    halfdiff as halfdiff,
    halfdiff_data as halfdiff_data,
)
from ._lobe3d import LobeData as LobeData, lobe3d as lobe3d, lobe_data as lobe_data
from ._polar import polar as polar, polar_data as polar_data
from ._report import ReportData as ReportData, report as report
from ._residuals import (
    ResidualData as ResidualData,
    residual_data as residual_data,
    residuals as residuals,
)
from ._slice import (
    DEFAULT_THETA_I as DEFAULT_THETA_I,
    SliceData as SliceData,
    in_plane_samples as in_plane_samples,
    slice as slice,
    slice_data as slice_data,
)
from ._style import save as save
