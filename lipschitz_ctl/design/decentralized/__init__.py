"""Decentralized output feedback for large-scale systems (Chapter 3).

* :mod:`.system` — the large-scale system (3.1) with A3.1/A3.2 checks;
* :mod:`.are_route` — the ARE route (§3.3): (3.53)-(3.59), (3.64)/(3.71),
  Remarks 3.7/3.12/3.13, Lemmas 3.7/3.8;
* :mod:`.lmi_route` — the two-step LMI route (§3.2): (3.28)-(3.31), (3.40)/(3.41);
* :mod:`.lmi_structured` — its exactly equivalent per-subsystem form, solved at large N by
  :mod:`.structured_sdp` (an interior-point method for these block-structured SDPs);
* :mod:`.certificate` — the closed-loop LMI (3.21) for given gains.

The LMI route and the certificate use cvxpy (``pip install 'lipschitz_ctl[lmi]'``);
they are imported on first use, so the ARE route needs only numpy/scipy/control.
"""

from __future__ import annotations

from typing import Any

from ... import lazy_exports
from .are_route import AreDesign, AreTuning, are_conditions, design_are, gamma_are, largest_alpha_are
from .conditions import ConditionCheck
from .system import LargeScaleSystem, Subsystem

# The LMI route and the (3.21) certificate need cvxpy (the [lmi] extra): imported on first use, so the
# ARE route works without it.
_LAZY = {
    "GainCertificate": ".certificate",
    "certify_gains": ".certificate",
    "closed_loop_matrix": ".certificate",
    "LmiDesign": ".lmi_route",
    "LmiOptions": ".lmi_route",
    "design_lmi": ".lmi_route",
}

__all__ = [
    "AreDesign",
    "AreTuning",
    "ConditionCheck",
    "GainCertificate",
    "LargeScaleSystem",
    "LmiDesign",
    "LmiOptions",
    "Subsystem",
    "are_conditions",
    "certify_gains",
    "closed_loop_matrix",
    "design_are",
    "design_lmi",
    "gamma_are",
    "largest_alpha_are",
]


def __getattr__(name: str) -> Any:
    return lazy_exports.resolve(__name__, _LAZY, name)


def __dir__() -> list[str]:
    return lazy_exports.names(globals(), _LAZY)
