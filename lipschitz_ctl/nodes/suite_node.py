"""``SuiteNode``: the rclpy ``Node`` base of the plant, observer, estimator and controller.

Declares the parameters every node shares (scenario, config file, mode,
diagnostics period, QoS depth, input bounds), loads the scenario configuration
once, and owns the drop counter and the ``/diagnostics`` publisher, whose level
is judged afresh at every publication (:mod:`lipschitz_ctl.runtime.health`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

from rclpy.node import Node

from msg_utils.qos import topic_qos
from msg_utils.topics import DIAGNOSTICS

from ..config import load_scenario_config
from ..errors import ConfigError
from ..runtime.admission import AdmissionPolicy, InputGate
from ..runtime.health import DropWindow, Status, worst
from ..runtime.registry import get_runtime, runtime_names
from ..runtime.spec import RuntimeSetup, ScenarioRuntime
from .common import (
    DropCounter,
    Health,
    ParamSpec,
    declare_validated,
    in_range,
    nanoseconds_reader,
    one_of,
)
from .readiness import MatchReporter

COMMON_PARAMS = (
    ParamSpec("scenario", "megatorque", "thesis example to run", one_of(*runtime_names()), read_only=True),
    ParamSpec("config_file", "", "scenario YAML ('' = config/<scenario>.yaml)", read_only=True),
    ParamSpec("mode", "realtime", "realtime (wall clock) or lockstep (plant owns /clock)",
              one_of("realtime", "lockstep"), read_only=True),
    ParamSpec("diagnostics_period_s", 1.0, "period of /diagnostics [s] (steady clock)",
              in_range(0.0, 3600.0, lo_open=True)),
    ParamSpec("qos_depth", 20, "history depth of per-tick topics", in_range(1, 10_000, integer=True), read_only=True),
    ParamSpec("stale_after_s", 0.1, "real time: drop input older than this [s] (0 = never)", in_range(0.0, 60.0)),
    ParamSpec("future_tolerance_s", 0.05, "drop input stamped further ahead of the node clock than this [s]",
              in_range(0.0, 60.0, lo_open=True), read_only=True),
    ParamSpec("input_timeout_s", 0.5, "health is STALE after this long without input [s] (steady clock)",
              in_range(0.0, 3600.0, lo_open=True)),
)


def steady_now() -> float:
    """Steady-clock seconds (health, staleness: never the sim-time clock, which stops with the plant)."""
    return time.monotonic()


class SuiteNode(Node):
    """Common base of the suite's nodes.

    Parameters
    ----------
    name
        Node name.
    cfg
        The scenario mapping; None loads ``config_file`` or ``config/<scenario>.yaml``
        (what a node started by ``ros2 run`` does).
    setup
        The scenario's runtime bound to ``cfg`` (:class:`~lipschitz_ctl.runtime.spec.RuntimeSetup`);
        the in-process harness passes one to every node so the design is computed once per run.
        None: looked up by the ``scenario`` parameter (:mod:`lipschitz_ctl.runtime.registry`).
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
        setup: RuntimeSetup | None = None,
        extra_params: Sequence[ParamSpec] = (),
        **kwargs: Any,
    ) -> None:
        super().__init__(name, **kwargs)
        self.p = declare_validated(self, [*COMMON_PARAMS, *extra_params])
        self.scenario: str = self.p["scenario"]
        if setup is None:
            if cfg is None:
                cfg = load_scenario_config(self.scenario, config_file=self.p["config_file"] or None)
            setup = get_runtime(self.scenario).setup(cfg)
        elif setup.runtime.name != self.scenario:
            raise ConfigError(f"node {name}: parameter scenario is {self.scenario!r}, its runtime setup is for "
                              f"{setup.runtime.name!r}")
        self.setup: RuntimeSetup = setup
        self.runtime: ScenarioRuntime = setup.runtime
        self.cfg: Mapping[str, Any] = setup.cfg
        self.mode: str = self.p["mode"]
        self.dt = setup.period
        self.drops = DropCounter(self.get_logger())
        self._drop_window = DropWindow()
        self.health = Health(
            self, self.health_values, self.health_status, period_s=float(self.p["diagnostics_period_s"]),
            qos=topic_qos(DIAGNOSTICS, self.mode),
        )
        self.matches = MatchReporter(self, running=self.inputs_flowing)
        self._now_ns = nanoseconds_reader(self.get_clock())

    def inputs_flowing(self) -> bool:
        """Whether the node's per-tick inputs are arriving (a run is on); subclasses say how they know."""
        return False

    def qos(self, topic: str) -> Any:
        """The QoS of ``topic`` in this run's mode."""
        return topic_qos(topic, self.mode, depth=int(self.p["qos_depth"]))

    @property
    def lockstep(self) -> bool:
        return self.mode == "lockstep"

    def clock_now(self) -> float:
        """The node clock [s] (sim time in lockstep)."""
        return self._now_ns() * 1e-9

    def input_gate(self, topic: str) -> InputGate:
        """An :class:`InputGate` for a per-tick input: future bound always, age bound in real time only,
        at most one sample per half period."""
        policy = AdmissionPolicy(
            period=self.dt,
            future_tolerance=float(self.p["future_tolerance_s"]),
            stale_after=0.0 if self.lockstep else float(self.p["stale_after_s"]),
            min_spacing=0.5 * self.dt,
        )
        return InputGate(topic, policy)

    def admit(self, gate: InputGate, stamp: float) -> bool:
        """Admit ``stamp`` through ``gate`` against the node clock; count and log a refusal."""
        why = gate.admit(stamp, self.clock_now())
        if why is None:
            return True
        self.drops.drop(why if gate.topic == "/joint_states" else f"{why}_{gate.topic.rsplit('/', 1)[-1]}",
                        gate.detail)
        return False

    def health_values(self) -> dict[str, Any]:
        """Numbers published on /diagnostics (subclasses extend)."""
        out: dict[str, Any] = {"mode": self.mode, "scenario": self.scenario, "dropped": self.drops.total}
        out.update({f"dropped.{k}": v for k, v in self.drops.counts.items()})
        return out

    def health_statuses(self) -> list[Status]:
        """The components of this node's health (subclasses extend); the worst one is published."""
        return [self._drop_window.update(self.drops.counts)]

    def health_status(self) -> Status:
        return worst(self.health_statuses())

    def health_level(self) -> tuple[int, str]:
        """(level, message) as published now."""
        st = self.health_status()
        return st.level, st.message
