"""Joint-velocity observer of the Megatorque arm: model-based predictor + resolver corrector.

The drive reports the velocity as the difference of two successive
quantized positions over the period, ``(Q(q_k) − Q(q_{k−1}))/dt``: its
resolution is Δ/dt = 2π/156400/0.002 ≈ 0.020 rad/s, it is the mean speed
over the *last* period (half a period late) and it is pure quantization
noise at rest. This observer does better by using what the drive ignores,
the dynamics and the applied torque:

* **predict** — integrate the arm model (5.100) with friction (5.105) from
  x̂_{k−1} over [t_{k−1}, t_k] with the torque applied over that interval
  (one RK4 step; the effort field of the joint state sample k);
* **correct** — with the position innovation e = Q(q_k) − q̂⁻, per joint
  ``q̂ = q̂⁻ + α e`` and ``q̇̂ = q̇̂⁻ + (β/dt) e`` (an α–β corrector).

With a perfect prediction the estimation error obeys
e_{k+1} = [[1 − α, (1 − α) dt], [−β/dt, 1 − β]] e_k — characteristic polynomial
z² − (2 − α − β) z + (1 − α) — so choosing a double pole at r = exp(−ω dt),
``α = 1 − r²`` and ``β = (1 − r)²``, gives a critically damped corrector of
bandwidth ω [rad/s]. The model is the observer's only knowledge beyond the
measurement; with ``use_model = False`` the prediction is kinematic
(constant velocity), which still averages the quantization noise but lags
under acceleration.

This is not a thesis equation (the thesis takes the drive's velocity as
given); it exists so that the observer node's velocities can be compared
with the drive's, against the simulator's ground truth.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ValidationError
from ..validation import as_vector, positive

FloatArray = NDArray[np.float64]


def alpha_beta_gains(bandwidth: float, dt: float) -> tuple[float, float]:
    """Corrector gains (α, β) placing both error poles at exp(−ω dt) (see the module docstring)."""
    w = positive("bandwidth", bandwidth)
    h = positive("dt", dt)
    r = math.exp(-w * h)
    return 1.0 - r * r, (1.0 - r) ** 2


class JointVelocityObserver:
    """Model-based joint-velocity observer for the two-link arm.

    Parameters
    ----------
    params
        ``MegatorqueParams`` of the arm model, or None for a kinematic (constant-velocity) predictor.
    dt
        Sampling period [s].
    bandwidth
        Corrector bandwidth ω [rad/s] (both error poles at exp(−ω dt)).
    x0
        Initial estimate [q1, q2, q̇1, q̇2].
    """

    def __init__(self, params: Any | None, dt: float, bandwidth: float, x0: Any = (0.0, 0.0, 0.0, 0.0)) -> None:
        self.params = params
        self.dt = positive("dt", dt)
        self.alpha, self.beta = alpha_beta_gains(bandwidth, dt)
        self.bandwidth = float(bandwidth)
        self.x = as_vector("x0", x0, size=4).copy()
        self._started = False
        self._t_last: float | None = None

    @classmethod
    def from_config(
        cls, cfg: Mapping[str, Any], *, bandwidth: float = 60.0, use_model: bool = True
    ) -> JointVelocityObserver:
        """From the megatorque scenario mapping (sections ``arm``, ``drive``, ``sim``)."""
        from ..models.megatorque import MegatorqueParams

        params = MegatorqueParams.from_config(cfg) if use_model else None
        return cls(params, float(cfg["drive"]["control_period"]), bandwidth, cfg["sim"]["x0"])

    def _rhs(self, x: tuple[float, float, float, float], t1: float, t2: float) -> tuple[float, float, float, float]:
        """ẋ of the arm model (5.100) + (5.105) at x = (q1, q2, q̇1, q̇2); kinematic without a model.

        Scalar float arithmetic (as ``ArmSimulator`` does): this runs once per
        sample in the node and in the replay, where numpy's per-call overhead
        on 4-vectors would dominate.
        """
        v1, v2 = x[2], x[3]
        p = self.params
        if p is None:
            return (v1, v2, 0.0, 0.0)
        from ..models.megatorque import arm_accel

        tanh = math.tanh
        r1 = t1 - p.fv1 * v1 - p.fc1 * tanh(v1 / p.sign_smoothing)
        r2 = t2 - p.fv2 * v2 - p.fc2 * tanh(v2 / p.sign_smoothing)
        a1, a2 = arm_accel(p.p1, p.p2, p.p3, x[1], v1, v2, r1, r2)
        return (v1, v2, float(a1), float(a2))

    def predict(self, tau: FloatArray) -> FloatArray:
        """x̂⁻: one RK4 step of the arm model over dt with ``tau`` held (kinematic without a model)."""
        h = self.dt
        t1, t2 = float(tau[0]), float(tau[1])
        x0 = (float(self.x[0]), float(self.x[1]), float(self.x[2]), float(self.x[3]))
        k1 = self._rhs(x0, t1, t2)
        k2 = self._rhs(tuple(a + 0.5 * h * b for a, b in zip(x0, k1)), t1, t2)  # type: ignore[arg-type]
        k3 = self._rhs(tuple(a + 0.5 * h * b for a, b in zip(x0, k2)), t1, t2)  # type: ignore[arg-type]
        k4 = self._rhs(tuple(a + h * b for a, b in zip(x0, k3)), t1, t2)  # type: ignore[arg-type]
        c = h / 6.0
        return np.array([x0[i] + c * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(4)])

    def step(self, t: float, q_measured: Any, tau_applied: Any) -> FloatArray:
        """Fuse the resolver reading at ``t``; return [q̂1, q̂2, q̇̂1, q̇̂2].

        ``tau_applied`` is the torque that acted over the period ending at ``t``.
        The first call only initializes the positions from the measurement.

        Raises
        ------
        ValidationError
            Non-finite input or time going backwards (nothing changes then).
        """
        q = as_vector("q_measured", q_measured, size=2)
        tau = as_vector("tau_applied", tau_applied, size=2)
        if not math.isfinite(t) or (self._t_last is not None and t < self._t_last):
            raise ValidationError(f"time must be finite and non-decreasing, got t = {t} after {self._t_last}")
        self._t_last = t
        if not self._started:
            self.x[0:2] = q
            self._started = True
            return self.x.copy()
        xp = self.predict(tau)
        e = q - xp[0:2]
        xp[0:2] += self.alpha * e
        xp[2:4] += (self.beta / self.dt) * e
        self.x = xp
        return self.x.copy()
