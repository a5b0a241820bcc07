"""Runtime adaptive controller and observer of Theorem 4.1 (Chapter 4).

:class:`AdaptiveObserverController` implements, on the reduced modified form
(4.14) held by an :class:`~lipschitz_ctl.design.adaptive.AdaptiveDesign`,

* the control (4.36)  ``u = -cᵀx - d(x) - fᵀ(x)Θ̂ - ẐᵀG(x)Θ̂``,
* the update (4.37)   ``Θ̂' = 2Γ(G(x)Ẑ + f(x)) hᵀPx`` (estimated entries only), or with
  the σ-modification (4.46) ``Θ̂' = -σΓΘ̂ + 2Γ(G(x)Ẑ + f(x)) hᵀPx``,
* the observer (4.38) ``Ẑ' = a(x) + B(x)Ẑ + P_Z⁻¹G(x)sgn(Θ) hᵀPx``,

and, given a :class:`~lipschitz_ctl.design.adaptive.Reference`, the tracking
form of Example 4.3 ((4.54)/(4.55)): the linear terms act on the error
``x = ζ - x_d(t)``, the known functions are evaluated at the measured ζ and the
matched reference term w(t) is added to d.

``step(t, dt, x)`` is a sampled-data controller: it returns u computed from
the current estimates and integrates the estimator ODEs over ``[t, t + dt]``
with RK4, holding the measurement (zero-order hold). :meth:`control_law` and
:meth:`estimator_rhs` are the pure right-hand sides, for a continuous-time
closed-loop simulation (:func:`simulate_continuous`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..design.adaptive import AdaptiveDesign, ModifiedTerms, Reference, reference_feedforward
from ..errors import NumericalError, ValidationError
from ..integrators import rk4_step
from ..validation import as_vector, positive

FloatArray = NDArray[np.float64]

#: ``plant(t, x, z, u) -> (ẋ, ż)`` in the original coordinates of (4.13).
PlantRhs = Callable[[float, FloatArray, FloatArray, float], tuple[FloatArray, FloatArray]]


class AdaptiveObserverController:
    """Adaptive controller (4.36), update (4.37)/(4.46) and observer (4.38).

    Parameters
    ----------
    design
        Result of :func:`~lipschitz_ctl.design.adaptive.design_adaptive`.
    theta_hat0
        Θ̂(0): length q (the thesis's layout; entries of the known 1s must be 1)
        or length q_θ (the estimated entries only). Default 0.
    z_hat0
        Ẑ(0) on the observed components (length q_z). Default 0.
    reference
        Desired trajectory for the tracking form (Example 4.3); ``None`` for regulation.

    Raises
    ------
    ValidationError
        Wrong sizes, non-finite values, a known Θ entry not equal to 1.
    """

    def __init__(
        self,
        design: AdaptiveDesign,
        *,
        theta_hat0: Any | None = None,
        z_hat0: Any | None = None,
        reference: Reference | None = None,
    ) -> None:
        form = design.form
        self.design = design
        self.form = form
        self.reference = reference
        self._est = form.estimated
        self._known = form.known
        self._obs = form.observed
        q, qe, qz = form.q, int(self._est.size), form.q_z
        th0 = self._theta_init(theta_hat0, q, qe)
        zh0 = np.zeros(qz) if z_hat0 is None else as_vector("z_hat0", z_hat0, size=qz)
        sysm = form.system
        self._M = sysm.M
        self._h = sysm.h
        self._c = design.feedback.c
        self._P = design.feedback.P
        self._hP = sysm.h @ design.feedback.P
        self._Gamma = design.Gamma
        self._sigma = design.sigma
        self._PZinv = np.linalg.inv(design.P_Z) if qz else np.zeros((0, 0))
        self._sign_obs = form.sign_vector()[self._obs]
        self._theta_hat = th0
        self._z_hat = zh0
        self._t: float | None = None
        # Selector of the estimated Θ entries whose Z entry is observed (for the linear form in step()).
        self._sel = (self._est[:, None] == self._obs[None, :]).astype(float)

    # ------------------------------------------------------------------ state
    def _theta_init(self, value: Any | None, q: int, qe: int) -> FloatArray:
        if value is None:
            return np.zeros(qe)
        v = as_vector("theta_hat0", value)
        if v.shape[0] == qe:
            return v.copy()
        if v.shape[0] == q:
            bad = [int(i) + 1 for i in self._known if v[i] != 1.0]
            if bad:
                raise ValidationError(f"theta_hat0 entries {bad} are known 1s of Θ (4.15b) and must equal 1")
            return v[self._est].copy()
        raise ValidationError(f"theta_hat0 must have q={q} or q_theta={qe} entries, got {v.shape[0]}")

    @property
    def theta_hat(self) -> FloatArray:
        """Θ̂ in the layout of (4.15b) (length q, the known entries equal to 1)."""
        return self.full_theta(self._theta_hat)

    @property
    def theta_hat_estimated(self) -> FloatArray:
        """The estimated entries of Θ̂ (length q_θ)."""
        return self._theta_hat.copy()

    @property
    def z_hat(self) -> FloatArray:
        """Ẑ on the observed components (length q_z)."""
        return self._z_hat.copy()

    @property
    def time(self) -> float | None:
        """Time of the last :meth:`step` (``None`` before the first)."""
        return self._t

    def full_theta(self, theta_est: FloatArray) -> FloatArray:
        """Θ (length q) from its estimated entries and the known 1s."""
        out = np.ones(self.form.q)
        out[self._est] = theta_est
        return out

    def pack(self, theta_est: FloatArray, z_hat: FloatArray) -> FloatArray:
        """Estimator state as one vector [Θ̂ (estimated entries), Ẑ]."""
        return np.concatenate([theta_est, z_hat])

    def unpack(self, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Inverse of :meth:`pack`."""
        qe = int(self._est.size)
        return v[:qe], v[qe:]

    def estimator_state(self) -> FloatArray:
        """The current [Θ̂, Ẑ] as packed by :meth:`pack`."""
        return self.pack(self._theta_hat, self._z_hat)

    # ------------------------------------------------------------------ law
    def error_and_terms(self, t: float, x: FloatArray) -> tuple[FloatArray, ModifiedTerms, float]:
        """The regulated state, the modified-form terms and the matched reference term.

        Regulation: ``(x, terms(x), 0)``. Tracking (4.54)/(4.55):
        ``(ζ - x_d(t), terms(ζ), w(t))`` with ``h·w = M x_d - ẋ_d``.
        """
        terms = self.form.evaluate(x)
        if self.reference is None:
            return x, terms, 0.0
        xd = self.reference.state(t)
        w = reference_feedforward(self._M, self._h, xd, self.reference.rate(t))
        return x - xd, terms, w

    def control_law(self, t: float, x: FloatArray, theta_est: FloatArray, z_hat: FloatArray) -> float:
        """The control input (4.36) ``u = -cᵀx - d - fᵀΘ̂ - ẐᵀGΘ̂`` (tracking: x → error, d → d + w)."""
        return self.evaluate_law(t, x, theta_est, z_hat)[0]

    def estimator_rhs(
        self, t: float, x: FloatArray, theta_est: FloatArray, z_hat: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Right-hand sides of the update (4.37) (with σ: (4.46)) and of the observer (4.38)."""
        _, dth, dz = self.evaluate_law(t, x, theta_est, z_hat)
        return dth, dz

    def evaluate_law(
        self, t: float, x: FloatArray, theta_est: FloatArray, z_hat: FloatArray
    ) -> tuple[float, FloatArray, FloatArray]:
        """u of (4.36), Θ̂' of (4.37)/(4.46) and Ẑ' of (4.38) from one evaluation of the terms.

        ``u = -cᵀx - d - fᵀΘ̂ - ẐᵀGΘ̂``; ``Θ̂' = -σΓΘ̂ + 2Γ(GẐ + f)hᵀPx`` (σ = 0: (4.37));
        ``Ẑ' = a + BẐ + P_Z⁻¹G sgn(Θ) hᵀPx``. Tracking: x is the error ζ - x_d and
        d includes the matched reference term w.
        """
        e, T, w = self.error_and_terms(t, x)
        return self._law(e, T, w, theta_est, z_hat)

    def _law(
        self, e: FloatArray, T: ModifiedTerms, w: float, theta_est: FloatArray, z_hat: FloatArray
    ) -> tuple[float, FloatArray, FloatArray]:
        th = self.full_theta(theta_est)
        g_obs = T.g[self._obs]
        gz = np.zeros(self.form.q)
        gz[self._obs] = g_obs * z_hat
        u = float(-self._c @ e - T.d - w - T.f @ th - gz @ th)
        s = float(self._hP @ e)
        dth = 2.0 * s * (self._Gamma @ (gz + T.f)[self._est])
        if self._sigma:
            dth = dth - self._sigma * (self._Gamma @ theta_est)
        dz = T.a + T.B @ z_hat + (self._PZinv @ (g_obs * self._sign_obs)) * s
        return u, dth, dz

    def _held_estimator(self, e: FloatArray, T: ModifiedTerms) -> tuple[FloatArray, FloatArray]:
        """(4.37)/(4.46) and (4.38) with the sample held: ``[Θ̂; Ẑ]' = A [Θ̂; Ẑ] + b``.

        With x, d, f, G, a, B fixed the estimator ODE is linear:
        ``Θ̂' = -σΓΘ̂ + 2sΓ(D Ẑ + f)``, ``Ẑ' = BẐ + a + P_Z⁻¹G sgn(Θ) s`` with
        ``s = hᵀPx`` and D the G entries of the estimated, observed components.
        """
        qe, qz = int(self._est.size), self.form.q_z
        s = float(self._hP @ e)
        g_obs = T.g[self._obs]
        A = np.zeros((qe + qz, qe + qz))
        A[:qe, :qe] = -self._sigma * self._Gamma
        A[:qe, qe:] = 2.0 * s * (self._Gamma @ (self._sel * g_obs[None, :]))
        A[qe:, qe:] = T.B
        b = np.concatenate([2.0 * s * (self._Gamma @ T.f[self._est]),
                            T.a + (self._PZinv @ (g_obs * self._sign_obs)) * s])
        return A, b

    def step(self, t: float, dt: float, x: Any) -> float:
        """Return u for ``[t, t + dt)`` and advance Θ̂, Ẑ to ``t + dt`` (RK4, sample held).

        The sample (the error x = ζ - x_d(t) in tracking, and the terms
        d, f, G, a, B at the measured state) is taken at t and held over the
        step, as a digital controller does.

        Raises
        ------
        ValidationError
            ``dt <= 0``, x of the wrong size or non-finite, or t earlier than the last step.
        NumericalError
            If the estimator state becomes non-finite (the state is then left unchanged).
        """
        dt = positive("dt", dt)
        xv = as_vector("x", x, size=self.form.system.n)
        if self._t is not None and t < self._t:
            raise ValidationError(f"time went backwards: t = {t} < last step time {self._t}")
        e, T, w = self.error_and_terms(t, xv)
        u = self._law(e, T, w, self._theta_hat, self._z_hat)[0]
        A, b = self._held_estimator(e, T)

        def rhs(tau: float, v: FloatArray) -> FloatArray:
            return A @ v + b

        v = rk4_step(rhs, t, self.estimator_state(), dt)
        if not np.all(np.isfinite(v)):
            raise NumericalError(f"estimator diverged to non-finite values at t = {t} (dt = {dt} too large?)")
        self._theta_hat, self._z_hat = self.unpack(v)
        self._t = float(t)
        return u

    # ------------------------------------------------------------ Lyapunov
    def lyapunov(
        self, t: float, x: FloatArray, theta: Any, z: Any, *, theta_est: FloatArray | None = None,
        z_hat: FloatArray | None = None,
    ) -> float:
        """V of (4.42): ``xᵀPx + ½Θ̃ᵀΓ⁻¹Θ̃ + Z̃ᵀΛ_|Θ|P_Z Z̃`` (true θ, z: simulation only).

        ``theta`` ∈ Rᵖ and ``z`` ∈ Rᵐ are the true values in the original
        coordinates; the estimates default to the controller's current ones.
        """
        e, _, _ = self.error_and_terms(t, np.asarray(x, dtype=float))
        th_est = self._theta_hat if theta_est is None else theta_est
        zh = self._z_hat if z_hat is None else z_hat
        Theta = self.form.theta_vector(theta)
        dth = th_est - Theta[self._est]
        dz = zh - self.form.lift_z(z)
        lam = np.abs(Theta[self._obs])
        Vx = float(e @ self._P @ e)
        Vth = 0.5 * float(dth @ np.linalg.solve(self._Gamma, dth)) if dth.size else 0.0
        Vz = float(dz @ (lam[:, None] * self.design.P_Z) @ dz) if dz.size else 0.0
        return Vx + Vth + Vz

    def lyapunov_rate(
        self, t: float, x: FloatArray, theta: Any, z: Any, *, theta_est: FloatArray | None = None,
        z_hat: FloatArray | None = None,
    ) -> float:
        """V̇ along the closed loop, (4.45) with the σ term of (4.47).

        ``V̇ = -xᵀQx + Z̃ᵀ(BᵀΛ_|Θ|P_Z + Λ_|Θ|P_Z B)Z̃ - σΘ̃ᵀΘ̂`` (note: the σ
        term is ``-σΘ̃ᵀΘ̂``, not the printed ``-2σΘ̃ᵀΘ̂``, because V carries
        ``½Θ̃ᵀΓ⁻¹Θ̃``). Valid when the plant is exactly (4.14).
        """
        e, T, _ = self.error_and_terms(t, np.asarray(x, dtype=float))
        th_est = self._theta_hat if theta_est is None else theta_est
        zh = self._z_hat if z_hat is None else z_hat
        Theta = self.form.theta_vector(theta)
        dz = zh - self.form.lift_z(z)
        LP = np.abs(Theta[self._obs])[:, None] * self.design.P_Z
        rate = -float(e @ self.design.feedback.Q @ e)
        if dz.size:
            rate += float(dz @ (T.B.T @ LP + LP @ T.B) @ dz)
        if self._sigma:
            rate -= self._sigma * float((th_est - Theta[self._est]) @ th_est)
        return rate


@dataclass
class ClosedLoopTrace:
    """Samples of a closed-loop run (rows are times)."""

    t: FloatArray
    x: FloatArray
    z: FloatArray
    u: FloatArray
    theta_hat: FloatArray
    z_hat: FloatArray


def simulate_continuous(
    controller: AdaptiveObserverController,
    plant: PlantRhs,
    x0: Any,
    z0: Any,
    *,
    t_final: float,
    dt: float,
    record_every: int = 1,
) -> ClosedLoopTrace:
    """Integrate plant + law (4.36)-(4.38) as one continuous-time ODE with RK4.

    The controller's own state is not used or changed beyond its initial
    value: its pure right-hand sides are integrated jointly with the plant.

    Raises
    ------
    ValidationError
        Bad sizes or step.
    NumericalError
        A non-finite state during the run.
    """
    n = controller.form.system.n
    m = controller.form.system.m
    x = as_vector("x0", x0, size=n)
    z = as_vector("z0", z0, size=m)
    dt = positive("dt", dt)
    t_final = positive("t_final", t_final)
    steps = round(t_final / dt)
    if record_every < 1:
        raise ValidationError(f"record_every must be >= 1, got {record_every}")

    def rhs(t: float, X: FloatArray) -> FloatArray:
        xs, zs, est = X[:n], X[n : n + m], X[n + m :]
        th, zh = controller.unpack(est)
        u, dth, dzh = controller.evaluate_law(t, xs, th, zh)
        dx, dzz = plant(t, xs, zs, u)
        return np.concatenate([dx, dzz, dth, dzh])

    X = np.concatenate([x, z, controller.estimator_state()])
    rows: list[FloatArray] = []
    times: list[float] = []
    us: list[float] = []
    for k in range(steps + 1):
        t = k * dt
        if k % record_every == 0 or k == steps:
            th, zh = controller.unpack(X[n + m :])
            rows.append(X.copy())
            times.append(t)
            us.append(controller.control_law(t, X[:n], th, zh))
        if k == steps:
            break
        X = rk4_step(rhs, t, X, dt)
        if not np.all(np.isfinite(X)):
            raise NumericalError(f"closed loop diverged at t = {t:.4g} (step dt = {dt} too large or gains too high?)")
    A = np.array(rows)
    qe = int(controller.form.estimated.size)
    return ClosedLoopTrace(
        t=np.array(times),
        x=A[:, :n],
        z=A[:, n : n + m],
        u=np.array(us),
        theta_hat=A[:, n + m : n + m + qe],
        z_hat=A[:, n + m + qe :],
    )


def simulate_sampled(
    controller: AdaptiveObserverController,
    plant: PlantRhs,
    x0: Any,
    z0: Any,
    *,
    t_final: float,
    dt: float,
    plant_substeps: int = 1,
    noise_std: Any | None = None,
    rng: np.random.Generator | None = None,
    record_every: int = 1,
) -> ClosedLoopTrace:
    """Sampled-data closed loop: at t_k the controller's :meth:`~AdaptiveObserverController.step`
    reads x(t_k) (plus optional white measurement noise), u_k is held over
    ``[t_k, t_k + dt)`` and the plant is integrated with ``plant_substeps`` RK4 steps.

    The recorded ``theta_hat``/``z_hat`` rows are the estimates at the recorded
    times; the controller's state is advanced (use a fresh controller per run).

    Raises
    ------
    ValidationError
        Bad sizes, ``plant_substeps < 1``, noise without an ``rng``.
    NumericalError
        If the loop diverges (non-finite state).
    """
    n = controller.form.system.n
    m = controller.form.system.m
    x = as_vector("x0", x0, size=n)
    z = as_vector("z0", z0, size=m)
    dt = positive("dt", dt)
    t_final = positive("t_final", t_final)
    if plant_substeps < 1 or record_every < 1:
        raise ValidationError(f"plant_substeps and record_every must be >= 1, got {plant_substeps}, {record_every}")
    std = None if noise_std is None else as_vector("noise_std", noise_std, size=n)
    if std is not None and rng is None:
        raise ValidationError("measurement noise needs a seeded rng (np.random.default_rng(seed))")
    steps = round(t_final / dt)
    h_sub = dt / plant_substeps
    times: list[float] = []
    xs: list[FloatArray] = []
    zs: list[FloatArray] = []
    us: list[float] = []
    ths: list[FloatArray] = []
    zhs: list[FloatArray] = []
    X = np.concatenate([x, z])
    for k in range(steps):
        t = k * dt
        meas = X[:n] if std is None else X[:n] + std * rng.standard_normal(n)  # type: ignore[union-attr]
        if k % record_every == 0:
            times.append(t)
            xs.append(X[:n].copy())
            zs.append(X[n:].copy())
            ths.append(controller.theta_hat_estimated)
            zhs.append(controller.z_hat)
        u = controller.step(t, dt, meas)
        if k % record_every == 0:
            us.append(u)

        def rhs(tau: float, Y: FloatArray, u: float = u) -> FloatArray:
            dx, dz = plant(tau, Y[:n], Y[n:], u)
            return np.concatenate([dx, dz])

        for i in range(plant_substeps):
            X = rk4_step(rhs, t + i * h_sub, X, h_sub)
        if not np.all(np.isfinite(X)):
            raise NumericalError(f"closed loop diverged at t = {t:.4g} (step dt = {dt} too large or gains too high?)")
    return ClosedLoopTrace(
        t=np.array(times),
        x=np.array(xs),
        z=np.array(zs),
        u=np.array(us),
        theta_hat=np.array(ths),
        z_hat=np.array(zhs),
    )
