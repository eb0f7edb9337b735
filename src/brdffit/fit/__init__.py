"""Fitting analytic BRDFs to measured tables with optimistix least squares.

Public names: :func:`fit`, :func:`fit_many`, :class:`FitResult`, :class:`FitWarning`
(re-exported by ``brdffit``). The pieces, one per module: metrics (``_metrics``), the
solver's coordinates of a model (``_layout``), the residuals and their Jacobian
(``_residual``), the data-driven starts (``_guess``), the Levenberg-Marquardt solver
(``_solver``), the compiled solve (``_solve``), standard errors (``_uncertainty``), the
result and its JSON (``_result``), many tables (``_many``).

Every name loads its module on first use, so that reading a fit's JSON
(:class:`FitResult`) does not import optimistix.
"""

import typing

from .. import _lazy

if typing.TYPE_CHECKING:  # what static tools read; at run time these load through __getattr__
    from ._crossval import CrossValidation as CrossValidation, cross_validate as cross_validate
    from ._fit import DEFAULT_METRIC as DEFAULT_METRIC, fit as fit
    from ._many import fit_many as fit_many
    from ._metrics import METRICS as METRICS, residual as residual, signed_cbrt as signed_cbrt
    from ._result import FitResult as FitResult, FitWarning as FitWarning
    from ._solve import SOLVERS as SOLVERS
    from ._solver import LevenbergMarquardt as LevenbergMarquardt

__getattr__, __dir__ = _lazy.lazy_names(__name__, _lazy.static_imports(__file__))
