"""Example 2.1: the flexible-link robot (2.59).

x = [θ_m, ω_m, θ_l, ω_l] (motor angle, motor speed, link angle, link speed),
ẋ = Ax + Bu + Φ(x), y = Cx = [θ_m, ω_m], Φ(x) = [0, 0, 0, −3.33 sin x₃].
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..validation import as_matrix, as_square, finite_scalar

FloatArray = NDArray[np.float64]

STATE_NAMES = ("theta_m", "omega_m", "theta_l", "omega_l")
STATE_UNITS = ("rad", "rad/s", "rad", "rad/s")
OUTPUT_NAMES = ("theta_m", "omega_m")


@dataclass(frozen=True)
class FlexibleLinkModel:
    """The flexible-link robot (2.59): linear part (A, B, C) plus Φ(x) = [0,0,0,−a sin x₃].

    ``a`` (``phi_gain``) is also the Lipschitz constant γ of Φ.
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    phi_gain: float

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> FlexibleLinkModel:
        """Build from the ``model`` section of ``config/flexible-link.yaml``."""
        A = as_square("model.A", cfg["A"], n=4)
        return cls(
            A=A,
            B=as_matrix("model.B", cfg["B"], rows=4),
            C=as_matrix("model.C", cfg["C"], cols=4),
            phi_gain=finite_scalar("model.phi_gain", cfg["phi_gain"]),
        )

    @property
    def n(self) -> int:
        return int(self.A.shape[0])

    def phi(self, x: FloatArray, u: FloatArray | None = None) -> FloatArray:
        """Φ(x, u) of (2.59a)."""
        out = np.zeros(4)
        out[3] = -self.phi_gain * np.sin(x[2])
        return out

    def rhs(self, t: float, x: FloatArray, u: FloatArray) -> FloatArray:
        """ẋ = Ax + Bu + Φ(x, u) (2.59a)."""
        return self.A @ x + self.B @ u + self.phi(x, u)

    def output(self, x: FloatArray) -> FloatArray:
        """y = Cx (2.59b)."""
        return self.C @ x
