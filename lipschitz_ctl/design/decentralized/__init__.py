"""Decentralized output feedback for large-scale systems (Chapter 3).

* :mod:`.system` — the large-scale system (3.1) with A3.1/A3.2 checks;
* :mod:`.are_route` — the ARE route (§3.3): (3.53)-(3.59), (3.64)/(3.71),
  Remarks 3.7/3.12/3.13, Lemmas 3.7/3.8;
* :mod:`.lmi_route` — the two-step LMI route (§3.2): (3.28)-(3.31), (3.40)/(3.41);
* :mod:`.certificate` — the closed-loop LMI (3.21) for given gains.
"""

from .are_route import AreDesign, AreTuning, are_conditions, design_are, gamma_are, largest_alpha_are
from .certificate import GainCertificate, certify_gains, closed_loop_matrix
from .conditions import ConditionCheck
from .lmi_route import LmiDesign, LmiOptions, design_lmi
from .system import LargeScaleSystem, Subsystem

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
