"""Adaptive control of the time-varying base link (Sec. 5.2.2-5.2.3) and the ideal controller.

The base link of the Megatorque arm is the 1-DOF mechanical system (5.102)

    I(t) qdd1 + dI/dt qd1 + f_v qd1 + f_c sgn(qd1) - d(t) = tau1.

In the form (5.71) this is M = I, C = 0, F = dI/dt (P5.3 holds: dM/dt - 2C - F = 0)
and g = f_v qd1 + f_c sgn(qd1) - d, with theta^* = [I, d, f_v, f_c]. The thesis
approximates I and d by first-order polynomials per window and the friction
coefficients by constants, so the estimated coefficient vector is
theta = [I0, I1, d0, d1, f_v, f_c] (orders 1, 1, 0, 0).

Regressors (5.85)-(5.86), with qr_dot = qd_dot_d - Gamma e, qr_ddot = qdd_d - Gamma e_dot::

    Y1 = [qr_ddot, -1, qd1, sgn(qd1)]          (multiplies theta^*)
    Y2 = [(qd1 + qr_dot) / 2, 0, 0, 0]          (multiplies dtheta^*/dt)
    Y  = Y1 Lambda(t, t0) + Y2 dLambda/dt(t, t0)   (5.87)
       = [qr_ddot, (t - t0) qr_ddot + (qd1 + qr_dot) / 2, -1, -(t - t0), qd1, sgn(qd1)].

The sign is smoothed, tanh(v / v_s), with ``sign_smoothing`` from the config
(same form as the simulated friction; the drive velocity is quantized to
0.02 rad/s, so an exact sign would switch on quantization noise near rest).

Classes (all pure; time is passed in):

* :class:`DesiredTrajectory` - q_d1 = A sin(omega t) and its derivatives.
* :class:`ElbowTorqueSchedule` - the piecewise-constant elbow torque (4 N m, then 3 N m).
* :class:`BaseLinkEstimator` - projected gradient (5.93) with window resetting (5.96).
* :class:`AdaptiveBaseController` - control law (5.79) with the robust term (5.97).
* :class:`IdealBaseController` - the ideal non-adaptive controller (5.107) with (5.109).

All ``from_config`` constructors take the whole scenario mapping
(``config/megatorque.yaml``) and read the sections they name.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, ValidationError
from ..estimation.local_polynomial import LocalPolynomialBasis, ResettingWindow
from ..estimation.projection import SmoothProjection
from ..models.megatorque import MegatorqueParams, base_link_disturbance_bar, base_link_inertia_rate
from ..validation import as_vector, finite_scalar, positive

FloatArray = NDArray[np.float64]

#: Polynomial orders of theta^* = [I, d, f_v, f_c] used in Sec. 5.2.3.
BASE_LINK_ORDERS: tuple[int, int, int, int] = (1, 1, 0, 0)
#: Names of the six estimated coefficients.
BASE_LINK_COEFFS: tuple[str, ...] = ("I0", "I1", "d0", "d1", "fv", "fc")

__all__ = [
    "BASE_LINK_COEFFS",
    "BASE_LINK_ORDERS",
    "AdaptiveBaseController",
    "BaseLinkEstimate",
    "BaseLinkEstimator",
    "BaseLinkTrace",
    "DesiredTrajectory",
    "ElbowTorqueSchedule",
    "IdealBaseController",
    "TrackingSignals",
    "base_link_regressor",
    "base_link_regressors",
    "tracking_signals",
]


def _section(cfg: Mapping[str, Any], name: str) -> Mapping[str, Any]:
    sec = cfg.get(name) if isinstance(cfg, Mapping) else None
    if not isinstance(sec, Mapping):
        raise ConfigError(f"megatorque config: missing section {name!r}")
    return sec


def _key(sec: Mapping[str, Any], section: str, key: str) -> Any:
    if key not in sec:
        raise ConfigError(f"megatorque config: missing key {section}.{key}")
    return sec[key]


def _finite_measurement(name: str, value: Any) -> float:
    return finite_scalar(f"measurement {name}", value)


def _period(dt: Any) -> float:
    """``positive("dt", dt)`` with a shortcut for the usual finite float > 0 (this runs at every tick)."""
    if type(dt) is float and 0.0 < dt < math.inf:
        return dt
    return positive("dt", dt)


# ----------------------------------------------------------------------------
# Reference signals
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class DesiredTrajectory:
    """q_d1(t) = amplitude sin(omega t) (Sec. 5.2.3: 0.5 sin(pi t)) with its derivatives."""

    amplitude: float = 0.5
    omega: float = math.pi

    def __post_init__(self) -> None:
        finite_scalar("amplitude", self.amplitude)
        positive("omega", self.omega)

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> DesiredTrajectory:
        """From section ``trajectory`` (keys ``amplitude`` rad, ``omega`` rad/s)."""
        sec = _section(cfg, "trajectory")
        return cls(float(_key(sec, "trajectory", "amplitude")), float(_key(sec, "trajectory", "omega")))

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(q_d, dq_d/dt, d^2 q_d/dt^2) at time t."""
        s = math.sin(self.omega * t)
        c = math.cos(self.omega * t)
        a, w = self.amplitude, self.omega
        return a * s, a * w * c, -a * w * w * s


@dataclass(frozen=True)
class ElbowTorqueSchedule:
    """Piecewise-constant elbow torque: ``torques[i]`` on [switch_times[i-1], switch_times[i]).

    Sec. 5.2.3: 4 N m for the first 16 s, then 3 N m.
    """

    torques: tuple[float, ...] = (4.0, 3.0)
    switch_times: tuple[float, ...] = (16.0,)

    def __post_init__(self) -> None:
        tq = as_vector("elbow torques", self.torques)
        sw = as_vector("elbow switch_times", self.switch_times) if len(self.switch_times) else np.zeros(0)
        if sw.size != tq.size - 1:
            raise ValidationError(
                f"elbow schedule needs len(switch_times) = len(torques) - 1, got {sw.size} and {tq.size}"
            )
        if sw.size > 1 and np.any(np.diff(sw) <= 0):
            raise ValidationError(f"elbow switch_times must increase strictly, got {sw.tolist()}")
        object.__setattr__(self, "torques", tuple(float(v) for v in tq))
        object.__setattr__(self, "switch_times", tuple(float(v) for v in sw))

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> ElbowTorqueSchedule:
        """From section ``elbow`` (keys ``torques`` N m, ``switch_times`` s)."""
        sec = _section(cfg, "elbow")
        return cls(tuple(_key(sec, "elbow", "torques")), tuple(_key(sec, "elbow", "switch_times")))

    def __call__(self, t: float) -> float:
        """Elbow torque tau2(t) in N m."""
        for ts, tq in zip(self.switch_times, self.torques):
            if t < ts:
                return tq
        return self.torques[-1]


# ----------------------------------------------------------------------------
# Tracking signals and regressors
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class TrackingSignals:
    """e = q1 - q_d1, e_dot, e_v = e_dot + Gamma e, qr_dot = dq_d - Gamma e, qr_ddot = ddq_d - Gamma e_dot."""

    e: float
    e_dot: float
    e_v: float
    qr_dot: float
    qr_ddot: float


def tracking_signals(traj: DesiredTrajectory, gamma: float, t: float, q1: float, qd1: float) -> TrackingSignals:
    """The error signals of Sec. 5.2.2 (e_v = e_dot + Gamma e, qr_dot = qd_dot - Gamma e)."""
    qd, qd_dot, qd_ddot = traj(t)
    e = q1 - qd
    e_dot = qd1 - qd_dot
    return TrackingSignals(e, e_dot, e_dot + gamma * e, qd_dot - gamma * e, qd_ddot - gamma * e_dot)


def base_link_regressors(qd1: float, qr_dot: float, qr_ddot: float, sign_smoothing: float
                         ) -> tuple[FloatArray, FloatArray]:
    """Y1 and Y2 of (5.85)-(5.86) for the base link (5.102), theta^* = [I, d, f_v, f_c].

    Returns
    -------
    Y1, Y2 : ndarray(4)
        Y1 theta^* + Y2 dtheta^*/dt = I qr_ddot + dI/dt (qd1 + qr_dot)/2 - d + f_v qd1 + f_c sgn(qd1).
    """
    y1 = np.array([qr_ddot, -1.0, qd1, math.tanh(qd1 / sign_smoothing)])
    y2 = np.array([0.5 * (qd1 + qr_dot), 0.0, 0.0, 0.0])
    return y1, y2


def base_link_regressor(tau: float, qd1: float, qr_dot: float, qr_ddot: float, sign_smoothing: float) -> FloatArray:
    """Y = Y1 Lambda(t, t0) + Y2 dLambda/dt(t, t0) of (5.87) in closed form, tau = t - t0.

    For orders (1, 1, 0, 0): Lambda = blockdiag([1, tau], [1, tau], 1, 1) and
    dLambda/dt = blockdiag([0, 1], [0, 1], 0, 0), so
    Y = [qr_ddot, tau qr_ddot + (qd1 + qr_dot)/2, -1, -tau, qd1, sgn(qd1)].
    """
    return np.array(
        [qr_ddot, tau * qr_ddot + 0.5 * (qd1 + qr_dot), -1.0, -tau, qd1, math.tanh(qd1 / sign_smoothing)]
    )


# ----------------------------------------------------------------------------
# Estimator (5.93) + (5.96)
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class BaseLinkEstimate:
    """The estimator's output at time ``t`` (window start ``t0``).

    Attributes
    ----------
    theta_hat
        Coefficients [I0, I1, d0, d1, f_v, f_c] valid on the current window.
    theta_star
        theta^*_hat(t) = Lambda(t, t0) theta_hat = [I_hat, d_hat, fv_hat, fc_hat] (5.80).
    phi_star
        phi^*_hat(t) = dLambda/dt theta_hat = [dI_hat/dt, dd_hat/dt, 0, 0] (5.81).
    reset
        Whether the window was reset (5.96) at this call.
    """

    t: float
    t0: float
    theta_hat: FloatArray
    theta_star: FloatArray
    phi_star: FloatArray
    reset: bool

    @property
    def I_hat(self) -> float:
        """Estimated base-link inertia I(t) (kg m^2)."""
        return float(self.theta_star[0])

    @property
    def d_hat(self) -> float:
        """Estimated disturbance d(t) (N m)."""
        return float(self.theta_star[1])

    @property
    def fv_hat(self) -> float:
        """Estimated viscous friction coefficient (N m s/rad)."""
        return float(self.theta_star[2])

    @property
    def fc_hat(self) -> float:
        """Estimated Coulomb friction (N m)."""
        return float(self.theta_star[3])

    @property
    def Idot_hat(self) -> float:
        """Estimated dI/dt (kg m^2/s)."""
        return float(self.phi_star[0])


class BaseLinkEstimator:
    """Projected gradient estimator (5.93) with local-polynomial windows and resetting (5.96).

    theta_hat_dot = Gamma_1 Proj(theta_hat, -Y^T e_v) within each window of length T;
    at each window start theta_hat <- B(t_{r,i+1}, t_{r,i}) theta_hat (5.96), which keeps
    theta^*_hat(t) continuous.

    Parameters
    ----------
    trajectory
        The desired trajectory (needed for e_v and the regressor Y).
    gamma
        Gamma of e_v = e_dot + Gamma e (> 0), the same as the controller's.
    gamma1
        Diagonal of Gamma_1 (>= 0; all zeros freezes the estimate: adaptation off).
    theta0
        Initial coefficients theta_hat(0) (6 entries), must lie inside the projection set.
    projection
        The smooth projection (5.90)-(5.92) on the coefficient box.
    window
        Window length T (> 0), s.
    sign_smoothing
        v_s of tanh(v / v_s) in the regressor (> 0), rad/s.
    t_start
        Start of the first window (s).

    Notes
    -----
    Discretization: at ``step(t, dt, ...)`` the window is advanced (and reset if
    ``t`` entered a new one), the estimate at ``t`` is returned, and theta_hat is
    advanced to ``t + dt`` by one explicit-Euler step of (5.93) using the signals
    at ``t`` (followed by the projection's discrete-time retraction along the
    Gamma_1-weighted normal, which never moves a coordinate with a zero gain).
    Inputs are the measured base position and the drive's velocity; nothing else.
    """

    def __init__(
        self,
        trajectory: DesiredTrajectory,
        *,
        gamma: float,
        gamma1: Sequence[float],
        theta0: Sequence[float],
        projection: SmoothProjection,
        window: float,
        sign_smoothing: float,
        t_start: float = 0.0,
    ) -> None:
        self.basis = LocalPolynomialBasis(BASE_LINK_ORDERS)
        n = self.basis.n_coeffs
        self.gamma = positive("Gamma (error gain)", gamma)
        g1 = as_vector("Gamma_1", gamma1, size=n)
        if np.any(g1 < 0):
            raise ValidationError(f"Gamma_1 must be >= 0 (diagonal), got {g1.tolist()}")
        if projection.n != n:
            raise ValidationError(f"projection box has {projection.n} entries, the estimator needs {n}")
        self.sign_smoothing = positive("sign_smoothing", sign_smoothing)
        self.window = ResettingWindow(window, t_start)
        self.projection = projection
        self.gamma1 = g1
        self._adapting = bool(np.any(g1 > 0))
        self._gamma1_list: list[float] = g1.tolist()
        self.trajectory = trajectory
        self._theta0 = projection.check_initial(theta0).copy()
        self._th: list[float] = self._theta0.tolist()  # theta_hat as Python floats (see _step_trusted)
        self.resets = 0

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> BaseLinkEstimator:
        """From sections ``estimator`` (window, gamma1, theta0, lower, upper, projection_q,
        projection_eps), ``adaptive`` (Gamma, sign_smoothing) and ``trajectory``."""
        est = _section(cfg, "estimator")
        ada = _section(cfg, "adaptive")
        proj = SmoothProjection.from_bounds(
            _key(est, "estimator", "lower"),
            _key(est, "estimator", "upper"),
            q=float(_key(est, "estimator", "projection_q")),
            eps=float(_key(est, "estimator", "projection_eps")),
        )
        return cls(
            DesiredTrajectory.from_config(cfg),
            gamma=float(_key(ada, "adaptive", "Gamma")),
            gamma1=_key(est, "estimator", "gamma1"),
            theta0=_key(est, "estimator", "theta0"),
            projection=proj,
            window=float(_key(est, "estimator", "window")),
            sign_smoothing=float(_key(ada, "adaptive", "sign_smoothing")),
        )

    @property
    def theta(self) -> FloatArray:
        """theta_hat: the current coefficients [I0, I1, d0, d1, f_v, f_c] (a copy)."""
        return np.array(self._th)

    @theta.setter
    def theta(self, value: Any) -> None:
        self._th = as_vector("theta_hat", value, size=self.basis.n_coeffs).tolist()

    def reset_state(self) -> None:
        """Back to theta_hat(0) and the first window."""
        self._th = self._theta0.tolist()
        self.window.index = 0
        self.resets = 0

    def regressor(self, t: float, t0: float, sig: TrackingSignals, qd1: float) -> FloatArray:
        """Y = Y1 Lambda(t, t0) + Y2 dLambda/dt (5.87) for the base link (6 entries)."""
        y1, y2 = base_link_regressors(qd1, sig.qr_dot, sig.qr_ddot, self.sign_smoothing)
        return y1 @ self.basis.Lambda(t, t0) + y2 @ self.basis.Lambda_dot(t, t0)

    def step(self, t: float, dt: float, q1: float, qd1: float) -> BaseLinkEstimate:
        """Estimate at ``t`` from the base position ``q1`` and drive velocity ``qd1``; advance to t + dt.

        Raises
        ------
        ValidationError
            Non-finite measurement, dt <= 0, or time running backwards (before any state change).
        """
        tt = _finite_measurement("t", t)
        q = _finite_measurement("q1", q1)
        v = _finite_measurement("qd1", qd1)
        h = _period(dt)
        if self.window.index_at(tt) < self.window.index:
            raise ValidationError(f"time must be non-decreasing: t = {tt} is before window start {self.window.t0}")
        th, t0, tau, reset = self._step_trusted(tt, h, q, v)
        i0, i1, d0, d1, fv, fc = th
        # theta^*_hat = Lambda theta_hat (5.80), phi^*_hat = dLambda/dt theta_hat (5.81), orders (1, 1, 0, 0)
        return BaseLinkEstimate(
            t=tt,
            t0=t0,
            theta_hat=np.array(th),
            theta_star=np.array([i0 + tau * i1, d0 + tau * d1, fv, fc]),
            phi_star=np.array([i1, d1, 0.0, 0.0]),
            reset=reset,
        )

    def run(self, t: Any, dt: float, q1: Any, qd1: Any) -> BaseLinkTrace:
        """:meth:`step` over N samples at once: the estimates at ``t[k]`` from ``q1[k]``, ``qd1[k]``.

        Equals N calls of :meth:`step` bit for bit; the inputs are validated once
        here instead of at every sample (the replay of a recorded run uses this).

        Raises
        ------
        ValidationError
            Inputs not 1-D of equal length, non-finite, dt <= 0, or a sample in an
            earlier window than the one before it (as :meth:`step` checks), all
            before any state change.
        """
        h = positive("dt", dt)
        tv = as_vector("t", t)
        qv = as_vector("q1", q1, size=tv.size)
        vv = as_vector("qd1", qd1, size=tv.size)
        # step()'s check for every sample: no sample lies in an earlier window than the one before it
        win = self.window
        index = np.floor((tv - win.t_start) / win.T + 1e-9)  # ResettingWindow.index_at, elementwise
        prev = np.concatenate([[float(win.index)], np.maximum.accumulate(index)[:-1]])
        back = np.flatnonzero(index < prev)
        if back.size:
            k = int(back[0])
            raise ValidationError(
                f"time must be non-decreasing: t[{k}] = {tv[k]} is before window start "
                f"{win.t_start + prev[k] * win.T}")
        step = self._step_trusted
        rows = [step(tk, h, qk, vk) for tk, qk, vk in zip(tv.tolist(), qv.tolist(), vv.tolist())]
        n = len(rows)
        theta = np.array([r[0] for r in rows], dtype=float).reshape(n, self.basis.n_coeffs)
        t0 = np.array([r[1] for r in rows], dtype=float)
        tau = np.array([r[2] for r in rows], dtype=float)
        # theta^*_hat (5.80) and phi^*_hat (5.81): elementwise the same float operations as step()
        theta_star = np.column_stack(
            [theta[:, 0] + tau * theta[:, 1], theta[:, 2] + tau * theta[:, 3], theta[:, 4], theta[:, 5]])
        phi_star = np.column_stack([theta[:, 1], theta[:, 3], np.zeros(n), np.zeros(n)])
        reset = np.array([r[3] for r in rows], dtype=bool)
        return BaseLinkTrace(tv.copy(), t0, theta, theta_star, phi_star, reset)

    def _step_trusted(self, tt: float, h: float, q: float, v: float) -> tuple[list[float], float, float, bool]:
        """The state update of :meth:`step` for validated inputs (finite floats, h > 0, t not decreasing).

        Returns theta_hat at ``tt`` (a list the caller may keep), the window start
        t0, tau = tt - t0 and whether the window was reset (5.96); theta_hat is
        advanced to tt + h by (5.93). Python floats throughout: the vectors have
        six entries, for which numpy's per-call overhead exceeds the arithmetic.
        """
        reset = self.window.advance(tt)
        if reset is not None:
            old = np.array(self._th)
            shifted = self.basis.shift(float(reset[1] - reset[0])) @ old  # B(t_r, t0) (5.96)
            # pull back onto {P <= 1} only along coordinates that adapt or that the reset moved
            w = [g if g > 0.0 else (1.0 if a != b else 0.0)
                 for g, a, b in zip(self._gamma1_list, shifted.tolist(), self._th)]
            self._th = self.projection.retract(shifted, w).tolist()
            self.resets += 1
        t0 = self.window.t0
        tau = tt - t0
        th = self._th
        if self._adapting:
            # e_v, qr_dot, qr_ddot (Sec. 5.2.2) and -Y^T e_v with Y in closed form (base_link_regressor)
            qd, qd_dot, qd_ddot = self.trajectory(tt)
            lam = self.gamma
            e = q - qd
            e_dot = v - qd_dot
            e_v = e_dot + lam * e
            qr_dot = qd_dot - lam * e
            qr_ddot = qd_ddot - lam * e_dot
            y = [
                -e_v * qr_ddot,
                -e_v * (tau * qr_ddot + 0.5 * (v + qr_dot)),
                e_v,
                e_v * tau,
                -e_v * v,
                -e_v * math.tanh(v / self.sign_smoothing),
            ]
            self._th = self.projection.step_list(th, self._gamma1_list, y, h)  # (5.93)
        return th, t0, tau, reset is not None


@dataclass(frozen=True)
class BaseLinkTrace:
    """What :meth:`BaseLinkEstimator.run` returns: the :class:`BaseLinkEstimate` fields of N samples.

    Attributes
    ----------
    t, t0 : ndarray(N)
        Sample times and window starts.
    theta_hat : ndarray(N, 6)
        Coefficients [I0, I1, d0, d1, f_v, f_c].
    theta_star, phi_star : ndarray(N, 4)
        theta^*_hat(t) (5.80) and phi^*_hat(t) (5.81).
    reset : ndarray(N) of bool
        Whether the window was reset (5.96) at that sample.
    """

    t: FloatArray
    t0: FloatArray
    theta_hat: FloatArray
    theta_star: FloatArray
    phi_star: FloatArray
    reset: NDArray[np.bool_]


# ----------------------------------------------------------------------------
# Controllers
# ----------------------------------------------------------------------------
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
        a = _section(cfg, "adaptive")
        return cls(
            DesiredTrajectory.from_config(cfg),
            gamma=float(_key(a, "adaptive", "Gamma")),
            Kv=float(_key(a, "adaptive", "Kv")),
            k_delta_theta=float(_key(a, "adaptive", "k_delta_theta")),
            k_delta_theta_dot=float(_key(a, "adaptive", "k_delta_theta_dot")),
            k_d=float(_key(a, "adaptive", "k_d")),
            eps0=float(_key(a, "adaptive", "eps0")),
            sign_smoothing=float(_key(a, "adaptive", "sign_smoothing")),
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
        tt = _finite_measurement("t", t)
        q = _finite_measurement("q1", q1)
        v = _finite_measurement("qd1", qd1)
        _period(dt)
        sig = tracking_signals(self.trajectory, self.gamma, tt, q, v)
        self.last = sig
        sgn = math.tanh(v / self.sign_smoothing)
        half = 0.5 * (v + sig.qr_dot)
        ts = estimate.theta_star
        # Y1 theta^*_hat + Y2 phi^*_hat with Y1 = [qr_ddot, -1, qd1, sgn], Y2 = [half, 0, 0, 0] (5.85)-(5.86)
        model = float(ts[0]) * sig.qr_ddot - float(ts[1]) + float(ts[2]) * v + float(ts[3]) * sgn
        model += float(estimate.phi_star[0]) * half
        norm_y1 = math.sqrt(sig.qr_ddot * sig.qr_ddot + 1.0 + v * v + sgn * sgn)
        return -self.Kv * sig.e_v + model + self._robust(norm_y1, abs(half), sig.e_v)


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
        s = _section(cfg, "ideal")
        return cls(
            MegatorqueParams.from_config(cfg),
            DesiredTrajectory.from_config(cfg),
            xi=float(_key(s, "ideal", "xi")),
            omega_n=float(_key(s, "ideal", "omega_n")),
            Fv1=float(_key(s, "ideal", "Fv1")),
            Fv2=float(_key(s, "ideal", "Fv2")),
            Fc1=float(_key(s, "ideal", "Fc1")),
            Fc2=float(_key(s, "ideal", "Fc2")),
            eps=float(_key(s, "ideal", "eps")),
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
        tt = _finite_measurement("t", t)
        x1 = _finite_measurement("q1", q1)
        v1 = _finite_measurement("qd1", qd1)
        x2 = _finite_measurement("q2", q2)
        v2 = _finite_measurement("qd2", qd2)
        u2 = _finite_measurement("tau2", tau2)
        _period(dt)
        p = self.params
        qd, qd_dot, qd_ddot = self.trajectory(tt)
        e = x1 - qd
        e_dot = v1 - qd_dot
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
