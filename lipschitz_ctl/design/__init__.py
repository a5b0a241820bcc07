"""The design library (no ROS): δ, Riccati/Lyapunov and their bounds, Chapters 2-4 designs.

The public names are importable from here and resolved lazily, so that
``from lipschitz_ctl.design import delta`` does not import python-control or cvxpy::

    from lipschitz_ctl.design import delta, solve_are, observer_procedure, lyapunov_trace_bounds

Subpackages: :mod:`~lipschitz_ctl.design.bounds` (Ch. 6),
:mod:`~lipschitz_ctl.design.decentralized` (Ch. 3), :mod:`~lipschitz_ctl.design.adaptive` (Ch. 4).
"""

from __future__ import annotations

from typing import Any

from .. import lazy_exports

# Eager: the function ``delta`` shares its name with the submodule ``delta``; binding it here
# (after the submodule is imported) makes ``lipschitz_ctl.design.delta`` the function.
from .delta import DeltaResult as DeltaResult
from .delta import delta as delta
from .delta import delta_controllability as delta_controllability
from .delta import delta_details as delta_details

_EXPORTS = {
    "solve_are": ".riccati",
    "solve_are_details": ".riccati",
    "AreSolution": ".riccati",
    "are_residual": ".riccati",
    "hamiltonian": ".riccati",
    "is_hyperbolic": ".riccati",
    "solve_lyapunov": ".riccati",
    "design_observer": ".lipschitz_design",
    "design_state_feedback": ".lipschitz_design",
    "observer_procedure": ".lipschitz_design",
    "controller_procedure": ".lipschitz_design",
    "separation_constant": ".lipschitz_design",
    "estimate_lipschitz_constant": ".lipschitz_constant",
    "check_lipschitz_constant": ".lipschitz_constant",
    "lyapunov_trace_bounds": ".bounds",
    "are_trace_bounds": ".bounds",
    "are_necessary_conditions": ".bounds",
    "check_are_necessary_conditions": ".bounds",
    "lde_trace_bounds": ".bounds",
    "lde_trace_bounds_constant": ".bounds",
    "transition_trace_bounds": ".bounds",
}

__all__ = sorted([*_EXPORTS, "DeltaResult", "delta", "delta_controllability", "delta_details"])


def __getattr__(name: str) -> Any:
    return lazy_exports.resolve(__name__, _EXPORTS, name)


def __dir__() -> list[str]:
    return lazy_exports.names(globals(), _EXPORTS)
