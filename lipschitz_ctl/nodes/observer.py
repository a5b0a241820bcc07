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

from msg_utils.conversions import JointSample, make_array
from msg_utils.topics import OBSERVER_STATE

from ..errors import ValidationError
from .adapters import MEGATORQUE, make_observer
from .common import ParamSpec, positive_number
from .sample_consumer import SampleConsumer

OBSERVER_PARAMS = (
    ParamSpec("velocity_bandwidth", 60.0, "arm: corrector bandwidth of the velocity observer [rad/s]",
              positive_number, read_only=True),
    ParamSpec("use_model", True, "arm: predict with the arm model (else constant velocity)", read_only=True),
)


class ObserverNode(SampleConsumer):
    """Runs the scenario's observer ``step()`` once per joint state."""

    def __init__(self, *, cfg: Mapping[str, Any] | None = None, node_name: str = "observer",
                 keep_log: bool = False, **kwargs: Any) -> None:
        from std_msgs.msg import Float64MultiArray

        super().__init__(node_name, cfg=cfg, extra_params=OBSERVER_PARAMS, **kwargs)
        if self.scenario == MEGATORQUE:
            from ..estimation.joint_velocity_observer import JointVelocityObserver
            from .adapters import ArmVelocityObserver

            self.observer: Any = ArmVelocityObserver(
                JointVelocityObserver.from_config(
                    self.cfg, bandwidth=float(self.p["velocity_bandwidth"]), use_model=bool(self.p["use_model"])
                )
            )
        else:
            self.observer = make_observer(self.scenario, self.cfg)
        self.pub = self.create_publisher(Float64MultiArray, OBSERVER_STATE, self.qos(OBSERVER_STATE))
        self.published = 0
        self.keep_log = keep_log
        self.history: list[tuple[float, Any]] = []  # (stamp, values) when keep_log (harness runs)

    def on_sample(self, t: float, sample: JointSample) -> None:
        try:
            values = self.observer.step(t, self.dt, sample)
        except ValidationError as exc:
            self.drops.drop("rejected_by_observer", str(exc))
            return
        self.pub.publish(make_array(self.observer.labels, values, sample.stamp))
        self.published += 1
        if self.keep_log:
            self.history.append((sample.stamp, values))
