"""Identification of the Megatorque base link's I(t), d(t), f_v, f_c by modified LS / gradient (Sec. 5.1).

The base link obeys (5.102) ``I(t) q1'' + I'(t) q1' + f_v q1' + f_c sgn(q1') = tau1 + d(t)``.
The identifier writes it in the Newton form

    I(t) q1'' + f_v q1' + f_c sgn(q1') - d'(t) = tau1,   d'(t) = d(t) - I'(t) q1',

(d' is the net coupling torque of the elbow; the I'(t) q1' term of (5.102) is part of it) and
removes q1'' as in Sec. 5.1.1 / Example 5.1: both sides are passed through the stable filter
H(s) = lambda^2 / (s + lambda)^2 (the n = 2 case of (5.7)-(5.15), Lambda(s) = (s + lambda)^2),
the derivatives being moved onto the filter, which gives the linear parametric model (5.1)

    z = theta^*(t)^T phi,   z = H[tau1],
    phi = [s^2 H[q1], -H[1], s H[q1], H[sgn q1']],   theta^* = [I, d', f_v, f_c].

Only the resolver position q1, the sign of the drive velocity and the applied torque enter:
no differentiated signal. For time-varying theta^* the filter does not commute with the product
(the modelling error eta of (5.24)); to first order H[theta x] = theta(t - l) H[x] with the lag
l = 2 / lambda, so the identified local polynomials describe theta^*(t - l), and the reported
current estimate is the polynomial evaluated at t + l.

theta^*(t) is parametrised by local polynomials of orders (1, 1, 0, 0) on windows of length T
(5.43)-(5.45), the coefficients theta = [I0, I1, d0, d1, f_v, f_c] of Sec. 5.2.3, and estimated by
:class:`~.tv_identification.ModifiedLeastSquares` ((5.50)-(5.53)) or
:class:`~.tv_identification.ModifiedGradient` ((5.69)).

Sampling. ``step(t, dt, q1, qd1, tau1)`` takes the joint state sampled at ``t``: the quantized
position, the drive velocity (the mean speed over the period that ended at ``t``) and the torque
applied over that period (zero-order held, as the plant reports it). The filters are advanced
exactly over the elapsed time: the torque, the sign and the constant 1 are zero-order held, the
position is first-order held (linear between samples) -- both discretizations are exact for
such inputs (matrix exponential, :func:`scipy.linalg.expm`). After missed samples the reported
torque is held over the whole gap (the joint state carries only the last period's torque).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from ..errors import ConfigError, ValidationError
from ..validation import as_vector, finite_scalar, positive
from .base_link_estimator import BaseLinkEstimate
from .tv_identification import ModifiedGradient, ModifiedLeastSquares, TVEstimate

FloatArray = NDArray[np.float64]

__all__ = ["BASE_LINK_ID_ORDERS", "BaseLinkIdentifier", "BaseLinkIdentifierTrace", "filtered_model"]

#: Polynomial orders of [I, d', f_v, f_c] (Sec. 5.2.3: I0 + I1 (t - t0), d0 + d1 (t - t0), f_v, f_c).
BASE_LINK_ID_ORDERS = (1, 1, 0, 0)

Algorithm = Literal["ls", "gradient"]


def _holds(a1: float, a0: float, h: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Phi = e^{Ah}, G0 = int_0^h e^{As} ds B and G1 (first-order-hold term) for the companion A of s^2 + a1 s + a0.

    x(h) = Phi x(0) + G0 u(0) + G1 (u(h) - u(0)) for an input linear on [0, h]; G1 = 0 input slope
    gives the zero-order hold. From one matrix exponential of the augmented matrix (as scipy's
    ``cont2discrete(method='foh')`` builds it).
    """
    A = np.array([[-a1, -a0], [1.0, 0.0]])  # (5.13): x = [s/Lambda u, 1/Lambda u]
    B = np.array([[1.0], [0.0]])
    em = np.zeros((4, 4))
    em[:2, :2] = A * h
    em[:2, 2:3] = B * h
    em[2, 3] = 1.0
    ms = expm(em)
    return ms[:2, :2], ms[:2, 2], ms[:2, 3]


@dataclass
class BaseLinkIdentifierTrace:
    """:meth:`BaseLinkIdentifier.run` output (arrays over the N samples)."""

    t: FloatArray
    t0: FloatArray
    theta_hat: FloatArray  # (N, 6)
    theta_star: FloatArray  # (N, 4) [I_hat, d_hat, fv_hat, fc_hat] at t (lag compensated)
    phi_star: FloatArray  # (N, 4)
    z: FloatArray  # filtered torque
    phi: FloatArray  # (N, 4) filtered signals
    error: FloatArray  # normalized error (5.50)


def filtered_model(theta_star: Any, phi: Any) -> FloatArray:
    """theta^*(t)^T phi(t) of (5.1) row by row: the filtered torque the model predicts."""
    th = np.asarray(theta_star, dtype=float)
    ph = np.asarray(phi, dtype=float)
    if th.shape != ph.shape or th.ndim != 2 or th.shape[1] != 4:
        raise ValidationError(f"theta_star and phi must both be (N, 4), got {th.shape} and {ph.shape}")
    return np.asarray(np.sum(th * ph, axis=1), dtype=float)


class BaseLinkIdentifier:
    """Filtered linear parametric model of the base link + modified LS (5.50)-(5.53) or gradient (5.69).

    Parameters
    ----------
    algorithm
        ``"ls"`` (modified least squares with covariance resetting) or ``"gradient"``.
    filter_pole
        lambda of H(s) = lambda^2 / (s + lambda)^2 (> 0), rad/s.
    window
        Window length T of the local polynomials (> 0), s.
    rho0, rho1
        Covariance reset level and threshold of (5.51b)-(5.52) (LS only), rho0 > rho1 > 0.
    gamma
        Gain Gamma of (5.69a) (gradient only): scalar or the 6 diagonal entries.
    theta0
        Initial coefficients [I0, I1, d0, d1, f_v, f_c].
    reset_covariance_at_window
        LS: P = rho0 I at every window start ((5.51b) read with t0 the window start) or only by (5.52).
    sign_smoothing
        v_s of tanh(v / v_s) used for sgn(q1') (> 0), rad/s.
    lag_compensation
        Report theta^*_hat at t + 2/lambda (the filter's first-order lag, see the module notes).
    scales
        kappa = [kappa_I, kappa_d, kappa_v, kappa_c] (> 0): the laws run on phi_i kappa_i and
        theta_i / kappa_i, i.e. P(t0) = rho0 diag(kappa^2) (LS) and Gamma diag(kappa^2) (gradient)
        in the original coordinates, so that the fast d' adapts faster than the slow I, f_v, f_c.
    t_start
        Start of the first window.
    """

    labels_theta = ("I0", "I1", "d0", "d1", "fv", "fc")

    def __init__(
        self,
        *,
        algorithm: Algorithm = "ls",
        filter_pole: float,
        window: float,
        rho0: float = 1.0,
        rho1: float = 1e-3,
        gamma: Any = 1.0,
        theta0: Any,
        reset_covariance_at_window: bool = True,
        sign_smoothing: float = 0.01,
        lag_compensation: bool = True,
        scales: Any = (1.0, 1.0, 1.0, 1.0),
        t_start: float = 0.0,
    ) -> None:
        lam = positive("filter_pole (lambda)", filter_pole)
        th0 = as_vector("theta0 [I0, I1, d0, d1, fv, fc]", theta0, size=6)
        kap = as_vector("scales [kappa_I, kappa_d, kappa_v, kappa_c]", scales, size=4)
        if np.any(kap <= 0):
            raise ValidationError(f"scales must be > 0, got {kap.tolist()}")
        self.scales = kap
        self._coef_scale = kap[[0, 0, 1, 1, 2, 3]]  # theta_scaled = theta / kappa per coefficient
        th0 = th0 / self._coef_scale
        self.sign_smoothing = positive("sign_smoothing", sign_smoothing)
        if algorithm == "ls":
            self.inner: ModifiedLeastSquares | ModifiedGradient = ModifiedLeastSquares(
                BASE_LINK_ID_ORDERS, window=window, rho0=rho0, rho1=rho1, theta0=th0,
                reset_covariance_at_window=reset_covariance_at_window, t_start=t_start,
            )
        elif algorithm == "gradient":
            self.inner = ModifiedGradient(BASE_LINK_ID_ORDERS, window=window, gamma=gamma, theta0=th0,
                                          t_start=t_start)
        else:
            raise ValidationError(f"algorithm must be 'ls' or 'gradient', got {algorithm!r}")
        self.algorithm: Algorithm = algorithm
        self.lam = lam
        self.a1 = 2.0 * lam
        self.a0 = lam * lam
        self.lag = self.a1 / self.a0 if lag_compensation else 0.0
        self._cache: dict[float, tuple[FloatArray, FloatArray, FloatArray]] = {}
        self._X: FloatArray | None = None  # filter states, columns [q1, tau1, sgn, 1]
        self._prev: tuple[float, float] | None = None  # (t, q1) of the previous sample

    # ------------------------------------------------------------------ config
    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], *, algorithm: Algorithm | None = None) -> BaseLinkIdentifier:
        """From section ``identification`` (keys: algorithm, filter_pole, window, rho0, rho1, gamma,
        theta0, reset_covariance_at_window, lag_compensation, scales) and ``arm.sign_smoothing``.

        ``algorithm`` overrides ``identification.algorithm``.

        Raises
        ------
        ConfigError
            If the section or a key is missing.
        """
        try:
            sec = cfg["identification"]
            vs = float(cfg["arm"]["sign_smoothing"])
            alg = algorithm or str(sec["algorithm"])
            return cls(
                algorithm=alg,  # type: ignore[arg-type]
                filter_pole=float(sec["filter_pole"]),
                window=float(sec["window"]),
                rho0=float(sec["rho0"]),
                rho1=float(sec["rho1"]),
                gamma=sec["gamma"],
                theta0=sec["theta0"],
                reset_covariance_at_window=bool(sec["reset_covariance_at_window"]),
                sign_smoothing=vs,
                lag_compensation=bool(sec["lag_compensation"]),
                scales=sec["scales"],
            )
        except KeyError as exc:
            raise ConfigError(f"megatorque config: missing key {exc.args[0]!r} (sections identification/arm)") from exc

    # -------------------------------------------------------------------- step
    def _discrete(self, h: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        key = round(h, 12)
        hit = self._cache.get(key)
        if hit is None:
            if len(self._cache) > 64:
                self._cache.clear()
            hit = _holds(self.a1, self.a0, h)
            self._cache[key] = hit
        return hit

    def signals(self, t: float, q1: float, qd1: float, tau1: float) -> tuple[float, FloatArray]:
        """Advance the filters to ``t`` and return (z, phi) of the model (5.1) at ``t`` (no checks).

        The filter states are those of (5.15a-b) with Lambda(s) = (s + lambda)^2, one column per input
        (q1, tau1, sgn q1', 1); s^2 H[q1] uses (5.9): s^2/Lambda q1 = q1 - lambda^T x.
        """
        sgn = math.tanh(qd1 / self.sign_smoothing)
        if self._X is None or self._prev is None:
            # at rest at q1 before the first sample: s H[q1] = s^2 H[q1] = 0, no torque, no d'
            self._X = np.zeros((2, 4))
            self._X[1, 0] = q1 / self.a0
        else:
            t_prev, q_prev = self._prev
            h = t - t_prev
            if h > 0:
                Phi, G0, G1 = self._discrete(h)
                u = np.array([q_prev, tau1, sgn, 1.0])
                self._X = Phi @ self._X + np.outer(G0, u)
                self._X[:, 0] += G1 * (q1 - q_prev)  # first-order hold of the position
        self._prev = (t, q1)
        X = self._X
        a0, a1 = self.a0, self.a1
        phi = np.array([
            a0 * (q1 - a1 * X[0, 0] - a0 * X[1, 0]),  # s^2 H[q1] = H[q1'']
            -a0 * X[1, 3],  # -H[1]
            a0 * X[0, 0],  # s H[q1] = H[q1']
            a0 * X[1, 2],  # H[sgn q1']
        ])
        return float(a0 * X[1, 1]), phi

    def step(self, t: float, dt: float, q1: float, qd1: float, tau1: float) -> BaseLinkEstimate:
        """Estimate at ``t`` from the joint state sampled at ``t``; the law is then advanced to ``t + dt``.

        (z, phi) of the filtered model (5.1)/(5.7) go to the modified LS (5.50)-(5.53) or gradient (5.69);
        the estimate is theta^*_hat = Lambda(t + l, t0) theta_hat (5.59) and its rate (5.61).

        Parameters
        ----------
        t
            Sample time (increasing over calls).
        dt
            Step of the estimation law to the next sample (> 0).
        q1, qd1
            Base position (rad) and drive velocity (rad/s) sampled at ``t``.
        tau1
            Base torque applied over the period that ended at ``t`` (N m).

        Returns
        -------
        BaseLinkEstimate
            theta_hat = [I0, I1, d0, d1, f_v, f_c]; theta_star = [I_hat, d_hat, fv_hat, fc_hat] at
            t (+ lag) with d_hat = d'_hat + dI_hat/dt qd1 the d(t) of (5.104); phi_star the rates.

        Raises
        ------
        ValidationError
            Non-finite input, dt <= 0 or time not increasing (before any state change).
        """
        tt = finite_scalar("t", t)
        h = positive("dt", dt)
        q = finite_scalar("q1", q1)
        v = finite_scalar("qd1", qd1)
        u = finite_scalar("tau1", tau1)
        if self._prev is not None and not tt > self._prev[0]:
            raise ValidationError(f"time must increase: t = {tt} after {self._prev[0]}")
        if self.inner.window.index_at(tt) < self.inner.window.index:
            raise ValidationError(f"time must be non-decreasing: t = {tt} is before window {self.inner.window.t0}")
        z, phi = self.signals(tt, q, v, u)
        est = self.inner.step(tt, h, z, phi * self.scales)
        return self._estimate(est, v)

    def _estimate(self, est: TVEstimate, qd1: float) -> BaseLinkEstimate:
        basis = self.inner.basis
        te = est.t + self.lag
        theta = est.theta_hat * self._coef_scale
        star = basis.evaluate(theta, te, est.t0)  # theta^*_hat(t) = Lambda theta_hat (5.59)
        rate = basis.evaluate_rate(theta, te, est.t0)  # (5.61) / (5.81)
        star[1] += rate[0] * qd1  # d = d' + I' q1' (5.102)
        return BaseLinkEstimate(t=est.t, t0=est.t0, theta_hat=theta, theta_star=star, phi_star=rate,
                                reset=est.reset)

    def run(self, t: Any, q1: Any, qd1: Any, tau1: Any) -> BaseLinkIdentifierTrace:
        """:meth:`step` over recorded samples; ``tau1[k]`` is the torque applied over [t_{k-1}, t_k].

        The last step uses the previous sample interval as its dt.
        """
        tv = as_vector("t", t)
        n = tv.size
        qv = as_vector("q1", q1, size=n)
        vv = as_vector("qd1", qd1, size=n)
        uv = as_vector("tau1", tau1, size=n)
        if n < 2 or np.any(np.diff(tv) <= 0):
            raise ValidationError(f"need >= 2 strictly increasing sample times, got {n} samples")
        dts = np.diff(tv)
        out = BaseLinkIdentifierTrace(
            t=tv.copy(), t0=np.zeros(n), theta_hat=np.zeros((n, 6)), theta_star=np.zeros((n, 4)),
            phi_star=np.zeros((n, 4)), z=np.zeros(n), phi=np.zeros((n, 4)), error=np.zeros(n),
        )
        for k in range(n):
            tk = float(tv[k])
            z, phi = self.signals(tk, float(qv[k]), float(vv[k]), float(uv[k]))
            est = self.inner.step(tk, float(dts[min(k, n - 2)]), z, phi * self.scales)
            e = self._estimate(est, float(vv[k]))
            out.t0[k] = e.t0
            out.theta_hat[k] = e.theta_hat
            out.theta_star[k] = e.theta_star
            out.phi_star[k] = e.phi_star
            out.z[k] = z
            out.phi[k] = phi
            out.error[k] = est.error
        return out
