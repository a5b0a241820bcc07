"""``controller_<i>``: the local controller (3.43)/(3.44) of subsystem i, one node per subsystem (Chapter 3).

Subscribes only ``/subsystem_<i>/y`` (its own output yᵢ, a labelled
``Float64MultiArray``) and publishes ``/subsystem_<i>/u`` stamped with the
sample it was computed from: uᵢ(t_k) = Kᵢx̂ᵢ(t_k), then x̂ᵢ is advanced to
t_k + dt with yᵢ and uᵢ held (:class:`~lipschitz_ctl.controllers.decentralized.LocalController`).
No subsystem's controller sees another's output — the point of decentralized
control. Health (ticks, drops, ‖x̂ᵢ‖) on ``/diagnostics``, one status per node.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from msg_utils.conversions import make_array, read_array
from msg_utils.errors import MalformedMessageError
from msg_utils.qos import topic_qos
from msg_utils.topics import DIAGNOSTICS, subsystem_input, subsystem_output

from ..controllers.decentralized import LocalController
from ..errors import ValidationError
from ..runtime.health import DropWindow, Status, worst
from .common import DropCounter, Health


def output_labels(i: int, count: int) -> tuple[str, ...]:
    """``y<i>_<j>``: output j of subsystem i (1-based)."""
    return tuple(f"y{i}_{j + 1}" for j in range(count))


def input_labels(i: int, count: int) -> tuple[str, ...]:
    """``u<i>_<j>``: input j of subsystem i (1-based)."""
    return tuple(f"u{i}_{j + 1}" for j in range(count))


class SubsystemControllerNode(Node):
    """One subsystem's observer-based controller behind its own two topics (module docstring).

    Parameters
    ----------
    index
        Subsystem number i (1-based); the node is ``controller_<i>``.
    local
        The subsystem's :class:`LocalController` (gains Kᵢ, Lᵢ and its x̂ᵢ(0)).
    dt
        Control period [s] (x̂ᵢ is advanced by it at every sample).
    mode
        ``lockstep`` or ``realtime`` (the topics' QoS).
    keep_log
        Keep x̂ᵢ before every step (what the offline loop records) in :attr:`xhat_log`.
    kwargs
        Passed to ``rclpy.node.Node`` (``context``, ``parameter_overrides``).
    """

    def __init__(self, *, index: int, local: LocalController, dt: float, mode: str = "lockstep",
                 keep_log: bool = True, diagnostics_period_s: float = 1.0, **kwargs: Any) -> None:
        super().__init__(f"controller_{int(index)}", **kwargs)
        self.index = int(index)
        self.local = local
        self.dt = float(dt)
        self.mode = mode
        self.y_labels = output_labels(self.index, local.C.shape[0])
        self.u_labels = input_labels(self.index, local.K.shape[0])
        y_topic, u_topic = subsystem_output(self.index), subsystem_input(self.index)
        self.pub = self.create_publisher(Float64MultiArray, u_topic, topic_qos(u_topic, mode))
        self.sub = self.create_subscription(Float64MultiArray, y_topic, self.on_output, topic_qos(y_topic, mode))
        self.drops = DropCounter(self.get_logger())
        self._drop_window = DropWindow()
        self.health = Health(self, self.health_values, self.health_status, period_s=diagnostics_period_s,
                             qos=topic_qos(DIAGNOSTICS, mode))
        self.keep_log = keep_log
        self.xhat_log: list[np.ndarray] = []
        self.stamps: list[float] = []
        self.published = 0
        self._last_stamp: float | None = None

    def on_output(self, msg: Any) -> None:
        """yᵢ for the sample ``stamp``: publish uᵢ = Kᵢx̂ᵢ for it and advance x̂ᵢ (3.43)/(3.44)."""
        try:
            y, stamp = read_array(msg, self.y_labels)
        except MalformedMessageError as exc:
            self.drops.drop("malformed", str(exc))
            return
        if self._last_stamp is not None and stamp <= self._last_stamp:
            self.drops.drop("out_of_order", f"y stamped {stamp:.6f} <= last {self._last_stamp:.6f}")
            return
        if self.keep_log:
            self.xhat_log.append(self.local.xhat)
            self.stamps.append(stamp)
        try:
            u = self.local.step(stamp, self.dt, y)
        except ValidationError as exc:
            self.drops.drop("invalid", str(exc))
            return
        self._last_stamp = stamp
        self.pub.publish(make_array(self.u_labels, u, stamp))
        self.published += 1

    def health_values(self) -> dict[str, Any]:
        """Numbers on /diagnostics."""
        out: dict[str, Any] = {"subsystem": self.index, "mode": self.mode, "ticks": self.published,
                               "xhat_norm": float(np.linalg.norm(self.local.xhat)), "dropped": self.drops.total}
        out.update({f"dropped.{k}": v for k, v in self.drops.counts.items()})
        return out

    def health_status(self) -> Status:
        """The drops since the last report (WARN) or OK."""
        return worst([self._drop_window.update(self.drops.counts)])

