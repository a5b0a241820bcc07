"""The ``estimator`` node: the adaptive estimator of Ch. 5 on every joint state.

Publishes ``/estimator/estimate``: θ̂ = [I0, I1, d0, d1, f_v, f_c] (5.93), the
current θ̂*(t) = [Î, d̂, f̂_v, f̂_c] (5.80), φ̂*(t) (5.81), the window start t0
and whether the window was reset (5.96) at this sample, labelled, with the
sample's stamp.

Parameter ``method``: ``adaptive`` (default, the above) or ``ls`` / ``gradient`` - identification
by the modified least squares (5.50)-(5.53) or gradient (5.69) on the filtered base-link model
(:mod:`lipschitz_ctl.estimation.base_link_identification`), published in the same layout.

The adaptive estimator also subscribes ``/joint_commands``: (5.93) assumes the law acts, so it
pauses on samples whose applied base effort was not the controller's command (the plant held,
ramped, blended or cut it; :class:`~lipschitz_ctl.runtime.closed_loop.ClosedLoopJudge`).
Parameter ``freeze_when_open_loop`` (default true) turns this off; so do commands without the
suite's stamp (``command_format: ros2_control``), with a warning.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from msg_utils.codec import Layout
from msg_utils.conversions import JointSample
from msg_utils.errors import MalformedMessageError
from msg_utils.topics import ESTIMATE, JOINT_COMMANDS

from ..errors import ConfigError, ValidationError
from ..runtime.closed_loop import ClosedLoopJudge
from ..runtime.ring import RingTable
from .common import ParamSpec
from .sample_consumer import SampleConsumer

ESTIMATOR_PARAMS = (
    ParamSpec("method", "", "estimator of the scenario's runtime ('' = its first); megatorque: adaptive (5.93) | "
              "ls (5.50)-(5.53) | gradient (5.69) identification", read_only=True),
    ParamSpec("freeze_when_open_loop", True, "pause the adaptation on samples whose applied effort was not the "
              "controller's command (held, ramped, blended or cut by the plant)", read_only=True),
)


class EstimatorNode(SampleConsumer):
    """Runs the scenario's estimator ``update()`` once per joint state.

    ``keep_log`` keeps the last ``log_capacity`` published estimates (the in-process harness reads them).
    """

    def __init__(self, *, cfg: Mapping[str, Any] | None = None, node_name: str = "estimator",
                 keep_log: bool = False, log_capacity: int = 60_000, **kwargs: Any) -> None:
        from std_msgs.msg import Float64MultiArray

        super().__init__(node_name, cfg=cfg, extra_params=ESTIMATOR_PARAMS, **kwargs)
        try:
            self.method = self.runtime.estimator_method(str(self.p["method"]))
        except ConfigError as exc:
            raise ConfigError(f"node {self.get_name()}: parameter method: {exc}") from None
        self.estimator = self._make()
        self.pub = self.create_publisher(Float64MultiArray, ESTIMATE, self.qos(ESTIMATE))
        self.published = 0
        self.keep_log = keep_log
        self.layout = self.estimator.layout
        self.history = RingTable([("stamp", 1), ("values", len(self.layout))], max(1, log_capacity))
        self.rejected = 0
        self.judge: ClosedLoopJudge | None = None
        self._judged_first = False
        if bool(self.p["freeze_when_open_loop"]) and hasattr(self.estimator, "open_loop"):
            self.judge = ClosedLoopJudge(self.dt, joint=int(getattr(self.estimator, "law_joint", 0)))
            self._command_layout = Layout("joint command", self.names)
            self.sub_cmd = self.create_subscription(
                Float64MultiArray, JOINT_COMMANDS, self._on_command, self.qos(JOINT_COMMANDS), raw=True
            )

    def _make(self) -> Any:
        return self.setup.estimator(self.method, self.p)

    def on_new_epoch(self) -> None:
        self.estimator = self._make()
        self._judged_first = False
        if self.judge is not None:
            self.judge.reset()

    def _on_command(self, data: Any) -> None:  # CDR bytes (raw subscription)
        judge = self.judge
        if judge is None:
            return
        try:
            values, stamp = self._command_layout.decode_cdr(data)
        except MalformedMessageError as exc:
            self.get_logger().warning(f"{JOINT_COMMANDS} without the suite's labels and stamp ({exc}): the "
                                      "adaptation can no longer tell an open loop; freeze_when_open_loop off")
            self.judge = None
            self.destroy_subscription(self.sub_cmd)
            return
        judge.command(stamp, values)

    def on_sample(self, t: float, sample: JointSample) -> None:
        if self.judge is not None:
            self.estimator.open_loop = not self.judge.sample(sample.stamp, sample.effort, first=not self._judged_first)
            self._judged_first = True
        try:
            values = self.estimator.update(t, self.dt, sample)
        except ValidationError as exc:
            self.rejected += 1
            self.drops.drop("rejected_by_estimator", str(exc))
            return
        if self.pub.get_subscription_count():  # lazy publisher: volatile topic, nobody matched -> nothing lost
            self.pub.publish(self.layout.encode_cdr(values, sample.stamp))
            self.published += 1
        if self.keep_log:
            self.history.append([sample.stamp, *values.tolist()])

    def health_values(self) -> dict[str, Any]:
        out = super().health_values()
        if self.judge is not None:
            out.update(open_loop_samples=self.judge.open_samples,
                       adaptation_paused=int(getattr(self.estimator, "paused", 0)))
        return out
