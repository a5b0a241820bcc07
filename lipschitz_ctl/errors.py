"""The one exception hierarchy of lipschitz_ctl.

Every error raised on purpose by the package derives from
:class:`LipschitzCtlError`. Bad input subclasses :class:`ValueError`,
numerical failure subclasses :class:`numpy.linalg.LinAlgError`, so callers
that only know the built-ins can still catch them.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class LipschitzCtlError(Exception):
    """Base class of every error raised by lipschitz_ctl."""


class ValidationError(LipschitzCtlError, ValueError):
    """Input of the wrong shape, type or value (NaN, non-square, ...)."""


class AssumptionError(ValidationError):
    """A thesis assumption or sufficient condition does not hold.

    Parameters
    ----------
    condition
        Name of the violated condition, e.g. ``"(2.48)"`` or ``"A2.4 (A Hurwitz)"``.
    message
        What was expected and what was found, with the numbers.
    values
        The numbers involved, for programmatic use.
    """

    def __init__(self, condition: str, message: str, **values: Any) -> None:
        self.condition = condition
        self.values = values
        super().__init__(f"{condition} violated: {message}")


class ConfigError(ValidationError):
    """A scenario or node configuration is missing, malformed or out of range."""


class NumericalError(LipschitzCtlError, np.linalg.LinAlgError):
    """A numerical procedure failed (non-hyperbolic Hamiltonian, ill-conditioning, ...)."""


class InfeasibleError(NumericalError):
    """An optimization problem (LMI) was not solved to optimality/feasibility."""

    def __init__(self, message: str, *, status: str) -> None:
        self.status = status
        super().__init__(f"{message} (solver status: {status})")


class DriverError(LipschitzCtlError):
    """A hardware-abstraction driver was used out of its lifecycle or faulted."""


class BagError(LipschitzCtlError):
    """A recorded bag is missing, truncated or corrupted."""
