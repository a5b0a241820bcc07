"""QoS profiles of the node suite and their rosbag2 metadata form.

- ``sensor``: best effort, keep last ``depth`` (rclpy's sensor-data profile) —
  ``/joint_states`` and the other per-tick topics in real time, where a late
  sample is worth less than the next one.
- ``reliable``: reliable, keep last ``depth`` — commands, and every per-tick
  topic in lockstep, where a lost message would break determinism.
- ``clock``: what rclpy's TimeSource subscribes ``/clock`` with.
- ``diagnostics``: reliable, keep last.
- ``latched``: reliable, transient local, keep last 1 — ``/plant/origin``, so
  that a node (re)started mid-run still receives the experiment's origin.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from rclpy.qos import QoSProfile

Reliability = Literal["best_effort", "reliable"]

#: History depth for per-tick topics (a few ticks of slack at 500 Hz).
TICK_DEPTH = 20
#: History depth for recorder subscriptions (it must never fall behind silently).
RECORDER_DEPTH = 1000


def profile(reliability: Reliability, depth: int = TICK_DEPTH) -> QoSProfile:
    """An rclpy ``QoSProfile`` (volatile, keep last ``depth``)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if depth < 1:
        raise ValueError(f"QoS depth must be >= 1, got {depth}")
    rel = ReliabilityPolicy.BEST_EFFORT if reliability == "best_effort" else ReliabilityPolicy.RELIABLE
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=rel, durability=DurabilityPolicy.VOLATILE
    )


def sensor_profile(depth: int = TICK_DEPTH) -> QoSProfile:
    """Sensor-data QoS: best effort, keep last."""
    return profile("best_effort", depth)


def reliable_profile(depth: int = TICK_DEPTH) -> QoSProfile:
    """Reliable, keep last."""
    return profile("reliable", depth)


def latched_profile() -> QoSProfile:
    """Reliable, transient local, keep last 1: the last message reaches late joiners."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def clock_profile() -> QoSProfile:
    """The ``/clock`` QoS rclpy's TimeSource subscribes with (best effort, keep last 1)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


def to_bag_qos(qos: object) -> object:
    """The rosbags ``Qos`` record of an rclpy ``QoSProfile`` (for ``offered_qos_profiles``)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    q = qos
    hist = QosHistory.KEEP_LAST if q.history == HistoryPolicy.KEEP_LAST else QosHistory.KEEP_ALL  # type: ignore[attr-defined]
    rel = (
        QosReliability.RELIABLE
        if q.reliability == ReliabilityPolicy.RELIABLE  # type: ignore[attr-defined]
        else QosReliability.BEST_EFFORT
    )
    dur = (
        QosDurability.TRANSIENT_LOCAL
        if q.durability == DurabilityPolicy.TRANSIENT_LOCAL  # type: ignore[attr-defined]
        else QosDurability.VOLATILE
    )
    infinite = QosTime(sec=0x7FFFFFFF, nsec=0xFFFFFFFF)
    return Qos(
        history=hist,
        depth=int(q.depth),  # type: ignore[attr-defined]
        reliability=rel,
        durability=dur,
        deadline=infinite,
        lifespan=infinite,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=infinite,
        avoid_ros_namespace_conventions=False,
    )


#: Per-tick topics that use sensor-data QoS in real time (reliable in lockstep).
SENSOR_TOPICS = ("/joint_states", "/plant/ground_truth", "/observer/state", "/estimator/estimate")
#: Topics whose last message must reach late joiners (transient local).
LATCHED_TOPICS = ("/plant/origin", "/lipschitz_ctl/matches")


def topic_qos(topic: str, mode: str, *, depth: int = TICK_DEPTH) -> QoSProfile:
    """The QoS every publisher and subscriber of ``topic`` uses in ``mode``.

    ``realtime``: per-tick state topics best effort (sensor data), the rest
    reliable. ``lockstep``: everything reliable — a lost message would make
    the run non-deterministic. ``/clock`` is reliable-offered, which rclpy's
    best-effort TimeSource subscription accepts.
    """
    if mode not in ("realtime", "lockstep"):
        raise ValueError(f"mode must be 'realtime' or 'lockstep', got {mode!r}")
    if topic in LATCHED_TOPICS:
        return latched_profile()
    if mode == "realtime" and topic in SENSOR_TOPICS:
        return sensor_profile(depth)
    return reliable_profile(depth)
