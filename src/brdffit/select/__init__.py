"""Model selection: the cheapest model and terms that a scene cannot tell apart.

Public names: :func:`select`, :class:`Selection` (re-exported by ``brdffit``), the
candidates (:data:`DEFAULT_CANDIDATES`, :func:`parse_candidates`), the cost measure
(:func:`ns_per_sample`) and the Pareto front (:func:`pareto_front`).
"""

from ._candidates import (
    DEFAULT_CANDIDATES as DEFAULT_CANDIDATES,
    Candidate as Candidate,
    parse_candidates as parse_candidates,
)
from ._cost import ns_per_sample as ns_per_sample
from ._plot import pareto_front as pareto_front
from ._select import (
    DEFAULT_SAMPLES as DEFAULT_SAMPLES,
    information as information,
    select as select,
    table_samples as table_samples,
)
from ._selection import CandidateResult as CandidateResult, Selection as Selection
from ._terms import dropped_terms as dropped_terms, model_terms as model_terms
