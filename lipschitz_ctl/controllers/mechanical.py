"""The control laws of the Megatorque base link (Sec. 5.2.2-5.2.3): adaptive (5.79) + (5.97) and ideal (5.107).

The base link of the Megatorque arm is the 1-DOF mechanical system (5.102)

    I(t) qdd1 + dI/dt qd1 + f_v qd1 + f_c sgn(qd1) - d(t) = tau1.

* :class:`AdaptiveBaseController` - control law (5.79) with the robust term (5.97), with the
  regressors (5.85)-(5.86) of :mod:`lipschitz_ctl.models.base_link_regressor` and the estimate of
  :class:`~lipschitz_ctl.estimation.base_link_estimator.BaseLinkEstimator`.
* :class:`IdealBaseController` - the ideal non-adaptive controller (5.107) with (5.109).

The reference q_d1 and the elbow schedule are in :mod:`lipschitz_ctl.models.megatorque_reference`.
All ``from_config`` constructors take the whole scenario mapping (``config/megatorque.yaml``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..estimation.base_link_estimator import BaseLinkEstimate, finite_measurement, period
from ..models.base_link_regressor import regressor_rows
from ..models.megatorque import MegatorqueParams, base_link_disturbance_bar, base_link_inertia_rate
from ..models.megatorque_reference import (
    DesiredTrajectory,
    TrackingSignals,
    config_key,
    config_section,
    tracking_signals,
)
from ..validation import positive

FloatArray = NDArray[np.float64]

__all__ = ["AdaptiveBaseController", "IdealBaseController"]


class AdaptiveBaseController:
    """The adaptive control law (5.79) with the robust term (5.97) for the base link (5.102).

    ::

        tau1 = -K_v e_v + Y1 theta^*_hat + Y2 phi^*_hat + delta_tau, i.e.
        -K_v e_v + I_hat qr_ddot + dI_hat/dt (qd1 + qr_dot)/2 + fv_hat qd1 + fc_hat sgn(qd1) - d_hat + delta_tau,

        delta_tau = -(k_dtheta ||Y1|| + k_ddtheta ||Y2|| + k_d) e_v / max(|e_v|, eps0)   (5.97).

    Parameters
    ----------
    trajectory
        Desired trajectory.
    gamma, Kv
        Gamma (e_v = e_dot + Gamma e) and K_v of (5.79), both > 0.
    k_delta_theta, k_delta_theta_dot, k_d, eps0
        Constants of (5.97): bounds (5.76), (5.77), ``k_d = sup |d|``, eps0 > 0.
    sign_smoothing
        v_s of tanh(v / v_s) in Y1 (> 0).
    """

    def __init__(
        self,
        trajectory: DesiredTrajectory,
        *,
        gamma: float,
        Kv: float,
        k_delta_theta: float,
        k_delta_theta_dot: float,
        k_d: float,
        eps0: float,
        sign_smoothing: float,
    ) -> None:
        self.trajectory = trajectory
        self.gamma = positive("Gamma (error gain)", gamma)
        self.Kv = positive("K_v", Kv)
        self.k_delta_theta = positive("k_delta_theta", k_delta_theta, allow_zero=True)
        self.k_delta_theta_dot = positive("k_delta_theta_dot", k_delta_theta_dot, allow_zero=True)
        self.k_d = positive("k_d", k_d, allow_zero=True)
        self.eps0 = positive("eps0", eps0)
        self.sign_smoothing = positive("sign_smoothing", sign_smoothing)
        self.last: TrackingSignals | None = None

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> AdaptiveBaseController:
        """From sections ``adaptive`` (Gamma, Kv, k_delta_theta, k_delta_theta_dot, k_d, eps0,
        sign_smoothing) and ``trajectory``."""
        a = config_section(cfg, "adaptive")
        return cls(
            DesiredTrajectory.from_config(cfg),
            gamma=float(config_key(a, "adaptive", "Gamma")),
            Kv=float(config_key(a, "adaptive", "Kv")),
            k_delta_theta=float(config_key(a, "adaptive", "k_delta_theta")),
            k_delta_theta_dot=float(config_key(a, "adaptive", "k_delta_theta_dot")),
            k_d=float(config_key(a, "adaptive", "k_d")),
            eps0=float(config_key(a, "adaptive", "eps0")),
            sign_smoothing=float(config_key(a, "adaptive", "sign_smoothing")),
        )

    def robust_term(self, y1: FloatArray, y2: FloatArray, e_v: float) -> float:
        """delta_tau of (5.97) (scalar e_v, so ``||e_v|| = |e_v|``)."""
        return self._robust(float(np.linalg.norm(y1)), float(np.linalg.norm(y2)), e_v)

    def _robust(self, norm_y1: float, norm_y2: float, e_v: float) -> float:
        gain = self.k_delta_theta * norm_y1 + self.k_delta_theta_dot * norm_y2 + self.k_d
        if abs(e_v) >= self.eps0:
            return -gain * math.copysign(1.0, e_v)
        return -gain * e_v / self.eps0

    def step(self, t: float, dt: float, q1: float, qd1: float, estimate: BaseLinkEstimate) -> float:
        """Base torque tau1 (N m, unsaturated) at time ``t`` from q1, the drive velocity qd1 and the estimate.

        ``dt`` is accepted for the common step signature; the law is static.

        Raises
        ------
        ValidationError
            On a non-finite measurement.
        """
        tt = finite_measurement("t", t)
        q = finite_measurement("q1", q1)
        v = finite_measurement("qd1", qd1)
        period(dt)
        sig = tracking_signals(self.trajectory, self.gamma, tt, q, v)
        self.last = sig
        y1, y2 = regressor_rows(v, sig.qr_dot, sig.qr_ddot, self.sign_smoothing)  # (5.85)-(5.86)
        ts = estimate.theta_star
        # Y1 theta^*_hat + Y2 phi^*_hat (the zero entries of Y2 dropped)
        model = float(ts[0]) * y1[0] + float(ts[1]) * y1[1] + float(ts[2]) * y1[2] + float(ts[3]) * y1[3]
        model += float(estimate.phi_star[0]) * y2[0]
        norm_y1 = math.sqrt(y1[0] * y1[0] + y1[1] * y1[1] + y1[2] * y1[2] + y1[3] * y1[3])
        return -self.Kv * sig.e_v + model + self._robust(norm_y1, abs(y2[0]), sig.e_v)


class IdealBaseController:
    """The ideal non-adaptive controller (5.107) with the robust friction term (5.109).

    ::

        tau1 = dI/dt qd1 - d_bar + I qdd_d1 - 2 I xi omega_n e_dot - I omega_n^2 e + delta_tau1,
        delta_tau1 = -e_dot / (|e_dot| + eps) mu,
        mu = (1 + p3/p2)(F_v2 |qd2| + F_c2) + F_v1 |qd1| + F_c1.

    I, dI/dt (5.103) and d_bar (5.106) are computed, as in the experiment, from
    the measured elbow angle and drive velocities, the elbow torque and the known
    p1, p2, p3, so :meth:`step` takes the elbow measurement and tau2 as well.
    """

    def __init__(
        self,
        params: MegatorqueParams,
        trajectory: DesiredTrajectory,
        *,
        xi: float,
        omega_n: float,
        Fv1: float,
        Fv2: float,
        Fc1: float,
        Fc2: float,
        eps: float,
    ) -> None:
        self.params = params
        self.trajectory = trajectory
        self.xi = positive("xi", xi)
        self.omega_n = positive("omega_n", omega_n)
        self.Fv1 = positive("F_v1", Fv1, allow_zero=True)
        self.Fv2 = positive("F_v2", Fv2, allow_zero=True)
        self.Fc1 = positive("F_c1", Fc1, allow_zero=True)
        self.Fc2 = positive("F_c2", Fc2, allow_zero=True)
        self.eps = positive("epsilon", eps)

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> IdealBaseController:
        """From sections ``ideal`` (xi, omega_n, Fv1, Fv2, Fc1, Fc2, eps), ``arm``, ``drive``, ``trajectory``."""
        s = config_section(cfg, "ideal")
        return cls(
            MegatorqueParams.from_config(cfg),
            DesiredTrajectory.from_config(cfg),
            xi=float(config_key(s, "ideal", "xi")),
            omega_n=float(config_key(s, "ideal", "omega_n")),
            Fv1=float(config_key(s, "ideal", "Fv1")),
            Fv2=float(config_key(s, "ideal", "Fv2")),
            Fc1=float(config_key(s, "ideal", "Fc1")),
            Fc2=float(config_key(s, "ideal", "Fc2")),
            eps=float(config_key(s, "ideal", "eps")),
        )

    def mu(self, qd1: float, qd2: float) -> float:
        """The friction bound mu of (5.109)."""
        p = self.params
        return (1.0 + p.p3 / p.p2) * (self.Fv2 * abs(qd2) + self.Fc2) + self.Fv1 * abs(qd1) + self.Fc1

    def step(self, t: float, dt: float, q1: float, qd1: float, q2: float, qd2: float, tau2: float) -> float:
        """Base torque tau1 (N m, unsaturated) of (5.107) from the measured arm state and elbow torque.

        Raises
        ------
        ValidationError
            On a non-finite measurement.
        """
        tt = finite_measurement("t", t)
        x1 = finite_measurement("q1", q1)
        v1 = finite_measurement("qd1", qd1)
        x2 = finite_measurement("q2", q2)
        v2 = finite_measurement("qd2", qd2)
        u2 = finite_measurement("tau2", tau2)
        period(dt)
        p = self.params
        qd, qd_dot, qd_ddot = self.trajectory(tt)
        e_dot = v1 - qd_dot
        e, _ = self.trajectory.saturate(x1 - qd, e_dot)  # the saturated error (DesiredTrajectory)
        inertia = p.p1 - p.p2 - (p.p3**2 / p.p2) * math.cos(x2) ** 2
        inertia_rate = float(base_link_inertia_rate(p, x2, v2))
        d_bar = float(base_link_disturbance_bar(p, x2, v1, v2, u2))
        wn = self.omega_n
        delta = -e_dot / (abs(e_dot) + self.eps) * self.mu(v1, v2)
        return (
            inertia_rate * v1
            - d_bar
            + inertia * qd_ddot
            - 2.0 * inertia * self.xi * wn * e_dot
            - inertia * wn * wn * e
            + delta
        )
