"""``SimulatedMegatorque``: the NSK Megatorque two-link arm (Ch. 5.2.3) behind the JointDriver lifecycle.

The physics — dynamics (5.100) with friction (5.105), integration between
control ticks, resolver quantization to 156,400 counts/rev, the drive's
velocity estimate from quantized positions, torque saturation at 240/40 N·m —
is the Chapter-5 ``ArmSimulator`` (:mod:`lipschitz_ctl.models.megatorque_sim`,
which documents its integrator and sub-steps). This driver adds what the
servo amplifier adds:

- the ros2_control-style lifecycle (configure / activate / read / write /
  deactivate, ERROR state);
- saturation of the commanded torque at the rated 240 / 40 N·m before it
  reaches the simulator;
- the **velocity trip**: when the drive's velocity of any joint exceeds
  3 rev/s (6π rad/s) the drive is disabled (zero torque, state ERROR) and
  stays disabled until :meth:`reset` is called explicitly — like the real
  amplifier, a trip never clears itself.

Ground truth (true q, q̇, I(t), d(t), …, from ``ArmSimulator.truth()``) is
exposed in :class:`JointReading.truth` for recording in simulation only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from ..errors import ValidationError
from .base import DriverState, FloatArray, JointLimits, JointReading, LifecycleDriver

#: Rated torques of the base and elbow motors [N·m] (Sec. 5.2.3).
RATED_TORQUE = (240.0, 40.0)
#: Maximum velocity of the Megatorque motors: 3 rev/s [rad/s] (Sec. 5.2.3).
VELOCITY_TRIP = 3.0 * 2.0 * math.pi


class ArmSimulatorLike(Protocol):
    """What the driver needs from :class:`lipschitz_ctl.models.megatorque_sim.ArmSimulator`."""

    def step(self, tau_cmd: FloatArray, dt: float) -> Any: ...

    def measure(self) -> tuple[FloatArray, FloatArray]: ...

    def truth(self) -> Mapping[str, Any]: ...

    def reset(self, x0: FloatArray) -> Any: ...


def flatten_truth(truth: Mapping[str, Any]) -> dict[str, float]:
    """Flatten ``{"q": [a, b], "I": c}`` into ``{"q[0]": a, "q[1]": b, "I": c}`` (numbers only)."""
    out: dict[str, float] = {}
    for key, value in truth.items():
        arr = np.asarray(value)
        if arr.dtype.kind not in "fiub":
            continue
        if arr.ndim == 0:
            out[str(key)] = float(arr)
        else:
            for i, v in enumerate(arr.reshape(-1)):
                out[f"{key}[{i}]"] = float(v)
    return out


class SimulatedMegatorque(LifecycleDriver):
    """The simulated two-link Megatorque arm with lifecycle, saturation and a latching velocity trip.

    Parameters
    ----------
    sim
        An ``ArmSimulator`` (or anything with its ``step/measure/truth/reset``).
    x0
        Initial state ``[q1, q2, q̇1, q̇2]`` restored by ``configure()``.
    dt
        Control period [s] (2 ms in the experiments).
    joint_names
        Names of the base and elbow joints.
    effort_limits
        Torque saturation [N·m] (rated 240 / 40).
    velocity_trip
        Drive-velocity magnitude [rad/s] above which the drive trips (rated: 3 rev/s).
    """

    def __init__(
        self,
        sim: ArmSimulatorLike,
        x0: Sequence[float] | FloatArray,
        *,
        dt: float = 0.002,
        joint_names: Sequence[str] = ("base", "elbow"),
        effort_limits: Sequence[float] = RATED_TORQUE,
        velocity_trip: float = VELOCITY_TRIP,
    ) -> None:
        x0v = np.asarray(x0, dtype=float).reshape(-1)
        if x0v.shape != (4,) or not np.all(np.isfinite(x0v)):
            raise ValidationError(f"x0 must be 4 finite numbers [q1, q2, qd1, qd2], got {x0v.tolist()}")
        if not velocity_trip > 0:
            raise ValidationError(f"velocity_trip must be > 0 rad/s, got {velocity_trip}")
        trip = np.full(2, float(velocity_trip))
        super().__init__(joint_names, JointLimits(np.asarray(effort_limits, dtype=float), trip), dt)
        if len(self.joint_names) != 2:
            raise ValidationError(f"the arm has 2 joints, got names {list(self.joint_names)}")
        self.sim = sim
        self.x0 = x0v
        self.velocity_trip = float(velocity_trip)
        self.t = 0.0

    def _on_configure(self) -> None:
        self.sim.reset(self.x0.copy())
        self.t = 0.0
        self.applied = np.zeros(2)

    def _on_reset(self) -> None:
        """The trip's cause is the speed: the amplifier re-enables with zero torque; the arm coasts on."""
        self.applied = np.zeros(2)

    def _on_read(self) -> JointReading:
        q, qd = self.sim.measure()
        q = np.asarray(q, dtype=float).reshape(-1)
        qd = np.asarray(qd, dtype=float).reshape(-1)
        flat = getattr(self.sim, "truth_flat", None)  # ArmSimulator: the flat dict without arrays (same values)
        truth = flat() if flat is not None else flatten_truth(self.sim.truth())
        speeds = [abs(v) for v in qd.tolist()]
        trip = self.velocity_trip
        if any(v > trip for v in speeds) and self.state is DriverState.ACTIVE:
            j = speeds.index(max(speeds))  # the first of the fastest joints, as numpy's argmax
            self.trip(
                f"velocity trip: |q̇_{self.joint_names[j]}| = {abs(qd[j]):.3f} rad/s > "
                f"{self.velocity_trip:.3f} rad/s ({self.velocity_trip / (2.0 * math.pi):.3g} rev/s); "
                "drive disabled until reset"
            )
        return JointReading(self.t, q, qd, self.applied.copy(), truth)

    def _on_write(self, applied: FloatArray) -> None:
        self.sim.step(applied.copy(), self.dt)
        self.t += self.dt
