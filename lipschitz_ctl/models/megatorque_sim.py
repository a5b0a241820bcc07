"""A pure simulator of the NSK Megatorque arm (5.100) behind its drive electronics.

No lifecycle, no ROS, no wall clock: the caller passes the step length. What
it models, beyond the rigid-body dynamics of :mod:`.megatorque`:

* **Torque saturation** - each commanded torque is clipped to
  ``[-tau_max_i, tau_max_i]`` (240 / 40 N m) and held over the step (ZOH, as
  the servo amplifier does between control ticks).
* **Integration** - classical RK4 with ``substeps`` equal sub-steps per call
  of :meth:`ArmSimulator.step` (default 4, i.e. 0.5 ms at the 2 ms control
  period). The smoothed Coulomb friction (tanh(v / 0.01)) has a stiffness of
  at most f_c2 / (v_s m_22,eff) ~ 1.4e3 1/s at rest; h = 0.5 ms keeps
  h * lambda ~ 0.7, well inside RK4's stability interval (2.78).
* **Resolver quantization** - the measured positions are
  ``round(q / dq) * dq`` with ``dq = 2 pi / 156400`` rad (the resolver
  count nearest to the true angle).
* **Drive velocity** - like a digital servo drive, the velocity is the
  difference of two successive quantized positions divided by the step,
  ``(Q(q_k) - Q(q_{k-1})) / dt`` (the mean speed over the last period, with a
  resolution of dq / dt = 0.02 rad/s at 2 ms), optionally passed through a
  first-order low-pass with time constant ``velocity_filter_tau`` (0 = none),
  discretized exactly, ``v <- v + (1 - exp(-dt / tau)) (v_raw - v)``. Before
  the first step the drive reports the velocity of the initial state.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, ValidationError
from ..validation import as_vector, positive
from .megatorque import MegatorqueParams, base_link_disturbance, base_link_inertia

FloatArray = NDArray[np.float64]

__all__ = ["ArmSimulator"]


class ArmSimulator:
    """The two-link arm integrated between control ticks, seen through its drives.

    Parameters
    ----------
    params
        Arm and drive constants.
    x0
        Initial state [q1, q2, qd1, qd2] (rad, rad/s).
    substeps
        RK4 sub-steps per :meth:`step` (>= 1).
    velocity_filter_tau
        Time constant (s) of the drive's velocity low-pass; 0 disables it.

    Examples
    --------
    >>> sim = ArmSimulator(MegatorqueParams(), [0, 0, 0, 0])
    >>> sim.step(np.array([0.0, 4.0]), 0.002)
    >>> q, qd = sim.measure()
    """

    def __init__(
        self,
        params: MegatorqueParams,
        x0: Any,
        *,
        substeps: int = 4,
        velocity_filter_tau: float = 0.0,
    ) -> None:
        if int(substeps) != substeps or substeps < 1:
            raise ValidationError(f"substeps must be an integer >= 1, got {substeps!r}")
        self.params = params
        self.substeps = int(substeps)
        self.velocity_filter_tau = positive("velocity_filter_tau", velocity_filter_tau, allow_zero=True)
        self._dq = params.position_quantum
        self.reset(x0)

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> ArmSimulator:
        """Build from the whole scenario mapping: sections ``arm``, ``drive`` and ``sim``.

        Uses ``sim.x0``, ``sim.substeps`` and ``drive.velocity_filter_tau``.
        """
        params = MegatorqueParams.from_config(cfg)
        try:
            return cls(
                params,
                cfg["sim"]["x0"],
                substeps=int(cfg["sim"]["substeps"]),
                velocity_filter_tau=float(cfg["drive"]["velocity_filter_tau"]),
            )
        except KeyError as exc:
            raise ConfigError(f"megatorque config: missing key {exc.args[0]!r} in sections sim/drive") from exc

    # ------------------------------------------------------------------ state
    def reset(self, x0: Any) -> None:
        """Put the arm at state ``x0`` = [q1, q2, qd1, qd2] at rest torque; clear the drive history."""
        x = as_vector("x0", x0, size=4)
        self._x = [float(v) for v in x]
        self._tau = [0.0, 0.0]
        self._qm = self._quantize(self._x[0]), self._quantize(self._x[1])
        self._vd = [self._x[2], self._x[3]]
        self.t = 0.0

    def _quantize(self, q: float) -> float:
        return round(q / self._dq) * self._dq

    @property
    def state(self) -> FloatArray:
        """The true state [q1, q2, qd1, qd2] (a copy)."""
        return np.array(self._x)

    # ------------------------------------------------------------------- step
    def step(self, tau_cmd: Any, dt: float) -> None:
        """Apply ``tau_cmd`` (saturated, held) for ``dt`` seconds and update the drive readings.

        Raises
        ------
        ValidationError
            If ``tau_cmd`` is not two finite numbers or ``dt`` is not > 0
            (raised before the state changes).
        """
        try:
            c1, c2 = (float(v) for v in tau_cmd)
        except (TypeError, ValueError):
            c1, c2 = (float(v) for v in as_vector("tau_cmd", tau_cmd, size=2))  # raises the precise error
        if not (math.isfinite(c1) and math.isfinite(c2)):
            raise ValidationError(f"tau_cmd must be finite, got {[c1, c2]}")
        h_total = positive("dt", dt)
        lim1, lim2 = self.params.tau_max
        t1 = min(max(c1, -lim1), lim1)
        t2 = min(max(c2, -lim2), lim2)
        q1, q2, v1, v2 = self._integrate(self._x, t1, t2, h_total)
        if not all(math.isfinite(v) for v in (q1, q2, v1, v2)):
            raise ValidationError(f"arm state became non-finite after a step of {h_total} s with torque {[t1, t2]}")
        self._tau = [t1, t2]
        self._x = [q1, q2, v1, v2]
        self.t += h_total
        # Drive electronics: quantize, difference, optional low-pass.
        qm1, qm2 = self._quantize(q1), self._quantize(q2)
        raw1 = (qm1 - self._qm[0]) / h_total
        raw2 = (qm2 - self._qm[1]) / h_total
        if self.velocity_filter_tau > 0.0:
            a = 1.0 - math.exp(-h_total / self.velocity_filter_tau)
            self._vd = [self._vd[0] + a * (raw1 - self._vd[0]), self._vd[1] + a * (raw2 - self._vd[1])]
        else:
            self._vd = [raw1, raw2]
        self._qm = (qm1, qm2)

    def _integrate(self, x: list[float], t1: float, t2: float, h_total: float) -> tuple[float, float, float, float]:
        """RK4 over ``substeps`` sub-steps with the torques held; inlined scalar arithmetic.

        The right-hand side is :func:`~.megatorque.arm_accel` with the smoothed
        friction, written out here because this loop dominates the offline run time
        (the tests check it against :func:`~.megatorque.arm_dynamics` with scipy).
        """
        p = self.params
        p1, p2, p3 = p.p1, p.p2, p.p3
        fv1, fc1, fv2, fc2, ivs = p.fv1, p.fc1, p.fv2, p.fc2, 1.0 / p.sign_smoothing
        tanh, cos, sin = math.tanh, math.cos, math.sin
        q1, q2, v1, v2 = x
        h = h_total / self.substeps
        hh = 0.5 * h
        c6 = h / 6.0

        def acc(y2: float, w1: float, w2: float) -> tuple[float, float]:
            c2 = cos(y2)
            s2 = sin(y2)
            b1 = t1 - fv1 * w1 - fc1 * tanh(w1 * ivs) + p3 * s2 * (2.0 * w1 * w2 + w2 * w2)
            b2 = t2 - fv2 * w2 - fc2 * tanh(w2 * ivs) - p3 * s2 * w1 * w1
            m11 = p1 + 2.0 * p3 * c2
            m12 = p2 + p3 * c2
            inv = 1.0 / (m11 * p2 - m12 * m12)
            return (p2 * b1 - m12 * b2) * inv, (m11 * b2 - m12 * b1) * inv

        for _ in range(self.substeps):
            a1, b1 = acc(q2, v1, v2)
            u1, u2 = v1 + hh * a1, v2 + hh * b1
            a2, b2 = acc(q2 + hh * v2, u1, u2)
            w1, w2 = v1 + hh * a2, v2 + hh * b2
            a3, b3 = acc(q2 + hh * u2, w1, w2)
            z1, z2 = v1 + h * a3, v2 + h * b3
            a4, b4 = acc(q2 + h * w2, z1, z2)
            q1 += c6 * (v1 + 2.0 * u1 + 2.0 * w1 + z1)
            q2 += c6 * (v2 + 2.0 * u2 + 2.0 * w2 + z2)
            v1 += c6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            v2 += c6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        return q1, q2, v1, v2

    # -------------------------------------------------------------- readings
    def measure(self) -> tuple[FloatArray, FloatArray]:
        """What the drives report: (quantized positions [rad], drive velocities [rad/s])."""
        return np.array(self._qm), np.array(self._vd)

    def truth_flat(self) -> dict[str, float]:
        """:meth:`truth` flattened as the driver publishes it (``q[0]``, ``q[1]``, ``qd[0]``, …, ``I``, ``d``),
        built from the floats directly: equal, key for key and bit for bit, to
        ``flatten_truth(self.truth())`` (tested), without three 2-element arrays per sample."""
        q1, q2, v1, v2 = self._x
        tau1, tau2 = self._tau
        return {
            "t": float(self.t),
            "q[0]": float(q1), "q[1]": float(q2),
            "qd[0]": float(v1), "qd[1]": float(v2),
            "tau_applied[0]": float(tau1), "tau_applied[1]": float(tau2),
            "I": float(base_link_inertia(self.params, q2)),
            "d": float(base_link_disturbance(self.params, q2, v1, v2, tau2)),
        }

    def truth(self) -> dict[str, Any]:
        """The true state and base-link quantities for comparison.

        Keys: ``q``, ``qd`` (ndarray(2)), ``tau_applied`` (ndarray(2), the saturated
        torque of the last step, zeros before the first), ``I`` (5.103) and ``d``
        (5.104) evaluated at the current state with the last applied elbow torque.
        """
        q1, q2, v1, v2 = self._x
        return {
            "t": self.t,
            "q": np.array([q1, q2]),
            "qd": np.array([v1, v2]),
            "tau_applied": np.array(self._tau),
            "I": float(base_link_inertia(self.params, q2)),
            "d": float(base_link_disturbance(self.params, q2, v1, v2, self._tau[1])),
        }
