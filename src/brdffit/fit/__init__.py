"""Fitting analytic BRDFs to measured tables with optimistix least squares.

Public names: :func:`fit`, :func:`fit_many`, :class:`FitResult` (re-exported by
``brdffit``). The pieces, one per module: metrics (``_metrics``), unconstrained
coordinates (``_transform``), per-model parametrisation (``_parameters``), the
data-driven guess (``_init``), the compiled solve (``_solve``), standard errors
(``_uncertainty``), the result and its JSON (``_result``), batching (``_many``).
"""

from ._fit import fit as fit
from ._many import fit_many as fit_many
from ._metrics import METRICS as METRICS, residual as residual, signed_cbrt as signed_cbrt
from ._result import FitResult as FitResult
from ._solve import SOLVERS as SOLVERS
