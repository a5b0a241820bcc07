"""Chapter 4: adaptive controller and observer design for class (4.13).

* :mod:`.system` — the system description (4.13) and the checks of A4.4-A4.6;
* :mod:`.modified_form` — the modified form (4.14)-(4.15) with the reduction of Example 4.1;
* :mod:`.gains` — c, P (4.39), Γ, P_Z and the bundle :class:`AdaptiveDesign`;
* :mod:`.tracking` — references and the matched term of the error dynamics (4.54).
"""

from .gains import AdaptiveDesign, FeedbackDesign, design_adaptive, design_feedback, gamma_matrix, implied_Q
from .modified_form import Component, ModifiedForm, ModifiedTerms, build_modified_form
from .system import A45Report, AdaptiveSystem, check_a44, check_a45, lyapunov_margin
from .tracking import Reference, SinusoidReference, reference_feedforward

__all__ = [
    "A45Report",
    "AdaptiveDesign",
    "AdaptiveSystem",
    "Component",
    "FeedbackDesign",
    "ModifiedForm",
    "ModifiedTerms",
    "Reference",
    "SinusoidReference",
    "build_modified_form",
    "check_a44",
    "check_a45",
    "design_adaptive",
    "design_feedback",
    "gamma_matrix",
    "implied_Q",
    "lyapunov_margin",
    "reference_feedforward",
]
