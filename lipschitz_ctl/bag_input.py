"""Reading a bag this project did not write: joint and topic mapping, torque source, checks, gaps.

A ros2_control robot records ``sensor_msgs/JointState`` on ``/joint_states``
(joint_state_broadcaster: every joint of the robot, in its own order, with its
own names) and its effort commands as unlabelled ``std_msgs/Float64MultiArray``
on ``/<controller>/commands`` (forward_command_controller, the controller's
joint order, no stamp). :class:`JointMap` says which recorded joint is which
joint of the scenario (``--joints base_joint,elbow_joint`` in the scenario's
order, or a YAML file), where the states and commands are, and where the
applied torque comes from; :func:`read_mapped` turns the bag into arrays in
the scenario's joint order, or stops with a one-line :class:`BagError` /
:class:`ConfigError` naming what is missing or inconsistent.

Torque. ``effort``: the JointState's effort of sample k (the torque applied
over the period that ended at t_k, as this project's plant and
joint_state_broadcaster's effort interface report it). ``commands``: the last
command logged before sample k (zero-order hold: what the drive applied over
[t_{k-1}, t_k]); zero before the first command.

Time. Header stamps of the joint states (log times if every header stamp is
zero); run time is stamp − first stamp. Stamps must increase strictly.

Gaps. An interval longer than ``gap_factor`` × the median period is a gap;
:class:`GapReport` lists them; the replay says how it handled each.

YAML map (every key but ``joints`` optional; command-line options override)::

    joints:                      # scenario joint -> recorded name (or a list in the scenario's order)
      base: base_joint
      elbow: elbow_joint
    joint_states_topic: /joint_states
    commands_topic: /effort_controller/commands
    command_joints: [base_joint, elbow_joint]   # the controller's order (default: the joints' order)
    torque_from: commands                       # effort | commands
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from .errors import BagError, ConfigError

FloatArray = NDArray[np.float64]
TorqueSource = Literal["effort", "commands"]
TORQUE_SOURCES = ("effort", "commands")
MAP_KEYS = ("joints", "joint_states_topic", "commands_topic", "command_joints", "torque_from")
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
ARRAY_TYPE = "std_msgs/msg/Float64MultiArray"


@dataclass(frozen=True)
class JointMap:
    """Which recorded joints are the scenario's, where states and commands are, where torque comes from."""

    scenario_joints: tuple[str, ...]
    bag_joints: tuple[str, ...]  # same order as scenario_joints
    joint_states_topic: str = "/joint_states"
    commands_topic: str | None = None
    command_joints: tuple[str, ...] = ()  # recorded names in the command's element order ('' = bag_joints)
    torque_from: TorqueSource = "effort"

    @property
    def command_order(self) -> tuple[str, ...]:
        return self.command_joints or self.bag_joints


def _names(value: Any, what: str) -> tuple[str, ...]:
    if isinstance(value, str):
        items = [v.strip() for v in value.split(",")]
    elif isinstance(value, Sequence):
        items = [str(v).strip() for v in value]
    else:
        raise ConfigError(f"{what} must be a comma-separated list or a YAML list of joint names, got {value!r}")
    if not items or any(not v for v in items):
        raise ConfigError(f"{what} has an empty joint name: {value!r}")
    if len(set(items)) != len(items):
        raise ConfigError(f"{what} names a joint twice: {items}")
    return tuple(items)


def joint_map(
    scenario_joints: Sequence[str], *, joints: str | Sequence[str] | None = None, map_file: Path | str | None = None,
    joint_states_topic: str | None = None, commands_topic: str | None = None,
    command_joints: str | Sequence[str] | None = None, torque_from: str | None = None,
) -> JointMap:
    """Build a :class:`JointMap` from the YAML ``map_file`` and/or options (options win).

    Without ``joints`` (and no map file) the recorded names are the scenario's own.
    ``torque_from`` defaults to ``commands`` when a commands topic is given, else ``effort``.

    Raises
    ------
    ConfigError
        Unreadable or unknown YAML keys, a joint list of the wrong length or with
        duplicates, an unknown torque source, ``commands`` without a topic.
    """
    scen = tuple(scenario_joints)
    spec: dict[str, Any] = {}
    if map_file is not None:
        import yaml

        try:
            loaded = yaml.safe_load(Path(map_file).read_text())
        except (OSError, yaml.YAMLError) as exc:
            why = f"{type(exc).__name__}: {exc}".replace("\n", " ")
            raise ConfigError(f"joint map {map_file}: cannot read ({why})") from exc
        if not isinstance(loaded, Mapping):
            raise ConfigError(f"joint map {map_file} must be a YAML mapping with keys {list(MAP_KEYS)}")
        unknown = sorted(set(loaded) - set(MAP_KEYS))
        if unknown:
            raise ConfigError(f"joint map {map_file}: unknown keys {unknown}; known {list(MAP_KEYS)}")
        spec.update(loaded)
    overrides = {"joints": joints, "joint_states_topic": joint_states_topic, "commands_topic": commands_topic,
                 "command_joints": command_joints, "torque_from": torque_from}
    spec.update({k: v for k, v in overrides.items() if v is not None})
    raw = spec.get("joints")
    if raw is None:
        bag_joints = scen
    elif isinstance(raw, Mapping):
        missing = [j for j in scen if j not in raw]
        extra = sorted(set(raw) - set(scen))
        if missing or extra:
            raise ConfigError(f"joint map: joints must map exactly the scenario's joints {list(scen)}; "
                              f"missing {missing}, unknown {extra}")
        bag_joints = _names([raw[j] for j in scen], "joints")
    else:
        bag_joints = _names(raw, "--joints")
    if len(bag_joints) != len(scen):
        raise ConfigError(f"--joints names {len(bag_joints)} joints {list(bag_joints)}; the scenario has "
                          f"{len(scen)}: {list(scen)} (give them in that order)")
    cmd_topic = spec.get("commands_topic") or None
    source = spec.get("torque_from") or ("commands" if cmd_topic else "effort")
    if source not in TORQUE_SOURCES:
        raise ConfigError(f"--torque-from must be one of {list(TORQUE_SOURCES)}, got {source!r}")
    if source == "commands" and not cmd_topic:
        raise ConfigError("--torque-from commands needs --commands-topic (e.g. /effort_controller/commands)")
    cmd_joints = _names(spec["command_joints"], "--command-joints") if spec.get("command_joints") else ()
    if cmd_joints and not set(bag_joints) <= set(cmd_joints):
        raise ConfigError(f"--command-joints {list(cmd_joints)} lacks the mapped joints "
                          f"{sorted(set(bag_joints) - set(cmd_joints))}")
    return JointMap(scen, bag_joints, str(spec.get("joint_states_topic") or "/joint_states"), cmd_topic,
                    cmd_joints, source)  # type: ignore[arg-type]


@dataclass
class GapReport:
    """Intervals between joint states longer than ``factor`` × the median period."""

    factor: float
    median_period_s: float
    count: int = 0
    largest_s: float = 0.0
    #: (run time where the gap starts [s], its length [s]), at most the first 20.
    gaps: list[tuple[float, float]] = field(default_factory=list)
    #: Sample indices that follow a gap.
    after: list[int] = field(default_factory=list)


def gap_report(t: FloatArray, factor: float) -> GapReport:
    """Gaps of strictly increasing sample times ``t`` (see :class:`GapReport`).

    Raises
    ------
    ConfigError
        If ``factor`` is not a finite number > 1.
    """
    if not (np.isfinite(factor) and factor > 1.0):
        raise ConfigError(f"--gap-factor must be a finite number > 1, got {factor}")
    if t.size < 2:
        return GapReport(factor, float("nan"))
    dt = np.diff(t)
    median = float(np.median(dt))
    idx = np.flatnonzero(dt > factor * median)
    return GapReport(factor, median, int(idx.size), float(dt[idx].max()) if idx.size else 0.0,
                     [(float(t[i]), float(dt[i])) for i in idx[:20]], [int(i) + 1 for i in idx])


@dataclass
class MappedRecording:
    """A bag's joint states in the scenario's joint order, with the torque applied before each sample."""

    bag: str
    jmap: JointMap
    stamp_ns: NDArray[np.int64]  # (N,) the time base used (header or log stamps) [ns]
    log_ns: NDArray[np.int64]  # (N,) receive times
    position: FloatArray  # (N, n)
    velocity: FloatArray  # (N, n)
    effort: FloatArray  # (N, n): the torque applied over the period ending at each sample
    stamps_from: str  # "header" | "log"
    recorded_joints: tuple[str, ...]
    topic_counts: dict[str, int]
    gaps: GapReport
    commands: int = 0  # command messages used
    messages: dict[str, list[Any]] = field(default_factory=dict)  # raw messages of other topics, by topic

    @property
    def stamp(self) -> FloatArray:
        """Stamps [s] (float: about 0.2 microseconds resolution at today's epoch)."""
        return self.stamp_ns.astype(np.float64) * 1e-9

    @property
    def t(self) -> FloatArray:
        """Run time [s]: stamp − first stamp, exact to the nanosecond."""
        return (self.stamp_ns - self.stamp_ns[0]).astype(np.float64) * 1e-9


def read_mapped(bag: Path | str, jmap: JointMap, *, recover: bool = False, gap_factor: float = 3.0,
                keep_topics: Sequence[str] = ()) -> MappedRecording:
    """Read the joint states (and commands) of ``bag`` through ``jmap``; check them; find the gaps.

    ``keep_topics``: topics whose raw messages are kept in :attr:`MappedRecording.messages`
    (e.g. a recorded ground truth).

    Raises
    ------
    BagError
        Missing bag or topic (the message lists the bag's topics), a topic of the
        wrong type, undecodable messages, a joint the bag does not record,
        non-increasing stamps, no effort in the joint states with ``torque_from``
        ``effort``, a command whose length differs from the command joints.
    """
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from msg_utils import bags
    from msg_utils.batch_decode import decode_joint_states
    from msg_utils.errors import MalformedMessageError

    gap_report(np.zeros(0), gap_factor)  # validate the factor before reading
    rec = bags.read_raw(bag, None, recover=recover)
    counts = bags.topic_counts(rec.messages)
    types: dict[str, str] = {}
    for m in rec.messages:
        types.setdefault(m.topic, m.msgtype)
    for topic, want, option in ((jmap.joint_states_topic, JOINT_STATE_TYPE, "--joint-states-topic"),
                                (jmap.commands_topic, ARRAY_TYPE, "--commands-topic")):
        if topic is None:
            continue
        if not counts.get(topic):
            raise BagError(f"bag {bag} has no messages on {topic} ({option}); its topics: "
                           f"{ {t: types[t] for t in sorted(types)} }")
        if types[topic] != want:
            raise BagError(f"bag {bag}: {topic} ({option}) is {types[topic]}, expected {want}")
    js_raw = [m for m in rec.messages if m.topic == jmap.joint_states_topic]
    try:
        batch = decode_joint_states([m.data for m in js_raw])
    except MalformedMessageError as exc:
        raise BagError(f"bag {bag}: {jmap.joint_states_topic} cannot be decoded ({exc})") from exc
    unknown = [j for j in jmap.bag_joints if j not in batch.names]
    if unknown:
        raise BagError(f"bag {bag}: joint(s) {unknown} (--joints) not in {jmap.joint_states_topic}, which records "
                       f"{list(batch.names)}")
    cols = np.array([batch.names.index(j) for j in jmap.bag_joints], dtype=np.intp)
    log_ns = np.array([m.timestamp_ns for m in js_raw], dtype=np.int64)
    # header stamps as integer ns (the batch's float seconds lose ~0.2 us at today's epoch): sec, nanosec
    # are the first 8 bytes after the CDR encapsulation of every (little-endian) JointState
    sec_nsec = np.frombuffer(b"".join(m.data[4:12] for m in js_raw), dtype="<i4").reshape(-1, 2).astype(np.int64)
    stamp_ns = sec_nsec[:, 0] * 1_000_000_000 + sec_nsec[:, 1]
    stamps_from = "header"
    if not np.any(stamp_ns != 0):
        stamp_ns, stamps_from = log_ns.copy(), "log"
    d = np.diff(stamp_ns)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise BagError(f"bag {bag}: {jmap.joint_states_topic} {stamps_from} stamps do not increase at message {i}: "
                       f"{stamp_ns[i] * 1e-9:.9f} s after {stamp_ns[i - 1] * 1e-9:.9f} s ({bad.size} such)")
    if jmap.torque_from == "effort":
        first = deserialize_message(js_raw[0].data, JointState)
        if len(first.effort) == 0:
            raise BagError(f"bag {bag}: {jmap.joint_states_topic} carries no effort; take the torque from the "
                           "commands (--torque-from commands --commands-topic TOPIC)")
        effort = batch.effort[:, cols]
        n_cmd = 0
    else:
        effort, n_cmd = _command_torque(bag, rec.messages, jmap, log_ns)
    return MappedRecording(
        bag=str(bag), jmap=jmap, stamp_ns=stamp_ns, log_ns=log_ns, position=batch.position[:, cols],
        velocity=batch.velocity[:, cols], effort=effort, stamps_from=stamps_from, recorded_joints=batch.names,
        topic_counts=counts, gaps=gap_report((stamp_ns - stamp_ns[0]) * 1e-9, gap_factor), commands=n_cmd,
        messages={t: [m for m in rec.messages if m.topic == t] for t in keep_topics if t in counts},
    )


def _command_torque(bag: Path | str, messages: Sequence[Any], jmap: JointMap,
                    log_ns: NDArray[np.int64]) -> tuple[FloatArray, int]:
    """Per joint-state sample, the last command logged before it (ZOH), in the scenario's joint order."""
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    order = jmap.command_order
    raws = [m for m in messages if m.topic == jmap.commands_topic]
    values = np.empty((len(raws), len(order)))
    for k, m in enumerate(raws):
        data = np.asarray(deserialize_message(m.data, Float64MultiArray).data, dtype=float)
        if data.size != len(order):
            raise BagError(f"bag {bag}: command {k} on {jmap.commands_topic} has {data.size} values, expected "
                           f"{len(order)} for the command joints {list(order)} (--command-joints)")
        if not np.all(np.isfinite(data)):
            raise BagError(f"bag {bag}: command {k} on {jmap.commands_topic} holds NaN/Inf: {data.tolist()}")
        values[k] = data
    cmd_ns = np.array([m.timestamp_ns for m in raws], dtype=np.int64)
    cols = [order.index(j) for j in jmap.bag_joints]
    last = np.searchsorted(cmd_ns, log_ns, side="left") - 1  # last command logged strictly before the sample
    effort = np.zeros((log_ns.size, len(cols)))
    has = last >= 0
    effort[has] = values[last[has]][:, cols]
    return effort, len(raws)
