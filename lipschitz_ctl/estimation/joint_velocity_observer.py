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
from ..models.megatorque import arm_accel
from ..validation import as_vector, positive

FloatArray = NDArray[np.float64]


def _pair(name: str, value: Any) -> tuple[float, float]:
    """Two finite floats (cheap: this runs once per sample), else :class:`ValidationError`."""
    try:
        if len(value) != 2:
            raise ValidationError(f"{name} must have 2 entries, got {len(value)}")
        a, b = float(value[0]), float(value[1])
    except TypeError as exc:
        raise ValidationError(f"{name} must be 2 real numbers, got {value!r}") from exc
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValidationError(f"{name} holds non-finite entries (NaN or Inf): {[a, b]}")
    return a, b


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

    #: Largest number of periods one step may predict across (a longer gap is refused, see :meth:`restart`).
    MAX_PERIODS = 10_000

    def __init__(self, params: Any | None, dt: float, bandwidth: float, x0: Any = (0.0, 0.0, 0.0, 0.0)) -> None:
        self.params = params
        self.dt = positive("dt", dt)
        self.alpha, self.beta = alpha_beta_gains(bandwidth, dt)
        self.bandwidth = float(bandwidth)
        self.x = as_vector("x0", x0, size=4)
        self._started = False
        self._t_last: float | None = None

    @property
    def x(self) -> FloatArray:
        """The current estimate [q̂1, q̂2, q̇̂1, q̇̂2] (a copy; kept as Python floats inside)."""
        return np.array(self._x)

    @x.setter
    def x(self, value: Any) -> None:
        q1, q2, v1, v2 = as_vector("x", value, size=4).tolist()
        self._x: tuple[float, float, float, float] = (q1, q2, v1, v2)

    @classmethod
    def from_config(
        cls, cfg: Mapping[str, Any], *, bandwidth: float = 60.0, use_model: bool = True
    ) -> JointVelocityObserver:
        """From the megatorque scenario mapping (sections ``arm``, ``drive``, ``sim``)."""
        from ..models.megatorque import MegatorqueParams

        params = MegatorqueParams.from_config(cfg) if use_model else None
        return cls(params, float(cfg["drive"]["control_period"]), bandwidth, cfg["sim"]["x0"])

    def predict(self, tau: Any) -> FloatArray:
        """x̂⁻: one RK4 step of the arm model (5.100) + (5.105) over dt with ``tau`` held.

        Kinematic (constant velocity) without a model. Written out in scalar
        float arithmetic, as ``ArmSimulator`` is: it runs once per sample in
        the observer node and in the bag replay, where numpy's per-call
        overhead on 4-vectors would cost several times the arithmetic.
        """
        return np.array(self._predict(self._x, float(tau[0]), float(tau[1])))

    def _predict(self, x: tuple[float, float, float, float], t1: float, t2: float
                 ) -> tuple[float, float, float, float]:
        """:meth:`predict` from the state ``x`` with the torques ``t1``, ``t2`` (Python floats in and out)."""
        h = self.dt
        q1, q2, v1, v2 = x
        p = self.params
        if p is None:
            return q1 + h * v1, q2 + h * v2, v1, v2
        p1, p2, p3, fv1, fc1, fv2, fc2, vs = p.p1, p.p2, p.p3, p.fv1, p.fc1, p.fv2, p.fc2, p.sign_smoothing
        tanh = math.tanh

        def acc(b: float, w1: float, w2: float) -> tuple[float, float]:
            r1 = t1 - fv1 * w1 - fc1 * tanh(w1 / vs)
            r2 = t2 - fv2 * w2 - fc2 * tanh(w2 / vs)
            return arm_accel(p1, p2, p3, b, w1, w2, r1, r2)  # type: ignore[no-any-return]

        a1, b1 = acc(q2, v1, v2)
        a2, b2 = acc(q2 + 0.5 * h * v2, v1 + 0.5 * h * a1, v2 + 0.5 * h * b1)
        w1_2, w2_2 = v1 + 0.5 * h * a1, v2 + 0.5 * h * b1
        a3, b3 = acc(q2 + 0.5 * h * w2_2, v1 + 0.5 * h * a2, v2 + 0.5 * h * b2)
        w1_3, w2_3 = v1 + 0.5 * h * a2, v2 + 0.5 * h * b2
        a4, b4 = acc(q2 + h * w2_3, v1 + h * a3, v2 + h * b3)
        w1_4, w2_4 = v1 + h * a3, v2 + h * b3
        c = h / 6.0
        return (
            q1 + c * (v1 + 2.0 * w1_2 + 2.0 * w1_3 + w1_4),
            q2 + c * (v2 + 2.0 * w2_2 + 2.0 * w2_3 + w2_4),
            v1 + c * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
            v2 + c * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
        )

    def step(self, t: float, q_measured: Any, tau_applied: Any, *, periods: int = 1) -> FloatArray:
        """Fuse the resolver reading at ``t``; return [q̂1, q̂2, q̇̂1, q̇̂2].

        ``tau_applied`` is the torque that acted over the ``periods`` periods
        ending at ``t`` (more than one when samples were missed); the
        prediction then covers all of them. The first call only initializes
        the positions from the measurement.

        Raises
        ------
        ValidationError
            Non-finite input or time going backwards (nothing changes then).
        """
        q = _pair("q_measured", q_measured)
        tau = _pair("tau_applied", tau_applied)
        if not math.isfinite(t) or (self._t_last is not None and t < self._t_last):
            raise ValidationError(f"time must be finite and non-decreasing, got t = {t} after {self._t_last}")
        if self._started and not 1 <= int(periods) <= self.MAX_PERIODS:
            raise ValidationError(f"periods must be in 1..{self.MAX_PERIODS} (a longer gap: restart()), got {periods}")
        return np.array(self._step_trusted(t, q[0], q[1], tau[0], tau[1], int(periods)))

    def restart(self, t: float, q_measured: Any, qd_measured: Any) -> FloatArray:
        """Start afresh at ``t`` from a measurement: x̂ = [q, q̇] (after a gap nothing else is known).

        Raises
        ------
        ValidationError
            Non-finite input or time going backwards (nothing changes then).
        """
        q = _pair("q_measured", q_measured)
        v = _pair("qd_measured", qd_measured)
        if not math.isfinite(t) or (self._t_last is not None and t < self._t_last):
            raise ValidationError(f"time must be finite and non-decreasing, got t = {t} after {self._t_last}")
        self._x = (q[0], q[1], v[0], v[1])
        self._started = True
        self._t_last = t
        return np.array(self._x)

    def run(self, t: Any, q_measured: Any, tau_applied: Any, periods: Any) -> FloatArray:
        """:meth:`step` over N samples at once; row k of the result is ``step(t[k], q[k], tau[k], periods=periods[k])``.

        Bit for bit the same as the N calls; the inputs are validated once here
        (the replay of a recorded run uses this).

        Raises
        ------
        ValidationError
            Shapes other than (N,), (N, 2), (N, 2), (N,); non-finite input; t
            decreasing (also against the last call); a period count < 1 after
            the first sample. Nothing changes then.
        """
        tv = as_vector("t", t)
        n = tv.size
        q = np.asarray(q_measured, dtype=float)
        tau = np.asarray(tau_applied, dtype=float)
        per = np.asarray(periods)
        for name, arr, shape in (("q_measured", q, (n, 2)), ("tau_applied", tau, (n, 2)), ("periods", per, (n,))):
            if arr.shape != shape:
                raise ValidationError(f"{name} must have shape {shape}, got {arr.shape}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(tau))):
            raise ValidationError("q_measured and tau_applied must be finite (NaN or Inf found)")
        back = np.flatnonzero(np.diff(tv) < 0)
        if back.size or (n and self._t_last is not None and tv[0] < self._t_last):
            k = int(back[0]) + 1 if back.size else 0
            raise ValidationError(f"time must be finite and non-decreasing, got t[{k}] = {tv[k]}")
        per_i = per.astype(int)
        first = 0 if self._started else 1
        bad = (per_i[first:] < 1) | (per_i[first:] > self.MAX_PERIODS)
        if np.any(bad):
            k = first + int(np.flatnonzero(bad)[0])
            raise ValidationError(f"periods must be in 1..{self.MAX_PERIODS}, got periods[{k}] = {per[k]}")
        step = self._step_trusted
        rows = [step(tk, a, b, c, d, m) for tk, (a, b), (c, d), m
                in zip(tv.tolist(), q.tolist(), tau.tolist(), per_i.tolist())]
        return np.array(rows, dtype=float).reshape(n, 4)

    def _step_trusted(self, t: float, q1: float, q2: float, tau1: float, tau2: float, periods: int
                      ) -> tuple[float, float, float, float]:
        """The update of :meth:`step` for validated floats (``periods`` >= 1 once started)."""
        self._t_last = t
        if not self._started:
            x = self._x
            self._x = (q1, q2, x[2], x[3])
            self._started = True
            return self._x
        x = self._x
        for _ in range(periods - 1):
            x = self._predict(x, tau1, tau2)
        p1, p2, w1, w2 = self._predict(x, tau1, tau2)
        e1, e2 = q1 - p1, q2 - p2
        g = self.beta / self.dt
        a = self.alpha
        self._x = (p1 + a * e1, p2 + a * e2, w1 + g * e1, w2 + g * e2)
        return self._x
