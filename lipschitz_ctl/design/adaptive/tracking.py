"""The tracking form of Example 4.3: error dynamics (4.54)/(4.55).

With x = ζ - x_d the error obeys

    ẋ = M x + h u + h(d(ζ) + f_θᵀ(ζ)θ + θᵀG_z(ζ)z) + (M x_d - ẋ_d),   ζ = x + x_d,

The last term is missing in the printed (4.54a); it is matched (lies in the
span of h) exactly when the reference is compatible with the chain of
integrators, and then enters the law as the known disturbance
``w(t) = h⁺(M x_d - ẋ_d)`` added to d (for the link: ``w = -J s̈_d``, the
inertia feedforward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ...errors import AssumptionError
from ...validation import finite_scalar

FloatArray = NDArray[np.float64]


class Reference(Protocol):
    """A desired trajectory x_d(t) of the measured state with its derivative."""

    def state(self, t: float) -> FloatArray:
        """x_d(t)."""
        ...

    def rate(self, t: float) -> FloatArray:
        """ẋ_d(t)."""
        ...


@dataclass(frozen=True)
class SinusoidReference:
    """x_d(t) = [A sin(ωt), Aω cos(ωt)] (Example 4.3: A = 1, ω = 0.4π)."""

    amplitude: float
    omega: float

    def __post_init__(self) -> None:
        finite_scalar("amplitude", self.amplitude)
        finite_scalar("omega", self.omega)

    def state(self, t: float) -> FloatArray:
        A, w = self.amplitude, self.omega
        return np.array([A * np.sin(w * t), A * w * np.cos(w * t)])

    def rate(self, t: float) -> FloatArray:
        A, w = self.amplitude, self.omega
        return np.array([A * w * np.cos(w * t), -A * w * w * np.sin(w * t)])


def reference_feedforward(M: FloatArray, h: FloatArray, x_d: FloatArray, xd_dot: FloatArray) -> float:
    """The matched reference term w with h·w = M x_d - ẋ_d in the error dynamics (4.54a).

    Raises
    ------
    AssumptionError
        ``"(4.54) matching"`` when M x_d - ẋ_d is not in the span of h (the
        reference cannot be tracked exactly by a matched law).
    """
    r = M @ x_d - xd_dot
    w = float(h @ r / (h @ h))
    res = r - h * w
    resid = math.sqrt(float(res @ res))
    if resid > 1e-9 * max(1.0, math.sqrt(float(r @ r))):
        raise AssumptionError(
            "(4.54) matching",
            f"M x_d - ẋ_d = {np.round(r, 6).tolist()} is not in the span of h = {h.tolist()} (residual {resid:.3g})",
            residual=resid,
        )
    return w
