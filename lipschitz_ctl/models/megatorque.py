"""The NSK Megatorque two-link direct-drive arm (Sec. 5.2.3) and its base-link reduction.

State ``x = [q1, q2, qd1, qd2]`` (base angle, elbow angle, their rates, rad and
rad/s); input ``tau = [tau1, tau2]`` (N m). The arm obeys (5.100)::

    M(q) qdd + C(q, qd) qd = tau - f_f,
    M = [[p1 + 2 p3 c2, p2 + p3 c2], [p2 + p3 c2, p2]],
    C = [[-p3 qd2 s2, -p3 (qd1 + qd2) s2], [p3 qd1 s2, 0]],

with viscous + Coulomb friction ``f_i = f_vi qd_i + f_ci sgn(qd_i)`` on both
joints (5.105). For integration the sign is smoothed, ``sgn(v) ~ tanh(v / v_s)``
with ``v_s = sign_smoothing`` (0.01 rad/s by default): the exact sign makes the
right-hand side discontinuous at rest, a fixed-step integrator then chatters;
at the speeds of the experiment (``|qd2|`` ~ 6-20 rad/s, ``|qd1|`` up to 1.57 rad/s)
tanh(v/v_s) equals sgn(v) to machine precision except within a few v_s of zero.

Seen from the base link the arm is the 1-DOF system (5.102)
``I(t) qdd1 + dI/dt qd1 + f1 = tau1 + d(t)`` with the inertia (5.103) and the
disturbance (5.104) computed here from the arm state, so the offline runs can
compare estimates with the truth exactly (the identity (5.101)-(5.104) is
checked against (5.100) in the tests).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, ValidationError
from ..validation import as_vector, positive

FloatArray = NDArray[np.float64]

__all__ = [
    "MegatorqueParams",
    "arm_dynamics",
    "arm_inertia",
    "base_link_disturbance",
    "base_link_disturbance_bar",
    "base_link_inertia",
    "base_link_inertia_rate",
    "friction",
]


@dataclass(frozen=True)
class MegatorqueParams:
    """Physical and drive constants of the NSK Megatorque arm.

    Attributes
    ----------
    p1, p2, p3
        Coupled inertial parameters of (5.100) (kg m^2); thesis: 3.4, 0.2, 0.15 (no payload).
    fv1, fc1
        Base viscous (N m s/rad) and Coulomb (N m) friction (5.105). Not printed in
        Ch. 5; defaults: fc1 = 1.557 N m, the Coulomb level identified on the same
        base link in Example 4.3, and fv1 = 0.1 N m s/rad, the bound F_v1 of (5.109).
    fv2, fc2
        Elbow friction: 1/14 and 36/14 N m so that 4 N m and 3 N m give exactly
        20 and 6 rad/s in uncoupled steady state (see DESIGN.md).
    tau_max
        Torque limits (base, elbow) in N m: rated 240 and 40.
    resolver_counts
        Resolver counts per revolution (156,400): position quantum 2 pi / counts.
    max_speed
        Maximum motor speed in rev/s (3), reported against, not enforced.
    control_period
        Sampling period of the controller (0.002 s).
    sign_smoothing
        v_s of the smoothed sign tanh(v / v_s) used by the simulated friction (rad/s).
    """

    p1: float = 3.4
    p2: float = 0.2
    p3: float = 0.15
    fv1: float = 0.1
    fc1: float = 1.557
    fv2: float = 1.0 / 14.0
    fc2: float = 36.0 / 14.0
    tau_max: tuple[float, float] = (240.0, 40.0)
    resolver_counts: int = 156400
    max_speed: float = 3.0
    control_period: float = 0.002
    sign_smoothing: float = 0.01

    def __post_init__(self) -> None:
        for name in ("p1", "p2", "p3", "max_speed", "control_period", "sign_smoothing"):
            positive(name, getattr(self, name))
        for name in ("fv1", "fc1", "fv2", "fc2"):
            positive(name, getattr(self, name), allow_zero=True)
        lim = as_vector("tau_max", self.tau_max, size=2)
        if np.any(lim <= 0):
            raise ValidationError(f"tau_max must be two positive limits (N m), got {lim.tolist()}")
        object.__setattr__(self, "tau_max", (float(lim[0]), float(lim[1])))
        if int(self.resolver_counts) != self.resolver_counts or self.resolver_counts < 1:
            raise ValidationError(f"resolver_counts must be a positive integer, got {self.resolver_counts!r}")
        # M(q) must be positive definite for every q2: det = p1 p2 - p2^2 - p3^2 c2^2 > 0.
        det_min = self.p1 * self.p2 - self.p2**2 - self.p3**2
        if det_min <= 0 or self.p1 - 2 * self.p3 <= 0:
            raise ValidationError(
                "P5.1 (M(q) > 0 for all q) needs p1 p2 - p2^2 - p3^2 > 0 and p1 > 2 p3, got "
                f"p1 p2 - p2^2 - p3^2 = {det_min:.4g}, p1 - 2 p3 = {self.p1 - 2 * self.p3:.4g}"
            )

    @property
    def position_quantum(self) -> float:
        """Resolver resolution 2 pi / counts in rad."""
        return 2.0 * math.pi / self.resolver_counts

    @property
    def max_speed_rad(self) -> float:
        """Maximum speed in rad/s (2 pi * max_speed)."""
        return 2.0 * math.pi * self.max_speed

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> MegatorqueParams:
        """Build from the whole scenario mapping (sections ``arm`` and ``drive``).

        ``arm``: p1, p2, p3, fv1, fc1, fv2, fc2, tau_max, sign_smoothing;
        ``drive``: resolver_counts, max_speed_rev_s, control_period.

        Raises
        ------
        ConfigError
            If a section or key is missing.
        """
        try:
            arm = cfg["arm"]
            drive = cfg["drive"]
            return cls(
                p1=float(arm["p1"]),
                p2=float(arm["p2"]),
                p3=float(arm["p3"]),
                fv1=float(arm["fv1"]),
                fc1=float(arm["fc1"]),
                fv2=float(arm["fv2"]),
                fc2=float(arm["fc2"]),
                tau_max=tuple(float(v) for v in arm["tau_max"]),  # type: ignore[arg-type]
                sign_smoothing=float(arm["sign_smoothing"]),
                resolver_counts=int(drive["resolver_counts"]),
                max_speed=float(drive["max_speed_rev_s"]),
                control_period=float(drive["control_period"]),
            )
        except KeyError as exc:
            raise ConfigError(f"megatorque config: missing key {exc.args[0]!r} in sections arm/drive") from exc


def friction(params: MegatorqueParams, qd: Any) -> FloatArray:
    """Joint friction torques f_i = f_vi qd_i + f_ci sgn(qd_i), (5.105), with smoothed sign.

    Parameters
    ----------
    params
        Arm constants.
    qd
        Joint rates [qd1, qd2] (rad/s).
    """
    v = as_vector("qd", qd, size=2)
    vs = params.sign_smoothing
    return np.array(
        [
            params.fv1 * v[0] + params.fc1 * math.tanh(v[0] / vs),
            params.fv2 * v[1] + params.fc2 * math.tanh(v[1] / vs),
        ]
    )


def arm_inertia(params: MegatorqueParams, q2: float) -> FloatArray:
    """The inertia matrix M(q) of (5.100)."""
    c2 = math.cos(q2)
    m12 = params.p2 + params.p3 * c2
    return np.array([[params.p1 + 2.0 * params.p3 * c2, m12], [m12, params.p2]])


def arm_accel(
    p1: float, p2: float, p3: float, q2: float, qd1: float, qd2: float, r1: float, r2: float
) -> tuple[float, float]:
    """Joint accelerations of (5.100) for the net torques r = tau - f_f, scalar fast path.

    Solves M(q) qdd = r - C(q, qd) qd in closed form (2x2 inverse), pure floats so
    the simulator's inner loop carries no numpy overhead.
    """
    c2 = math.cos(q2)
    s2 = math.sin(q2)
    # C(q, qd) qd = [-p3 s2 (2 qd1 qd2 + qd2^2), p3 s2 qd1^2]
    b1 = r1 + p3 * s2 * (2.0 * qd1 * qd2 + qd2 * qd2)
    b2 = r2 - p3 * s2 * qd1 * qd1
    m11 = p1 + 2.0 * p3 * c2
    m12 = p2 + p3 * c2
    det = m11 * p2 - m12 * m12
    return (p2 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det


def arm_dynamics(params: MegatorqueParams, x: Any, tau: Any) -> FloatArray:
    """Right-hand side xdot of the two-link arm (5.100) with friction (5.105).

    Parameters
    ----------
    params
        Arm constants.
    x
        State [q1, q2, qd1, qd2].
    tau
        Motor torques [tau1, tau2] as applied (no saturation here).

    Returns
    -------
    ndarray
        [qd1, qd2, qdd1, qdd2].
    """
    xv = as_vector("x", x, size=4)
    tv = as_vector("tau", tau, size=2)
    f = friction(params, xv[2:])
    a1, a2 = arm_accel(params.p1, params.p2, params.p3, xv[1], xv[2], xv[3], tv[0] - f[0], tv[1] - f[1])
    return np.array([xv[2], xv[3], a1, a2])


def base_link_inertia(params: MegatorqueParams, q2: Any) -> Any:
    """I(t) = p1 - p2 - (p3^2 / p2) cos^2 q2, the base-link inertia (5.103). Accepts arrays."""
    c2 = np.cos(q2)
    return params.p1 - params.p2 - (params.p3**2 / params.p2) * c2**2


def base_link_inertia_rate(params: MegatorqueParams, q2: Any, qd2: Any) -> Any:
    """dI/dt = 2 (p3^2 / p2) cos q2 sin q2 qd2, the time derivative of (5.103). Accepts arrays."""
    return 2.0 * (params.p3**2 / params.p2) * np.cos(q2) * np.sin(q2) * qd2


def base_link_disturbance_bar(params: MegatorqueParams, q2: Any, qd1: Any, qd2: Any, tau2: Any) -> Any:
    """d-bar of (5.106): the part of d(t) (5.104) without elbow friction. Accepts arrays.

    d_bar = p3 ((qd1 + qd2)^2 + (p3/p2) c2 qd1^2 + (2 p3/p2) c2 qd1 qd2) s2 - (1 + (p3/p2) c2) tau2.
    """
    c2 = np.cos(q2)
    s2 = np.sin(q2)
    k = params.p3 / params.p2
    return params.p3 * ((qd1 + qd2) ** 2 + k * c2 * qd1**2 + 2.0 * k * c2 * qd1 * qd2) * s2 - (1.0 + k * c2) * tau2


def base_link_disturbance(params: MegatorqueParams, q2: Any, qd1: Any, qd2: Any, tau2: Any) -> Any:
    """The base-link disturbance d(t) of (5.104), including elbow friction f2 (5.105). Accepts arrays.

    d = d_bar + (1 + (p3/p2) c2) f2 with f2 = f_v2 qd2 + f_c2 tanh(qd2 / v_s).
    """
    f2 = params.fv2 * qd2 + params.fc2 * np.tanh(np.asarray(qd2, dtype=float) / params.sign_smoothing)
    k = params.p3 / params.p2
    return base_link_disturbance_bar(params, q2, qd1, qd2, tau2) + (1.0 + k * np.cos(q2)) * f2
