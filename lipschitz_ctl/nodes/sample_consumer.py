"""Base of the nodes that consume ``/joint_states``: validation, ordering, staleness, run time."""

from __future__ import annotations

import time
from abc import ABCMeta, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any

from msg_utils.conversions import JointSample, read_joint_state
from msg_utils.errors import MalformedMessageError
from msg_utils.topics import JOINT_STATES

from .common import ParamSpec, RateMeter, time_of
from .suite_node import StampOrder, SuiteNode


class SampleConsumer(SuiteNode, metaclass=ABCMeta):
    """Subscribes ``/joint_states`` and hands each valid, in-order, fresh sample to :meth:`on_sample`.

    Dropped (counted, rate-limited log, never forwarded): wrong joint names or
    lengths, NaN/Inf, duplicate or out-of-order stamps, and — in real time —
    samples older than ``stale_after_s``. Run time: lockstep uses the sim-time
    stamp (snapped to k·dt); real time uses the stamp relative to the first
    valid sample.
    """

    def __init__(
        self, name: str, *, cfg: Mapping[str, Any] | None = None, extra_params: Sequence[ParamSpec] = (),
        **kwargs: Any,
    ) -> None:
        from sensor_msgs.msg import JointState

        super().__init__(name, cfg=cfg, extra_params=extra_params, **kwargs)
        self.names = self.wiring.joint_names
        self.order = StampOrder()
        self.origin: float | None = None
        self.rate = RateMeter()
        self.step_time_max = 0.0
        self.sub_state = self.create_subscription(JointState, JOINT_STATES, self._on_state, self.qos(JOINT_STATES))

    def _on_state(self, msg: Any) -> None:
        try:
            sample = read_joint_state(msg, self.names)
        except MalformedMessageError as exc:
            self.drops.drop("malformed", str(exc))
            return
        why = self.order.check(sample.stamp)
        if why:
            self.drops.drop(why, f"joint state stamped {sample.stamp:.6f} after {self.order.last:.6f}")
            return
        stale = float(self.p["stale_after_s"])
        if not self.lockstep and stale > 0:
            age = self.get_clock().now().nanoseconds * 1e-9 - sample.stamp
            if age > stale:
                self.drops.drop("stale", f"joint state {age * 1e3:.1f} ms old > {stale * 1e3:.1f} ms")
                return
        self.order.accept(sample.stamp)
        if not self.lockstep and self.origin is None:
            self.origin = sample.stamp
        self.rate.tick()
        t = time_of(sample.stamp, origin=None if self.lockstep else self.origin, dt=self.dt)
        t_start = time.perf_counter()
        self.on_sample(t, sample)
        self.step_time_max = max(self.step_time_max, time.perf_counter() - t_start)

    @abstractmethod
    def on_sample(self, t: float, sample: JointSample) -> None:
        """Handle one validated joint-state sample at scenario time ``t`` (the node's one ``step()`` call)."""

    def health_values(self) -> dict[str, Any]:
        out = super().health_values()
        out.update(input_rate_hz=self.rate.rate_hz, samples=self.rate.count, step_time_max_ms=self.step_time_max * 1e3)
        return out
