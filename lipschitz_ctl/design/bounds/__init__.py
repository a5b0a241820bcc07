"""Chapter 6 results as functions: trace bounds and necessary conditions.

* :func:`transition_trace_bounds` — Lemma 6.2 (6.36).
* :func:`lde_trace_bounds`, :func:`lde_trace_bounds_constant` — Theorem 6.5 (6.49), Remark 6.9 (6.54).
* :func:`lyapunov_trace_bounds` — Lemma 6.4 (6.68), corrected (ends swapped in print), Remark 6.12.
* :func:`are_trace_bounds` — Theorem 6.10 (6.89a/b), (6.89b) corrected to a lower bound.
* :func:`are_necessary_conditions`, :func:`check_are_necessary_conditions` — Corollary 6.2 (6.96).
* :func:`mu_min`, :func:`mu_max` — μ_m, μ_M of Lemma 6.2.
"""

from ._common import TraceBounds, mu_max, mu_min
from .are_bounds import (
    AreNecessaryConditions,
    are_necessary_conditions,
    are_trace_bounds,
    check_are_necessary_conditions,
)
from .lde_bounds import LdeTraceBounds, lde_trace_bounds, lde_trace_bounds_constant, transition_trace_bounds
from .lyapunov_bounds import lyapunov_trace_bounds

__all__ = [
    "AreNecessaryConditions",
    "LdeTraceBounds",
    "TraceBounds",
    "are_necessary_conditions",
    "are_trace_bounds",
    "check_are_necessary_conditions",
    "lde_trace_bounds",
    "lde_trace_bounds_constant",
    "lyapunov_trace_bounds",
    "mu_max",
    "mu_min",
    "transition_trace_bounds",
]
