"""Base of the nodes that consume ``/joint_states``: validation, admission, the experiment's origin, health."""

from __future__ import annotations

import math
import time
from abc import ABCMeta, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any

from msg_utils.conversions import JointSample, read_joint_state_cdr, stamp_to_sec
from msg_utils.errors import MalformedMessageError
from msg_utils.topics import JOINT_STATES, ORIGIN

from ..runtime.health import FrequencyStatus, Status
from ..runtime.origin import OriginTracker
from .common import ParamSpec
from .suite_node import SuiteNode, steady_now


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

        super().__init__(name, cfg=cfg, extra_params=extra_params, **kwargs)
        self.names = self.wiring.joint_names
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
        # raw: the CDR bytes, read by msg_utils.conversions.read_joint_state_cdr (no rclpy message object per sample)
        self.sub_state = self.create_subscription(JointState, JOINT_STATES, self._on_state, self.qos(JOINT_STATES),
                                                  raw=True)

    @property
    def samples(self) -> int:
        """Samples handed to :meth:`on_sample`."""
        return self.gate.admitted

    def _on_origin(self, msg: Any) -> None:
        if self.origin.update(stamp_to_sec(msg.stamp), str(msg.frame_id)):
            self.get_logger().warning(f"new experiment epoch {msg.frame_id!r}: the plant restarted; resetting")
            self.gate.reset()
            self.on_new_epoch()

    def _on_state(self, data: bytes) -> None:
        self.received.tick(steady_now())
        try:
            sample = read_joint_state_cdr(data, self.names)
        except MalformedMessageError as exc:
            self.drops.drop("malformed", str(exc))
            return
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
