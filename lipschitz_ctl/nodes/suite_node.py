"""``SuiteNode``: the rclpy ``Node`` base of the plant, observer, estimator and controller.

Declares the parameters every node shares (scenario, config file, mode,
diagnostics period, QoS depth, staleness), loads the scenario configuration
once, and owns the drop counter and the ``/diagnostics`` publisher.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from rclpy.node import Node

from msg_utils.qos import topic_qos
from msg_utils.topics import DIAGNOSTICS

from ..config import load_scenario_config
from .adapters import SCENARIOS, ScenarioWiring, wiring
from .common import (
    DropCounter,
    Health,
    ParamSpec,
    declare_validated,
    non_negative_number,
    one_of,
    positive_int,
    positive_number,
)

COMMON_PARAMS = (
    ParamSpec("scenario", "megatorque", "thesis example to run", one_of(*SCENARIOS), read_only=True),
    ParamSpec("config_file", "", "scenario YAML ('' = config/<scenario>.yaml)", read_only=True),
    ParamSpec("mode", "realtime", "realtime (wall clock) or lockstep (plant owns /clock)",
              one_of("realtime", "lockstep"), read_only=True),
    ParamSpec("diagnostics_period_s", 1.0, "period of /diagnostics [s] (node clock)", positive_number),
    ParamSpec("qos_depth", 20, "history depth of per-tick topics", positive_int, read_only=True),
    ParamSpec("stale_after_s", 0.1, "real time: drop input older than this [s] (0 = never)", non_negative_number),
)


class SuiteNode(Node):
    """Common base of the suite's nodes.

    Parameters
    ----------
    name
        Node name.
    cfg
        The scenario mapping; None loads ``config_file`` or ``config/<scenario>.yaml``
        (what a node started by ``ros2 run`` does).
    extra_params
        The node's own :class:`ParamSpec` list.
    kwargs
        Passed to ``rclpy.node.Node`` (``context``, ``parameter_overrides``, ...).
    """

    def __init__(
        self,
        name: str,
        *,
        cfg: Mapping[str, Any] | None = None,
        extra_params: Sequence[ParamSpec] = (),
        **kwargs: Any,
    ) -> None:
        super().__init__(name, **kwargs)
        self.p = declare_validated(self, [*COMMON_PARAMS, *extra_params])
        if cfg is None:
            cfg = load_scenario_config(self.p["scenario"], config_file=self.p["config_file"] or None)
        self.cfg: Mapping[str, Any] = cfg
        self.scenario: str = self.p["scenario"]
        self.mode: str = self.p["mode"]
        self.wiring: ScenarioWiring = wiring(self.scenario, cfg)
        self.dt = self.wiring.dt
        self.drops = DropCounter(self.get_logger())
        self.health = Health(
            self, self.health_values, self.health_level, period_s=float(self.p["diagnostics_period_s"]),
            qos=topic_qos(DIAGNOSTICS, self.mode),
        )

    def qos(self, topic: str) -> Any:
        """The QoS of ``topic`` in this run's mode."""
        return topic_qos(topic, self.mode, depth=int(self.p["qos_depth"]))

    @property
    def lockstep(self) -> bool:
        return self.mode == "lockstep"

    def health_values(self) -> dict[str, Any]:
        """Numbers published on /diagnostics (subclasses extend)."""
        out: dict[str, Any] = {"mode": self.mode, "scenario": self.scenario, "dropped": self.drops.total}
        out.update({f"dropped.{k}": v for k, v in self.drops.counts.items()})
        return out

    def health_level(self) -> tuple[int, str]:
        return (1, f"{self.drops.total} inputs dropped") if self.drops.total else (0, "ok")


class StampOrder:
    """Accepts strictly increasing stamps; classifies the rest as duplicate/out-of-order."""

    def __init__(self) -> None:
        self.last: float | None = None

    def check(self, stamp: float) -> str | None:
        if self.last is None or stamp > self.last:
            return None
        return "duplicate" if stamp == self.last else "out_of_order"

    def accept(self, stamp: float) -> None:
        self.last = stamp
