"""Example 4.3: a single link with LuGre dynamic friction, (4.50)-(4.52).

    J s̈ = u - f_f,                                           (4.50)
    ż = ṡ - σ|ṡ| z / g(ṡ),                                  (4.51)
    f_f = θ₁ z + θ₂ ż + θ₃ ṡ,  g(v) = F_c + (F_s - F_c) e^{-(v/ω_s)²}   (4.52)

J = 3.4 kg·m² (the NSK Megatorque base link), σ = 340, F_s = 11 N·m,
F_c = 1.557 N·m, ω_s = 0.14 rad/s as printed. The true θ of the hardware are
not printed; :data:`DEFAULT_THETA` is our physically plausible choice:

* θ₁ = σ = 340 N·m/rad (bristle stiffness): then the steady-state friction
  is θ₁ z_ss = g(ṡ) sgn(ṡ), i.e. F_c = 1.557 N·m Coulomb and F_s = 11 N·m
  stiction as their names say;
* θ₃ = 1.2 N·m·s/rad (viscous), θ₂ = 0.7 N·m·s/rad (micro-damping),
  satisfying the LuGre passivity bound θ₂ < 4θ₃F_c/(F_s - F_c) = 0.79.

In the form (4.53) with ζ = [s, ṡ]: f_θ = [0, -ζ₂, -ζ₂],
G_z = [-1, σ|ζ₂|/g(ζ₂), 0]ᵀ, a_z = ζ₂, B_z = -σ|ζ₂|/g(ζ₂), h = [0, 1/J].
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ValidationError
from ..validation import positive

FloatArray = NDArray[np.float64]

DEFAULT_THETA = (340.0, 0.7, 1.2)


@dataclass(frozen=True)
class LuGreLink:
    """Parameters of (4.50)-(4.52) and the functions of its class-(4.13) form (4.53).

    Raises
    ------
    ValidationError
        A non-positive coefficient or F_s < F_c.
    """

    J: float = 3.4
    sigma: float = 340.0
    F_s: float = 11.0
    F_c: float = 1.557
    omega_s: float = 0.14
    theta: tuple[float, float, float] = DEFAULT_THETA

    def __post_init__(self) -> None:
        for name in ("J", "sigma", "F_s", "F_c", "omega_s"):
            positive(name, getattr(self, name))
        if self.F_s < self.F_c:
            raise ValidationError(f"LuGre needs F_s >= F_c, got F_s = {self.F_s} < F_c = {self.F_c}")
        th = tuple(float(v) for v in self.theta)
        if len(th) != 3:
            raise ValidationError(f"theta must hold (θ₁, θ₂, θ₃), got {self.theta}")
        for i, v in enumerate(th):
            positive(f"theta{i + 1}", v)
        object.__setattr__(self, "theta", th)

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> LuGreLink:
        """Build from the ``model`` section of ``config/lugre-link.yaml``."""
        return cls(
            J=float(cfg["J"]),
            sigma=float(cfg["sigma"]),
            F_s=float(cfg["F_s"]),
            F_c=float(cfg["F_c"]),
            omega_s=float(cfg["omega_s"]),
            theta=tuple(float(v) for v in cfg["theta"]),  # type: ignore[arg-type]
        )

    # ---------------------------------------------------------------- model
    def g(self, v: float) -> float:
        """g(ṡ) = F_c + (F_s - F_c) e^{-(ṡ/ω_s)²} of (4.52)."""
        r = abs(v) / self.omega_s
        # exp(-r²) underflows to 0 long before r² overflows; keep huge |v| finite (diverging runs).
        return self.F_c + (self.F_s - self.F_c) * (math.exp(-r * r) if r < 40.0 else 0.0)

    def rate_gain(self, v: float) -> float:
        """σ|ṡ| / g(ṡ), the gain of (4.51)."""
        return self.sigma * abs(v) / self.g(v)

    def z_rate(self, v: float, z: float) -> float:
        """ż of (4.51)."""
        return v - self.rate_gain(v) * z

    def friction(self, v: float, z: float) -> float:
        """f_f = θ₁z + θ₂ż + θ₃ṡ of (4.52)."""
        t1, t2, t3 = self.theta
        return t1 * z + t2 * self.z_rate(v, z) + t3 * v

    def steady_state_friction(self, v: float) -> float:
        """Friction at constant velocity v (ż = 0): θ₁ g(v) sgn(v)/σ + θ₃ v."""
        t1, _, t3 = self.theta
        return t1 * self.g(v) * float(np.sign(v)) / self.sigma + t3 * v

    def plant_rhs(self, zeta: FloatArray, z: FloatArray, u: float) -> tuple[FloatArray, FloatArray]:
        """(ζ̇, ż) of (4.50)-(4.51) with ζ = [s, ṡ] and the friction state z (length 1)."""
        v = float(zeta[1])
        zz = float(z[0])
        return np.array([v, (u - self.friction(v, zz)) / self.J]), np.array([self.z_rate(v, zz)])

    # ----------------------------------------------------- class (4.13) form
    @property
    def M(self) -> FloatArray:
        """M of (4.53a)."""
        return np.array([[0.0, 1.0], [0.0, 0.0]])

    @property
    def h(self) -> FloatArray:
        """h = [0, 1/J] of (4.53a)."""
        return np.array([0.0, 1.0 / self.J])

    def d(self, zeta: FloatArray) -> float:
        """d = 0 (no known nonlinearity besides friction)."""
        return 0.0

    def f_theta(self, zeta: FloatArray) -> FloatArray:
        """f_θ = [0, -ζ₂, -ζ₂] of (4.53a)."""
        return np.array([0.0, -zeta[1], -zeta[1]])

    def f_z(self, zeta: FloatArray) -> FloatArray:
        """f_z = 0 (z enters only through θ)."""
        return np.zeros(1)

    def G_z(self, zeta: FloatArray) -> FloatArray:
        """G_z = [-1, σ|ζ₂|/g(ζ₂), 0]ᵀ of (4.53a)."""
        return np.array([[-1.0], [self.rate_gain(float(zeta[1]))], [0.0]])

    def a_z(self, zeta: FloatArray) -> FloatArray:
        """a_z = ζ₂ of (4.53b)."""
        return np.array([zeta[1]])

    def B_z(self, zeta: FloatArray) -> FloatArray:
        """B_z = -σ|ζ₂|/g(ζ₂) of (4.53b)."""
        return np.array([[-self.rate_gain(float(zeta[1]))]])
