"""What every node of the suite shares: validated parameters, drop counting, health, diagnostics.

Nodes are thin: they declare and validate parameters, wire topics with the
QoS of :func:`msg_utils.qos.topic_qos`, drop and count malformed input and
make one ``step()`` call per message.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigError

Validator = Callable[[Any], str | None]


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter: default, validator (returns a reason when it rejects), description."""

    name: str
    default: Any
    description: str
    validate: Validator | None = None
    read_only: bool = False
    #: Declare without a fixed type (lists whose default is empty: rclpy would type [] as a byte array).
    dynamic_typing: bool = False


def one_of(*choices: str) -> Validator:
    def check(v: Any) -> str | None:
        return None if v in choices else f"must be one of {list(choices)}, got {v!r}"

    return check


def positive_number(v: Any) -> str | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0 or v != v or v == float("inf"):
        return f"must be a finite number > 0, got {v!r}"
    return None


def non_negative_number(v: Any) -> str | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0 or v == float("inf"):
        return f"must be a finite number >= 0, got {v!r}"
    return None


def positive_int(v: Any) -> str | None:
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        return f"must be an integer >= 1, got {v!r}"
    return None


def non_negative_int(v: Any) -> str | None:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        return f"must be an integer >= 0, got {v!r}"
    return None


def in_range(lo: float, hi: float, *, lo_open: bool = False, integer: bool = False,
             also: float | None = None) -> Validator:
    """A validator for a finite number (an integer with ``integer``) in [lo, hi] (``(lo, hi]`` with
    ``lo_open``), or exactly ``also`` (e.g. 0 meaning "off")."""
    left = "(" if lo_open else "["
    kind = "an integer" if integer else "a finite number"
    extra = f" or {also:g}" if also is not None else ""

    def check(v: Any) -> str | None:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not isinstance(v, int)):
            return f"must be {kind} in {left}{lo:g}, {hi:g}]{extra}, got {v!r}"
        if also is not None and v == also:
            return None
        if not (math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi):
            return f"must be {kind} in {left}{lo:g}, {hi:g}]{extra}, got {v!r}"
        return None

    return check


def string_list(v: Any) -> str | None:
    if not isinstance(v, (list, tuple)) or not all(isinstance(x, str) and x for x in v):
        return f"must be a list of non-empty strings, got {v!r}"
    return None


def limit_list(v: Any) -> str | None:
    """A list of effort limits: numbers > 0 (``.inf`` for none); empty = the scenario's."""
    if not isinstance(v, (list, tuple)) or not all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0 for x in v
    ):
        return f"must be a list of numbers > 0 (.inf for no limit), got {v!r}"
    return None


def _reason(spec: ParamSpec, v: Any) -> str | None:
    """Why ``v`` is not a valid value of ``spec`` (its type, then its validator), or None."""
    if isinstance(spec.default, bool) and not isinstance(v, bool):
        return f"must be true or false, got {v!r}"
    if isinstance(spec.default, str) and not isinstance(v, str):
        return f"must be a string, got {v!r}"
    return spec.validate(v) if spec.validate is not None else None


def nanoseconds_reader(clock: Any) -> Callable[[], int]:
    """A function returning ``clock``'s current time [ns] (an ``rclpy.clock.Clock``, sim time included).

    ``Clock.now()`` builds an ``rclpy.time.Time`` per call (3.2–3.9 µs measured); this reads the same
    rcl clock through its handle, under the handle's lock exactly as ``now()`` does (1.0–1.6 µs) — it
    runs once per received message in every node and in the recorder.
    """
    handle = clock.handle

    def now_ns() -> int:
        with handle:
            return int(handle.get_now().nanoseconds)

    return now_ns


def declare_validated(node: Any, specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """Declare ``specs`` on ``node``, validate the initial values, and validate every later set.

    A rejected set returns ``SetParametersResult(successful=False, reason=...)``
    naming the parameter and the violated condition; the node keeps the old value.

    Raises
    ------
    ConfigError
        If an initial value (default, ``--params-file`` or override) is invalid.
    """
    from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
    from rclpy.exceptions import ParameterException

    by_name = {s.name: s for s in specs}
    values: dict[str, Any] = {}
    for s in specs:
        # numbers are dynamically typed: `-p hold:=0` (an int) is a valid double here, and a wrong type
        # gets our one-line reason instead of rclpy's InvalidParameterTypeException
        dynamic = s.dynamic_typing or (isinstance(s.default, (int, float)) and not isinstance(s.default, bool))
        desc = ParameterDescriptor(description=s.description, read_only=s.read_only, dynamic_typing=dynamic)
        try:
            p = node.declare_parameter(s.name, s.default, desc)
        except ParameterException as exc:
            raise ConfigError(f"node {node.get_name()}: parameter {s.name}: {exc}".replace("\n", " ")) from exc
        v = p.value
        reason = _reason(s, v)
        if reason:
            raise ConfigError(f"node {node.get_name()}: parameter {s.name} {reason}")
        if isinstance(s.default, float) and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        values[s.name] = v

    def on_set(params: Sequence[Any]) -> Any:
        for p in params:
            s = by_name.get(p.name)
            if s is None:
                continue
            reason = _reason(s, p.value)
            if reason:
                return SetParametersResult(successful=False, reason=f"{p.name} {reason}")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


@dataclass
class DropCounter:
    """Counts dropped input per reason and logs rate-limited (at most once per ``period_s`` per reason)."""

    logger: Any
    period_s: float = 1.0
    counts: dict[str, int] = field(default_factory=dict)
    _last: dict[str, float] = field(default_factory=dict)

    def drop(self, reason: str, detail: str) -> None:
        self.counts[reason] = self.counts.get(reason, 0) + 1
        now = time.monotonic()
        if now - self._last.get(reason, -1e9) >= self.period_s:
            self._last[reason] = now
            self.logger.warning(f"dropped input ({reason}, {self.counts[reason]} so far): {detail}")

    @property
    def total(self) -> int:
        return sum(self.counts.values())


class Health:
    """Publishes a node's health on ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``).

    ``values()`` returns a flat mapping of numbers/strings; ``status()`` the
    node's :class:`~lipschitz_ctl.runtime.health.Status` (level OK/WARN/ERROR/STALE,
    message, the numbers behind it), judged afresh at every publication. The
    timer runs on the steady clock: a node whose sim-time clock stopped (the plant
    died in lockstep) still reports, and reports STALE.
    """

    def __init__(
        self,
        node: Any,
        values: Callable[[], Mapping[str, Any]],
        status: Callable[[], Any],
        *,
        period_s: float,
        qos: Any,
    ) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.clock import Clock, ClockType

        self.node = node
        self._values = values
        self._status = status
        self.pub = node.create_publisher(DiagnosticArray, "/diagnostics", qos)
        self.published = 0
        self.last_level = 0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = node.create_timer(period_s, self.publish, clock=steady) if period_s > 0 else None

    def message(self) -> Any:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        st = DiagnosticStatus()
        status = self._status()
        self.last_level = int(status.level)
        st.level = bytes([status.level])
        st.name = f"lipschitz_ctl: {self.node.get_name()}"
        st.hardware_id = self.node.get_name()
        st.message = status.message
        values = dict(self._values())
        values.update(status.values)
        st.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in values.items()]
        arr.status = [st]
        return arr

    def publish(self) -> None:
        self.pub.publish(self.message())
        self.published += 1


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def time_of(stamp: float, *, origin: float | None, dt: float) -> float:
    """Run time [s] of a sample stamped ``stamp``.

    With ``origin`` None (lockstep, sim time starts at 0) the stamp is snapped
    to the tick grid ``k·dt`` (stamps are integral nanoseconds, so this
    recovers exactly the ``t_k = k·dt`` the offline simulation uses); else
    ``stamp - origin`` (real time: wall-clock stamps relative to the first sample).
    """
    if origin is None:
        k = round(stamp / dt)
        if abs(stamp - k * dt) < 1e-7:
            return k * dt
        return stamp
    return stamp - origin
