"""The adaptive estimator of the base link (Sec. 5.2.2-5.2.3): projected gradient (5.93) with resetting (5.96).

theta_hat = [I0, I1, d0, d1, f_v, f_c] (local polynomials of orders (1, 1, 0, 0) on windows of
length T) with the regressor (5.87) of :mod:`lipschitz_ctl.models.base_link_regressor`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ValidationError
from ..models.base_link_regressor import BASE_LINK_ORDERS, regressor_rows, windowed_regressor
from ..models.megatorque_reference import DesiredTrajectory, TrackingSignals, config_key, config_section
from ..validation import as_vector, finite_scalar, positive
from .local_polynomial import LocalPolynomialBasis, ResettingWindow
from .projection import SmoothProjection

FloatArray = NDArray[np.float64]

__all__ = ["BaseLinkEstimate", "BaseLinkEstimator", "BaseLinkTrace", "finite_measurement", "period"]


def finite_measurement(name: str, value: Any) -> float:
    """``value`` as a finite float, or a ValidationError naming ``measurement <name>``."""
    return finite_scalar(f"measurement {name}", value)


def period(dt: Any) -> float:
    """``positive("dt", dt)`` with a shortcut for the usual finite float > 0 (this runs at every tick)."""
    if type(dt) is float and 0.0 < dt < math.inf:
        return dt
    return positive("dt", dt)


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
        est = config_section(cfg, "estimator")
        ada = config_section(cfg, "adaptive")
        proj = SmoothProjection.from_bounds(
            config_key(est, "estimator", "lower"),
            config_key(est, "estimator", "upper"),
            q=float(config_key(est, "estimator", "projection_q")),
            eps=float(config_key(est, "estimator", "projection_eps")),
        )
        return cls(
            DesiredTrajectory.from_config(cfg),
            gamma=float(config_key(ada, "adaptive", "Gamma")),
            gamma1=config_key(est, "estimator", "gamma1"),
            theta0=config_key(est, "estimator", "theta0"),
            projection=proj,
            window=float(config_key(est, "estimator", "window")),
            sign_smoothing=float(config_key(ada, "adaptive", "sign_smoothing")),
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
        y1, y2 = regressor_rows(qd1, sig.qr_dot, sig.qr_ddot, self.sign_smoothing)
        return np.array(y1) @ self.basis.Lambda(t, t0) + np.array(y2) @ self.basis.Lambda_dot(t, t0)

    def step(self, t: float, dt: float, q1: float, qd1: float, *, adapt: bool = True) -> BaseLinkEstimate:
        """Estimate at ``t`` from the base position ``q1`` and drive velocity ``qd1``; advance to t + dt.

        ``adapt=False`` keeps theta_hat (the windows and their resets (5.96) still advance): the
        adaptation (5.93) assumes the control law is applied, so it is paused while the loop is open.

        Raises
        ------
        ValidationError
            Non-finite measurement, dt <= 0, or time running backwards (before any state change).
        """
        tt = finite_measurement("t", t)
        q = finite_measurement("q1", q1)
        v = finite_measurement("qd1", qd1)
        h = period(dt)
        if self.window.index_at(tt) < self.window.index:
            raise ValidationError(f"time must be non-decreasing: t = {tt} is before window start {self.window.t0}")
        th, t0, tau, reset = self._step_trusted(tt, h, q, v, adapt)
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

    def _step_trusted(self, tt: float, h: float, q: float, v: float, adapt: bool = True
                      ) -> tuple[list[float], float, float, bool]:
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
        if self._adapting and adapt:
            # e_v, qr_dot, qr_ddot (Sec. 5.2.2; the saturated error, see DesiredTrajectory) and -Y^T e_v (5.87)
            qd, qd_dot, qd_ddot = self.trajectory(tt)
            lam = self.gamma
            e_dot = v - qd_dot
            e, es_dot = self.trajectory.saturate(q - qd, e_dot)
            e_v = e_dot + lam * e
            y1, y2 = regressor_rows(v, qd_dot - lam * e, qd_ddot - lam * es_dot, self.sign_smoothing)
            y = [-e_v * yk for yk in windowed_regressor(tau, y1, y2)]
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
