"""Estimation of time-varying parameters by local polynomials (Sec. 5.1.4) and its signal filters.

Model (5.45a): z(t) = theta^*(t)^T phi(t) = theta(t0)^T Psi(t, t0), Psi = Lambda^T(t, t0) phi,
with theta(t0) the polynomial coefficients on the window [t0, t0 + T).

* :class:`ModifiedLeastSquares` - (5.50)-(5.53): normalized error
  eps = (z - theta_hat^T Psi) / m^2, m^2 = 1 + Psi^T Psi; theta_hat_dot = P eps Psi,
  P_dot = -P Psi Psi^T P / m^2 with P = rho0 I at each window start (5.51b) and
  whenever lambda_min(P) <= rho1 (5.52); theta_hat <- B theta_hat at each window start (5.53).
* :class:`ModifiedGradient` - (5.69): theta_hat_dot = Gamma eps Psi with the same reset (5.69b).
* :class:`FirstOrderFilter` - the filters of Example 5.1, x_dot = -a x + b u.
* :class:`RegressorGenerator` - the state-space regressor generator (5.15) for n-th order models.

All runtime classes have an explicit-time ``step`` usable on-line and on recorded data alike.

Discretization (a digital implementation of the continuous laws at the caller's
dt): the estimate returned by ``step(t, dt, z, phi)`` is the one at ``t``
(after the window reset if ``t`` starts a window); the laws are then advanced
to ``t + dt`` with the data at ``t`` held. The parameter update is explicit
Euler. The covariance update uses the form

    P <- P - dt P Psi Psi^T P / (m^2 + dt Psi^T P Psi),

the exact inverse of P^{-1} <- P^{-1} + dt Psi Psi^T / m^2 (Sherman-Morrison):
equal to Euler on (5.51b) to first order in dt, but it keeps P symmetric positive
definite for every step size. The filters are discretized exactly for a
zero-order-held input (matrix exponential, :func:`scipy.signal.cont2discrete`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.signal import cont2discrete

from ..errors import AssumptionError, ValidationError
from ..validation import as_square, as_vector, finite_scalar, positive
from .local_polynomial import LocalPolynomialBasis, ResettingWindow

FloatArray = NDArray[np.float64]

__all__ = [
    "FirstOrderFilter",
    "ModifiedGradient",
    "ModifiedLeastSquares",
    "RegressorGenerator",
    "TVEstimate",
]


@dataclass(frozen=True)
class TVEstimate:
    """The estimate at time ``t``.

    Attributes
    ----------
    t, t0
        Time and start of its window.
    theta_hat
        Coefficient estimate theta_hat (all parameters' polynomials, stacked).
    theta_star
        theta^*_hat(t) = Lambda(t, t0) theta_hat (5.59).
    error
        Normalized estimation error eps(t, t) of (5.50).
    reset
        Whether the window was reset at this step.
    reset_jump
        ``max |theta^*_hat(t_r) - Lambda(t_r, t_prev) theta_hat(t_r^-)|`` at a reset (0 otherwise):
        the discontinuity (5.54)-(5.55) shows is zero.
    """

    t: float
    t0: float
    theta_hat: FloatArray
    theta_star: FloatArray
    error: float
    reset: bool
    reset_jump: float


class _WindowedEstimator(ABC):
    """Shared window bookkeeping and validation of (5.53)/(5.69b)."""

    def __init__(self, orders: Sequence[int] | int, window: float, theta0: Any | None, t_start: float) -> None:
        self.basis = LocalPolynomialBasis(orders)
        self.window = ResettingWindow(window, t_start)
        n = self.basis.n_coeffs
        self._theta0 = np.zeros(n) if theta0 is None else as_vector("theta0 (coefficients)", theta0, size=n)
        self.theta = self._theta0.copy()
        self.window_resets = 0

    @property
    def m(self) -> int:
        """Number of time-varying parameters."""
        return self.basis.m

    def _check(self, t: float, dt: float, z: Any, phi: Any) -> tuple[float, float, float, FloatArray]:
        tt = finite_scalar("t", t)
        h = positive("dt", dt)
        zz = finite_scalar("measurement z", z)
        ph = as_vector("regressor phi", phi, size=self.m)
        if self.window.index_at(tt) < self.window.index:
            raise ValidationError(f"time must be non-decreasing: t = {tt} is before window start {self.window.t0}")
        return tt, h, zz, ph

    @abstractmethod
    def _on_window_reset(self) -> None:
        """What else the algorithm resets at a window start (the covariance, for least squares)."""

    def step(self, t: float, dt: float, z: float, phi: Any) -> TVEstimate:
        """Return the estimate at ``t`` and advance the law to ``t + dt`` with z(t), phi(t) held.

        Parameters
        ----------
        t
            Time (non-decreasing over calls).
        dt
            Step to the next call (> 0).
        z
            Measured output z(t).
        phi
            Signal vector phi(t) of (5.1) (m entries).

        Raises
        ------
        ValidationError
            For non-finite z or phi, a wrong phi length, dt <= 0 or time running
            backwards; raised before any state changes.
        """
        tt, h, zz, ph = self._check(t, dt, z, phi)
        return self._step(tt, h, zz, ph)

    def _step(self, tt: float, h: float, zz: float, ph: FloatArray) -> TVEstimate:
        """:meth:`step` without the input checks (the caller validated them)."""
        jump = 0.0
        reset = self.window.advance(tt)
        if reset is not None:
            t_prev, t_new = reset
            before = self.basis.evaluate(self.theta, t_new, t_prev)  # theta^*_hat(t_r^-), (5.54)
            self.theta = self.basis.B(t_new, t_prev) @ self.theta  # (5.53) / (5.69b)
            after = self.basis.evaluate(self.theta, t_new, t_new)  # theta^*_hat(t_r), (5.55)
            jump = float(np.max(np.abs(after - before)))
            self.window_resets += 1
            self._on_window_reset()
        t0 = self.window.t0
        psi = self.basis.regressor(tt, t0, ph)  # Psi = Lambda^T phi (5.45a)
        m2 = 1.0 + float(psi @ psi)
        eps = (zz - float(self.theta @ psi)) / m2  # normalized error (5.50)
        est = TVEstimate(
            t=tt,
            t0=t0,
            theta_hat=self.theta.copy(),
            theta_star=self.basis.evaluate(self.theta, tt, t0),
            error=eps,
            reset=reset is not None,
            reset_jump=jump,
        )
        self._update(psi, eps, m2, h)
        return est

    @abstractmethod
    def _update(self, psi: FloatArray, eps: float, m2: float, dt: float) -> None:
        """Advance the adaptation law by ``dt`` with Psi, eps and m^2 at the current time."""

    def run(self, t: Any, z: Any, phi: Any) -> dict[str, FloatArray]:
        """Run :meth:`step` over recorded samples (t_k, z_k, phi_k); the last step uses the previous dt.

        Returns
        -------
        dict
            ``theta_star`` (N, m), ``theta_hat`` (N, n_coeffs), ``error`` (N,),
            ``reset_jump`` (N,), ``reset`` (N,) bool.
        """
        tv = as_vector("t", t)
        zv = as_vector("z", z, size=tv.size)
        ph = np.asarray(phi, dtype=float)
        if ph.shape != (tv.size, self.m):
            raise ValidationError(f"phi must have shape ({tv.size}, {self.m}), got {ph.shape}")
        if tv.size < 2:
            raise ValidationError(f"need at least 2 samples, got {tv.size}")
        if not np.all(np.isfinite(ph)):
            raise ValidationError("phi holds non-finite entries (NaN or Inf)")
        dts = np.diff(tv)
        if np.any(dts <= 0):
            raise ValidationError("sample times must increase strictly")
        if self.window.index_at(float(tv[0])) < self.window.index:
            raise ValidationError(
                f"time must be non-decreasing: t[0] = {tv[0]} is before window start {self.window.t0}"
            )
        n = tv.size
        out_star = np.zeros((n, self.m))
        out_hat = np.zeros((n, self.basis.n_coeffs))
        err = np.zeros(n)
        jump = np.zeros(n)
        rst = np.zeros(n, dtype=bool)
        for k in range(n):
            h = float(dts[k] if k < n - 1 else dts[-1])
            e = self._step(float(tv[k]), h, float(zv[k]), ph[k])
            out_star[k] = e.theta_star
            out_hat[k] = e.theta_hat
            err[k] = e.error
            jump[k] = e.reset_jump
            rst[k] = e.reset
        return {"theta_star": out_star, "theta_hat": out_hat, "error": err, "reset_jump": jump, "reset": rst}


class ModifiedLeastSquares(_WindowedEstimator):
    """Modified least squares with covariance resetting, (5.50)-(5.53).

    Parameters
    ----------
    orders
        Polynomial order of each parameter (Example 5.1: (6, 1)).
    window
        Window length T (> 0), s.
    rho0, rho1
        Covariance reset level and threshold, rho0 > rho1 > 0 (5.49b), (5.52).
    theta0
        Initial coefficients (default zeros).
    reset_covariance_at_window
        Set P = rho0 I at every window start, the reading of (5.51b)'s
        ``P(t0) = rho0 I`` with t0 the window start (default ``True``); with
        ``False`` P is reset only by (5.52).
    t_start
        Start of the first window.

    Raises
    ------
    AssumptionError
        ``"(5.49b)"`` if not rho0 > rho1 > 0.
    """

    def __init__(
        self,
        orders: Sequence[int] | int,
        *,
        window: float,
        rho0: float,
        rho1: float,
        theta0: Any | None = None,
        reset_covariance_at_window: bool = True,
        t_start: float = 0.0,
    ) -> None:
        r0 = finite_scalar("rho0", rho0)
        r1 = finite_scalar("rho1", rho1)
        if not r0 > r1 > 0:
            raise AssumptionError("(5.49b)", f"need rho0 > rho1 > 0, got rho0 = {r0}, rho1 = {r1}", rho0=r0, rho1=r1)
        super().__init__(orders, window, theta0, t_start)
        self.rho0 = r0
        self.rho1 = r1
        self.reset_covariance_at_window = bool(reset_covariance_at_window)
        self.covariance_resets = 0
        self._reset_P()

    def _reset_P(self) -> None:
        n = self.basis.n_coeffs
        self.P = self.rho0 * np.eye(n)
        self._trace_inv = n / self.rho0  # trace(P^{-1}), grows by dt Psi^T Psi / m^2 per step

    def _on_window_reset(self) -> None:
        if self.reset_covariance_at_window:
            self._reset_P()

    def _update(self, psi: FloatArray, eps: float, m2: float, dt: float) -> None:
        P = self.P
        Ppsi = P @ psi
        self.theta = self.theta + dt * eps * Ppsi  # (5.51a)
        P = P - (dt / (m2 + dt * float(psi @ Ppsi))) * np.outer(Ppsi, Ppsi)  # (5.51b), see module notes
        self.P = 0.5 * (P + P.T)
        # (5.52). P^{-1} grows by the rank-one dt Psi Psi^T / m^2, so trace(P^{-1}) is known exactly and
        # lambda_min(P) >= 1 / trace(P^{-1}); the eigenvalues are computed only when that bound allows a reset.
        self._trace_inv += dt * float(psi @ psi) / m2
        if 1.0 / self._trace_inv <= self.rho1 and float(np.linalg.eigvalsh(self.P)[0]) <= self.rho1:
            self._reset_P()
            self.covariance_resets += 1


class ModifiedGradient(_WindowedEstimator):
    """Modified gradient algorithm (5.69): theta_hat_dot = Gamma eps Psi, reset (5.69b) per window.

    Parameters
    ----------
    orders
        Polynomial order of each parameter.
    window
        Window length T (> 0), s.
    gamma
        Gain Gamma: a scalar (Gamma = gamma I), a vector (diagonal) or a
        symmetric positive definite matrix.
    theta0
        Initial coefficients (default zeros).
    t_start
        Start of the first window.

    Raises
    ------
    ValidationError
        If Gamma is not symmetric positive definite.
    """

    def __init__(
        self,
        orders: Sequence[int] | int,
        *,
        window: float,
        gamma: Any,
        theta0: Any | None = None,
        t_start: float = 0.0,
    ) -> None:
        super().__init__(orders, window, theta0, t_start)
        n = self.basis.n_coeffs
        g = np.asarray(gamma, dtype=float)
        if g.ndim == 0:
            G = positive("Gamma", float(g)) * np.eye(n)
        elif g.ndim == 1:
            G = np.diag(as_vector("Gamma (diagonal)", g, size=n))
        else:
            G = as_square("Gamma", g, n=n)
            if not np.allclose(G, G.T, rtol=1e-10, atol=1e-12 * max(1.0, float(np.abs(G).max()))):
                raise ValidationError("Gamma must be symmetric")
        lam_min = float(np.linalg.eigvalsh(0.5 * (G + G.T))[0])
        if lam_min <= 0:
            raise ValidationError(f"Gamma must be positive definite: lambda_min(Gamma) = {lam_min:.3g}")
        self.Gamma = 0.5 * (G + G.T)

    def _on_window_reset(self) -> None:
        """The gradient law has no state besides theta_hat: nothing else to reset."""

    def _update(self, psi: FloatArray, eps: float, m2: float, dt: float) -> None:
        self.theta = self.theta + dt * eps * (self.Gamma @ psi)  # (5.69a)


class FirstOrderFilter:
    """x_dot = -a x + b u (Example 5.1: a = b = 300), exact for a zero-order-held input.

    Parameters
    ----------
    a
        Pole magnitude (> 0), 1/s.
    b
        Input gain (default = a: unit DC gain).
    x0
        Initial state.
    """

    def __init__(self, a: float, b: float | None = None, x0: float = 0.0) -> None:
        self.a = positive("filter pole a", a)
        self.b = self.a if b is None else finite_scalar("filter gain b", b)
        self.x = finite_scalar("x0", x0)
        self._dt = -1.0
        self._ad = 0.0
        self._bd = 0.0

    def step(self, dt: float, u: float) -> float:
        """Advance by ``dt`` with ``u`` held; return the new state."""
        h = positive("dt", dt)
        uu = finite_scalar("filter input u", u)
        if h != self._dt:
            self._ad = float(np.exp(-self.a * h))
            self._bd = self.b / self.a * (1.0 - self._ad)
            self._dt = h
        self.x = self._ad * self.x + self._bd * uu
        return self.x

    def filter(self, dt: float, u: Any) -> FloatArray:
        """Filter a whole held-input sequence; element k is the state *before* input k is applied.

        So ``out[k]`` is x(t_k) driven by u_0 .. u_{k-1} (causal, as the on-line
        regressor at t_k), and the filter state afterwards is x(t_N).
        """
        uv = as_vector("u", u)
        h = positive("dt", dt)
        ad = float(np.exp(-self.a * h))
        bd = self.b / self.a * (1.0 - ad)
        from scipy.signal import lfilter

        # x_{k+1} = ad x_k + bd u_k  ->  y_k = x_k, with initial state x0
        y, zf = lfilter([0.0, bd], [1.0, -ad], uv, zi=[self.x])
        self.x = float(zf[0])
        self._dt = -1.0
        return np.asarray(y, dtype=float)


class RegressorGenerator:
    """The state-space regressor generator (5.15) of an n-th order model (5.3).

    phi1_dot = Lambda_c phi1 + l u, phi2_dot = Lambda_c phi2 - l y (5.15a-b) with the
    companion matrix Lambda_c of the Hurwitz filter polynomial
    Lambda(s) = s^n + lambda_{n-1} s^{n-1} + ... + lambda_0 (5.13), so that
    phi = [alpha_{n-1}(s)/Lambda(s) u; -alpha_{n-1}(s)/Lambda(s) y] (5.14), and
    z = s^n/Lambda(s) y = y + lambda^T phi2 (5.9), giving ``z = theta^{*T} phi`` (5.15d)
    and ``y = theta_lambda^{*T} phi`` (5.15c).

    Parameters
    ----------
    lam
        [lambda_{n-1}, ..., lambda_0] (Lambda(s) must be Hurwitz).

    Raises
    ------
    AssumptionError
        ``"(5.8)"`` if Lambda(s) is not Hurwitz.
    """

    def __init__(self, lam: Sequence[float]) -> None:
        lv = as_vector("lambda", lam)
        n = lv.size
        Lc = np.zeros((n, n))
        Lc[0, :] = -lv
        if n > 1:
            Lc[1:, :-1] = np.eye(n - 1)
        roots = np.roots(np.concatenate([[1.0], lv]))
        if np.max(roots.real) >= 0:
            raise AssumptionError(
                "(5.8)", f"Lambda(s) must be Hurwitz; its roots {np.round(roots, 6).tolist()} are not all in Re < 0"
            )
        self.n = n
        self.lam = lv
        self.Lambda_c = Lc
        self.l = np.eye(n)[:, 0]
        self.phi1 = np.zeros(n)
        self.phi2 = np.zeros(n)
        self._dt = -1.0
        self._Ad = np.eye(n)
        self._Bd = np.zeros(n)

    @property
    def phi(self) -> FloatArray:
        """phi = [phi1; phi2] (2n entries)."""
        return np.concatenate([self.phi1, self.phi2])

    def z(self, y: float) -> float:
        """z = s^n / Lambda(s) y = y + lambda^T phi2 (5.9), with the current phi2."""
        return float(y) + float(self.lam @ self.phi2)

    def step(self, dt: float, u: float, y: float) -> FloatArray:
        """Advance (5.15a-b) by ``dt`` with u, y held (exact ZOH); return the new phi."""
        h = positive("dt", dt)
        uu = finite_scalar("input u", u)
        yy = finite_scalar("output y", y)
        if h != self._dt:
            Ad, Bd, *_ = cont2discrete((self.Lambda_c, self.l[:, None], np.eye(self.n), np.zeros((self.n, 1))), h,
                                       method="zoh")
            self._Ad, self._Bd = np.asarray(Ad), np.asarray(Bd).reshape(-1)
            self._dt = h
        self.phi1 = self._Ad @ self.phi1 + self._Bd * uu
        self.phi2 = self._Ad @ self.phi2 - self._Bd * yy
        return self.phi
