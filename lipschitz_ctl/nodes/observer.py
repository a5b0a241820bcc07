"""The ``observer`` node: the scenario's state observer on every joint state.

Megatorque: joint velocities from the model-based observer
(:mod:`lipschitz_ctl.estimation.joint_velocity_observer`), better than the
drive's differentiated resolver signal. Flexible link: the Lipschitz
observer (2.50), x̂ = [θ̂_m, ω̂_m, θ̂_l, ω̂_l]. Published on ``/observer/state``
(labelled, stamped with the sample it belongs to).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from msg_utils.conversions import JointSample
from msg_utils.topics import OBSERVER_STATE

from ..errors import ValidationError
from ..runtime.ring import RingTable
from .common import ParamSpec, in_range
from .sample_consumer import SampleConsumer

OBSERVER_PARAMS = (
    ParamSpec("velocity_bandwidth", 60.0, "arm: corrector bandwidth of the velocity observer [rad/s]",
              in_range(0.0, 10_000.0, lo_open=True), read_only=True),
    ParamSpec("use_model", True, "arm: predict with the arm model (else constant velocity)", read_only=True),
    ParamSpec("max_gap_periods", 50, "across a longer gap between samples the observer re-anchors on the "
              "measurement instead of integrating (counted as a reset)",
                        in_range(1, 1_000_000, integer=True), read_only=True),
)


class ObserverNode(SampleConsumer):
    """Runs the scenario's observer ``update()`` once per joint state.

    ``keep_log`` keeps the last ``log_capacity`` published states (the in-process harness reads them).
    """

    def __init__(self, *, cfg: Mapping[str, Any] | None = None, node_name: str = "observer",
                 keep_log: bool = False, log_capacity: int = 60_000, **kwargs: Any) -> None:
        from std_msgs.msg import Float64MultiArray

        super().__init__(node_name, cfg=cfg, extra_params=OBSERVER_PARAMS, **kwargs)
        self.observer: Any = self._make()
        self.pub = self.create_publisher(Float64MultiArray, OBSERVER_STATE, self.qos(OBSERVER_STATE))
        self.published = 0
        self.keep_log = keep_log
        self.layout = self.observer.layout
        self.history = RingTable([("stamp", 1), ("values", len(self.layout))], max(1, log_capacity))
        self.resets_before = 0

    def _make(self) -> Any:
        return self.setup.observer(self.p)

    def on_new_epoch(self) -> None:
        self.resets_before += int(getattr(self.observer, "resets", 0))
        self.observer = self._make()

    def on_sample(self, t: float, sample: JointSample) -> None:
        try:
            values = self.observer.update(t, self.dt, sample)
        except ValidationError as exc:
            self.drops.drop("rejected_by_observer", str(exc))
            return
        if self.pub.get_subscription_count():  # lazy publisher: volatile topic, nobody matched -> nothing lost
            self.pub.publish(self.layout.encode_cdr(values, sample.stamp))
            self.published += 1
        if self.keep_log:
            self.history.append([sample.stamp, *values.tolist()])

    def health_values(self) -> dict[str, Any]:
        out = super().health_values()
        out.update(observer_resets=self.resets_before + int(getattr(self.observer, "resets", 0)))
        return out
