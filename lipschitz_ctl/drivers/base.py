"""The hardware-abstraction layer: a ``JointDriver`` protocol and its lifecycle.

Mirrors the ros2_control hardware-interface lifecycle::

    UNCONFIGURED --configure()--> INACTIVE --activate()--> ACTIVE
    ACTIVE --deactivate()--> INACTIVE --cleanup()--> UNCONFIGURED
    any --fault--> ERROR --reset()--> INACTIVE

``read()`` and ``write()`` are legal only while ACTIVE. A driver that faults
(e.g. the Megatorque's velocity trip) enters ERROR, applies zero effort, and
stays there until :meth:`LifecycleDriver.reset` is called explicitly, like a
real servo amplifier.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ..errors import DriverError, ValidationError

FloatArray = NDArray[np.float64]


class DriverState(enum.Enum):
    """Lifecycle states (ros2_control hardware-interface names)."""

    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    ERROR = "error"


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits: effort [N·m] and velocity [rad/s] magnitudes."""

    effort: FloatArray
    velocity: FloatArray

    def __post_init__(self) -> None:
        e = np.asarray(self.effort, dtype=float)
        v = np.asarray(self.velocity, dtype=float)
        if e.shape != v.shape or e.ndim != 1:
            raise ValidationError(f"limits must be 1-D of one length, got effort {e.shape}, velocity {v.shape}")
        if np.any(~(e > 0)) or np.any(~(v > 0)):
            raise ValidationError(f"limits must be > 0, got effort {e.tolist()}, velocity {v.tolist()}")


@dataclass(frozen=True)
class JointReading:
    """What ``read()`` returns: the sensed state at sampling time ``t`` [s].

    ``truth`` holds simulation-only ground truth (labels -> values), empty on hardware.
    """

    t: float
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray
    truth: dict[str, float] = field(default_factory=dict)


@runtime_checkable
class JointDriver(Protocol):
    """What the plant node needs from a piece of hardware (or its simulation)."""

    joint_names: tuple[str, ...]
    limits: JointLimits
    dt: float

    @property
    def state(self) -> DriverState: ...

    @property
    def fault(self) -> str: ...

    def configure(self) -> None: ...

    def activate(self) -> None: ...

    def deactivate(self) -> None: ...

    def cleanup(self) -> None: ...

    def reset(self) -> None: ...

    def read(self) -> JointReading: ...

    def write(self, effort: Sequence[float] | FloatArray) -> FloatArray: ...


class LifecycleDriver:
    """Lifecycle bookkeeping shared by the drivers; subclasses implement the ``_on_*`` hooks.

    ``write(effort)`` validates the effort (length, finite), saturates it at
    the limits, and returns what is actually applied (zeros in ERROR).
    """

    def __init__(self, joint_names: Sequence[str], limits: JointLimits, dt: float) -> None:
        names = tuple(str(n) for n in joint_names)
        if len(names) == 0 or len(set(names)) != len(names):
            raise ValidationError(f"joint names must be non-empty and unique, got {list(names)}")
        if np.asarray(limits.effort).shape != (len(names),):
            raise ValidationError(f"{len(names)} joints but effort limits of shape {np.asarray(limits.effort).shape}")
        if not dt > 0:
            raise ValidationError(f"driver period dt must be > 0, got {dt}")
        self.joint_names = names
        self.limits = limits
        self.dt = float(dt)
        self._state = DriverState.UNCONFIGURED
        self._fault = ""
        self.applied = np.zeros(len(names))
        self.trips = 0
        self._effort_limits = [float(v) for v in np.asarray(limits.effort, dtype=float)]

    @property
    def state(self) -> DriverState:
        return self._state

    @property
    def fault(self) -> str:
        """Why the driver is in ERROR ("" otherwise)."""
        return self._fault

    def _require(self, *allowed: DriverState, action: str) -> None:
        if self._state not in allowed:
            raise DriverError(
                f"cannot {action} a driver in state {self._state.value}; allowed from "
                f"{[s.value for s in allowed]}"
            )

    def configure(self) -> None:
        self._require(DriverState.UNCONFIGURED, action="configure")
        self._on_configure()
        self._state = DriverState.INACTIVE

    def activate(self) -> None:
        self._require(DriverState.INACTIVE, action="activate")
        self._on_activate()
        self._state = DriverState.ACTIVE

    def deactivate(self) -> None:
        self._require(DriverState.ACTIVE, action="deactivate")
        self.applied = np.zeros(len(self.joint_names))
        self._state = DriverState.INACTIVE

    def cleanup(self) -> None:
        self._require(DriverState.INACTIVE, action="clean up")
        self._state = DriverState.UNCONFIGURED

    def reset(self) -> None:
        """Clear a latched fault: ERROR -> INACTIVE (then ``activate()`` again)."""
        self._require(DriverState.ERROR, action="reset")
        self._fault = ""
        self._on_reset()
        self._state = DriverState.INACTIVE

    def trip(self, reason: str) -> None:
        """Latch a fault: zero effort, state ERROR, until :meth:`reset`."""
        self._fault = reason
        self.trips += 1
        self.applied = np.zeros(len(self.joint_names))
        self._state = DriverState.ERROR

    def read(self) -> JointReading:
        self._require(DriverState.ACTIVE, DriverState.ERROR, action="read")
        return self._on_read()

    def write(self, effort: Sequence[float] | FloatArray) -> FloatArray:
        """Command ``effort`` for the next period; returns the effort actually applied.

        Raises
        ------
        DriverError
            If the driver is not ACTIVE or ERROR.
        ValidationError
            If ``effort`` has the wrong length or holds NaN/Inf (nothing is applied).
        """
        self._require(DriverState.ACTIVE, DriverState.ERROR, action="write")
        if type(effort) is list and len(effort) == len(self.joint_names):
            return self._write_list(effort)
        e = np.asarray(effort, dtype=float).reshape(-1)
        if e.shape != (len(self.joint_names),):
            raise ValidationError(f"effort must have {len(self.joint_names)} entries, got {e.size}")
        if not np.all(np.isfinite(e)):
            raise ValidationError(f"effort holds NaN/Inf: {e.tolist()}")
        if self._state is DriverState.ERROR:
            self.applied = np.zeros_like(e)
        else:
            self.applied = np.clip(e, -self.limits.effort, self.limits.effort)
        self._on_write(self.applied)
        return self.applied.copy()

    def _write_list(self, effort: list[float]) -> FloatArray:
        """:meth:`write` of a list of the right length (what the plant loop passes every tick), in
        Python floats: the same checks, messages and saturated values as the array path (clipping selects
        a value, no arithmetic), without numpy calls on two numbers (arm write 35 → 21 µs measured)."""
        e = [float(v) for v in effort]
        if not all(map(math.isfinite, e)):
            raise ValidationError(f"effort holds NaN/Inf: {e}")
        if self._state is DriverState.ERROR:
            self.applied = np.zeros(len(e))
        else:
            lim = self._effort_limits
            self.applied = np.array([min(max(v, -m), m) for v, m in zip(e, lim)])
        self._on_write(self.applied)
        return self.applied.copy()

    # hooks -------------------------------------------------------------
    def _on_configure(self) -> None:
        """Allocate resources (load a bag, build a simulator)."""

    def _on_activate(self) -> None:
        """Start streaming."""

    def _on_reset(self) -> None:
        """Clear a fault's cause."""

    def _on_read(self) -> JointReading:
        raise DriverError(f"{type(self).__name__} does not implement reading")

    def _on_write(self, applied: FloatArray) -> None:
        """Apply ``applied`` for the next period (simulators integrate here)."""
