"""Base of the nodes that consume ``/joint_states``: validation, admission, the experiment's origin, health."""

from __future__ import annotations

import math
import time
from abc import ABCMeta, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any

from msg_utils.conversions import (
    JointSample,
    deserialize_joint_state,
    read_joint_state,
    read_joint_state_cdr,
    stamp_to_sec,
)
from msg_utils.errors import MalformedMessageError
from msg_utils.topics import JOINT_STATES, ORIGIN

from ..runtime.health import FrequencyStatus, Status
from ..runtime.origin import OriginTracker
from .common import ParamSpec, one_of, string_list
from .suite_node import SuiteNode, steady_now

#: Inputs count as flowing (the start-up handshake's checks slow down) while the last joint state is
#: younger than this [s] (steady clock).
FLOWING_S = 0.1

#: Parameters for a robot that is not this suite's plant (e.g. a ros2_control robot, see the README).
ROBOT_PARAMS = (
    ParamSpec("joint_names", [], "names of the scenario's joints in /joint_states, in the scenario's order "
              "([] = the scenario's own, e.g. [base, elbow]); with names set, other recorded joints are ignored",
              string_list, read_only=True, dynamic_typing=True),
    ParamSpec("origin", "plant", "plant: t0 from /plant/origin (the suite's plant); first_sample: this node "
              "fixes t0 at its first joint state and publishes it on /plant/origin (latched) for the others",
              one_of("plant", "first_sample"), read_only=True),
)


def select_joints(msg: Any, names: Sequence[str]) -> JointSample:
    """The joints ``names`` (in that order) of a JointState that records other joints too.

    Raises
    ------
    MalformedMessageError
        A joint of ``names`` missing, arrays of the wrong length, NaN/Inf in the selected joints.
    """
    import numpy as np

    recorded = list(msg.name)
    missing = [n for n in names if n not in recorded]
    if missing:
        raise MalformedMessageError(f"JointState names {recorded} lack the joints {missing}")
    idx = [recorded.index(n) for n in names]
    n = len(recorded)
    arrays = []
    for label in ("position", "velocity", "effort"):
        raw = np.asarray(getattr(msg, label), dtype=float)
        if label == "effort" and raw.size == 0:
            raw = np.zeros(n)
        if raw.shape != (n,):
            raise MalformedMessageError(f"JointState {label} has length {raw.size}, expected {n}")
        sel = raw[idx]
        if not np.all(np.isfinite(sel)):
            raise MalformedMessageError(f"JointState {label} holds NaN/Inf for {list(names)}: {sel.tolist()}")
        arrays.append(sel)
    return JointSample(tuple(names), arrays[0], arrays[1], arrays[2], stamp_to_sec(msg.header.stamp))


class SampleConsumer(SuiteNode, metaclass=ABCMeta):
    """Subscribes ``/joint_states`` and hands each valid, admitted sample to :meth:`on_sample`.

    Dropped (counted, rate-limited log, never forwarded): wrong joint names or
    lengths, NaN/Inf, stamps further ahead of the node clock than
    ``future_tolerance_s`` (they never move the ordering's reference),
    duplicate or out-of-order stamps, more than one sample per half period,
    in real time samples older than ``stale_after_s`` and samples before the
    experiment's origin is known. Skipped grid slots are counted as missing
    samples. Run time is ``stamp − t₀`` with the origin t₀ the plant publishes
    on ``/plant/origin`` (lockstep: the sim-time stamp on the grid k·dt), so a
    restarted node resumes the experiment's time; a new epoch (the plant
    restarted) resets the node's algorithms (:meth:`on_new_epoch`).
    """

    def __init__(
        self, name: str, *, cfg: Mapping[str, Any] | None = None, extra_params: Sequence[ParamSpec] = (),
        **kwargs: Any,
    ) -> None:
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Header

        super().__init__(name, cfg=cfg, extra_params=[*ROBOT_PARAMS, *extra_params], **kwargs)
        self.names = self.runtime.joint_names
        #: The scenario's joints as /joint_states names them (the robot's names, the scenario's order).
        self.state_names: tuple[str, ...] = tuple(self.p["joint_names"]) or self.names
        if len(self.state_names) != len(self.names):
            from ..errors import ConfigError

            raise ConfigError(f"node {self.get_name()}: parameter joint_names has {len(self.state_names)} entries "
                              f"{list(self.state_names)}, the scenario has {len(self.names)} joints {list(self.names)}")
        self.gate = self.input_gate(JOINT_STATES)
        self.origin = OriginTracker(lockstep=self.lockstep)
        rate = 1.0 / self.dt
        self.input_rate = FrequencyStatus(
            JOINT_STATES,
            min_hz=0.0 if self.lockstep else 0.9 * rate,
            max_hz=math.inf if self.lockstep else 1.1 * rate,
            stale_after_s=float(self.p["input_timeout_s"]), key="input_",
        )
        # everything that arrives, valid or not: more than twice the nominal rate is a flood (WARN)
        self.received = FrequencyStatus(f"{JOINT_STATES} messages (all, before validation)", min_hz=0.0,
                                        max_hz=math.inf if self.lockstep else 2.0 * rate, tolerance=0.0,
                                        stale_after_s=1e9, key="received_")
        self.step_time_max = 0.0
        self.run_time = math.nan  # t of the last sample handled
        self.first_run_time = math.nan  # ... and of the first: > 0 when the node joined a running experiment
        self.sub_origin = self.create_subscription(Header, ORIGIN, self._on_origin, self.qos(ORIGIN))
        self.pub_origin = (self.create_publisher(Header, ORIGIN, self.qos(ORIGIN))
                           if self.p["origin"] == "first_sample" and not self.lockstep else None)
        # raw: the CDR bytes, read by msg_utils.conversions.read_joint_state_cdr (no rclpy message object per sample)
        self.sub_state = self.create_subscription(JointState, JOINT_STATES, self._on_state, self.qos(JOINT_STATES),
                                                  raw=True)

    @property
    def samples(self) -> int:
        """Samples handed to :meth:`on_sample`."""
        return self.gate.admitted

    def inputs_flowing(self) -> bool:
        """A joint state arrived within the last :data:`FLOWING_S` (steady clock)."""
        last = self.received.last_event
        return last is not None and steady_now() - last < FLOWING_S

    def _on_origin(self, msg: Any) -> None:
        if self.origin.update(stamp_to_sec(msg.stamp), str(msg.frame_id)):
            self.get_logger().warning(f"new experiment epoch {msg.frame_id!r}: the plant restarted; resetting")
            self.gate.reset()
            self.on_new_epoch()

    def _on_state(self, data: bytes) -> None:
        self.received.tick(steady_now())
        try:
            if self.p["joint_names"]:  # a robot's /joint_states: the message object (select_joints by name)
                msg = deserialize_joint_state(data)
                if len(msg.name) != len(self.state_names):  # type: ignore[attr-defined]
                    sample = select_joints(msg, self.state_names)  # a robot's other joints beside ours
                else:
                    sample = read_joint_state(msg, self.state_names)
            else:
                sample = read_joint_state_cdr(data, self.state_names)
        except MalformedMessageError as exc:
            self.drops.drop("malformed", str(exc))
            return
        if self.pub_origin is not None and self.origin.origin is None:
            self._fix_origin(sample.stamp)
        t = self.origin.time_of(sample.stamp, self.dt)
        if t is None:
            self.drops.drop("no_origin", f"joint state stamped {sample.stamp:.6f} before the experiment's origin")
            return
        if not self.admit(self.gate, sample.stamp):
            return
        self.input_rate.tick(steady_now())
        self.run_time = t
        if self.first_run_time != self.first_run_time:
            self.first_run_time = t
        t_start = time.perf_counter()
        self.on_sample(t, sample)
        self.step_time_max = max(self.step_time_max, time.perf_counter() - t_start)

    def _fix_origin(self, stamp: float) -> None:
        """``origin`` first_sample: t0 = this sample's stamp, published latched for the other nodes."""
        from std_msgs.msg import Header

        from msg_utils.conversions import sec_to_stamp_fields

        from ..runtime.origin import new_epoch

        msg = Header()
        msg.stamp.sec, msg.stamp.nanosec = sec_to_stamp_fields(stamp)
        msg.frame_id = new_epoch(f"{self.scenario}/{self.get_name()}")
        self.origin.update(stamp_to_sec(msg.stamp), msg.frame_id)
        assert self.pub_origin is not None
        self.pub_origin.publish(msg)
        self.get_logger().info(f"experiment origin fixed at the first joint state: t0 = {stamp:.6f} s")

    @abstractmethod
    def on_sample(self, t: float, sample: JointSample) -> None:
        """Handle one admitted joint-state sample at run time ``t`` (the node's one ``step()`` call)."""

    def on_new_epoch(self) -> None:
        """The plant restarted (a new experiment): rebuild the node's algorithms. Subclasses override."""

    def health_values(self) -> dict[str, Any]:
        out = super().health_values()
        out.update(samples=self.gate.admitted, missing_samples=self.gate.missing,
                   largest_gap=self.gate.largest_gap, step_time_max_ms=self.step_time_max * 1e3,
                   epochs=self.origin.epochs, run_time_s=self.run_time,
                   first_run_time_s=self.first_run_time)
        return out

    def health_statuses(self) -> list[Status]:
        now = steady_now()
        flood = self.received.update(now)
        return [*super().health_statuses(), self.input_rate.update(now), *([flood] if flood.level else [])]
