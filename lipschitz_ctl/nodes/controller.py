"""The ``controller`` node: the scenario's control law, publishing ``/joint_commands``.

Megatorque: τ₁ from the adaptive law (5.79) + (5.97) with the estimator's
θ̂*(t), φ̂*(t) (or the ideal law (5.107) + (5.109)), τ₂ from the elbow's
torque schedule. Flexible link: u = −K x̂ (2.37) with x̂ from the observer
node. Inputs are joined by stamp: the command for sample k is computed once
every input stamped t_k has arrived (joint state, estimate and/or observer
state) and carries that stamp, so the plant can match it to its tick. Every
input passes the same admission as the joint states (future bound, order, at
most one per period). The command is saturated at ``effort_limits`` (default:
the scenario's drive limits) before it is published — a saturated command is
counted, an unbounded one never leaves the node.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from msg_utils.codec import Layout
from msg_utils.conversions import JointSample
from msg_utils.errors import MalformedMessageError
from msg_utils.topics import ESTIMATE, JOINT_COMMANDS, OBSERVER_STATE

from ..errors import ConfigError, ValidationError
from ..runtime.ticks import ControlInputs
from .common import ParamSpec, in_range, limit_list, one_of, string_list
from .sample_consumer import SampleConsumer

CONTROLLER_PARAMS = (
    ParamSpec("law", "", "control law: '' = scenario default; megatorque: adaptive (5.79) | ideal (5.107)",
              read_only=True),
    ParamSpec("max_pending", 50, "samples waiting for their other inputs before the oldest is dropped",
              in_range(1, 10_000, integer=True)),
    ParamSpec("effort_limits", [], "saturate published efforts at these [N m] ([] = the scenario's drive limits)",
              limit_list, read_only=True, dynamic_typing=True),
    ParamSpec("command_format", "labelled", "labelled: the suite's Float64MultiArray (labels + stamp); "
              "ros2_control: forward_command_controller's (data only, in command_joints order)",
              one_of("labelled", "ros2_control"), read_only=True),
    ParamSpec("command_joints", [], "ros2_control: the controller's joint order (names as in joint_names; "
              "[] = joint_names)", string_list, read_only=True, dynamic_typing=True),
)


class ControllerNode(SampleConsumer):
    """Joins its inputs by stamp and publishes one saturated command per complete sample."""

    def __init__(self, *, cfg: Mapping[str, Any] | None = None, node_name: str = "controller", **kwargs: Any) -> None:
        from std_msgs.msg import Float64MultiArray

        super().__init__(node_name, cfg=cfg, extra_params=CONTROLLER_PARAMS, **kwargs)
        try:
            self.law_name = self.runtime.law_name(str(self.p["law"]))
        except ConfigError as exc:
            raise ConfigError(f"node {self.get_name()}: parameter law: {exc}") from None
        self.law = self.setup.law(self.law_name)
        limits = [float(v) for v in self.p["effort_limits"]] or list(self.setup.effort_limits)
        if len(limits) != len(self.names):
            raise ConfigError(f"node {self.get_name()}: parameter effort_limits has {len(limits)} entries, "
                              f"the scenario has {len(self.names)} joints {list(self.names)}")
        self.limits = limits
        self.command_order = self._command_order()
        self.inputs = self.runtime.controller_inputs(self.law_name)
        self.pending: dict[float, dict[str, Any]] = {}
        self.command_layout = Layout("joint command", self.names)
        self.pub = self.create_publisher(Float64MultiArray, JOINT_COMMANDS, self.qos(JOINT_COMMANDS))
        self.published = 0
        self.saturated = 0
        self.incomplete = 0
        self._gates = {"estimate": self.input_gate(ESTIMATE), "observer": self.input_gate(OBSERVER_STATE)}
        self._layouts: dict[str, Layout] = {}
        if "estimate" in self.inputs:
            layout = self.setup.estimate_layout
            if layout is None:
                raise ConfigError(f"scenario {self.scenario!r}: law {self.law_name!r} needs an estimate the "
                                  "runtime does not declare")
            self._layouts["estimate"] = layout
            self.sub_est = self.create_subscription(
                Float64MultiArray, ESTIMATE, lambda m: self._on_array("estimate", m), self.qos(ESTIMATE), raw=True
            )
        if "observer" in self.inputs:
            assert self.runtime.observer_layout is not None  # ScenarioRuntime checks a law's inputs exist
            self._layouts["observer"] = self.runtime.observer_layout
            self.sub_obs = self.create_subscription(
                Float64MultiArray, OBSERVER_STATE, lambda m: self._on_array("observer", m), self.qos(OBSERVER_STATE),
                raw=True,
            )

    def _command_order(self) -> list[int] | None:
        """ros2_control: scenario joint index of each command element (None: labelled commands)."""
        if self.p["command_format"] != "ros2_control":
            return None
        joints = tuple(self.p["command_joints"]) or self.state_names
        if sorted(joints) != sorted(self.state_names):
            raise ConfigError(f"node {self.get_name()}: parameter command_joints {list(joints)} must order exactly "
                              f"the joints {list(self.state_names)} (joint_names)")
        return [self.state_names.index(j) for j in joints]

    def command_message(self, effort: list[float], stamp: float) -> Any:
        """The command as published: labelled + stamp, or ros2_control's bare data in the controller's order."""
        if self.command_order is None:
            return self.command_layout.encode(effort, stamp)
        from std_msgs.msg import Float64MultiArray

        msg = Float64MultiArray()
        msg.data = [effort[i] for i in self.command_order]
        return msg

    def command_wire(self, effort: list[float], stamp: float) -> Any:
        """What :meth:`command_message` publishes, labelled commands as their CDR bytes
        (:meth:`Layout.encode_cdr`: the same labels, dims, data and stamp element)."""
        if self.command_order is None:
            return self.command_layout.encode_cdr(effort, stamp)
        return self.command_message(effort, stamp)

    def on_new_epoch(self) -> None:
        self.law = self.setup.law(self.law_name)
        self.pending.clear()
        for gate in self._gates.values():
            gate.reset()

    # ---------------------------------------------------------------------- inputs
    def on_sample(self, t: float, sample: JointSample) -> None:
        self._add(sample.stamp, "joint_states", sample)

    def _on_array(self, key: str, data: Any) -> None:  # CDR bytes (raw subscription)
        try:
            values, stamp = self._layouts[key].decode_cdr(data)  # by name (msg_utils.codec)
        except MalformedMessageError as exc:
            self.drops.drop(f"malformed_{key}", str(exc))
            return
        if not self.admit(self._gates[key], stamp):
            return
        self._add(stamp, key, values)

    def _add(self, stamp: float, key: str, value: Any) -> None:
        if key == "joint_states" and "joint_states" not in self.inputs:
            return
        entry = self.pending.setdefault(stamp, {})
        entry[key] = value
        if all(k in entry for k in self.inputs):
            self._compute(stamp, entry)
            for s in [s for s in self.pending if s <= stamp]:
                if s < stamp:
                    self.incomplete += 1
                del self.pending[s]
        elif len(self.pending) > int(self.p["max_pending"]):
            oldest = min(self.pending)
            del self.pending[oldest]
            self.incomplete += 1
            self.drops.drop("incomplete", f"inputs for {oldest:.6f} never completed")

    # ----------------------------------------------------------------------- output
    def saturate(self, effort: np.ndarray) -> list[float]:
        """``effort`` clipped at the limits (counted when it had to be)."""
        out = []
        hit = False
        for v, lim in zip(effort.tolist(), self.limits):
            if v > lim:
                v, hit = lim, True
            elif v < -lim:
                v, hit = -lim, True
            out.append(v)
        if hit:
            self.saturated += 1
        return out

    def _compute(self, stamp: float, entry: Mapping[str, Any]) -> None:
        t_start = time.perf_counter()
        t = self.origin.time_of(stamp, self.dt)
        if t is None:
            self.drops.drop("no_origin", f"inputs stamped {stamp:.6f} before the experiment's origin")
            return
        inputs = ControlInputs(
            joint_states=entry.get("joint_states"), estimate=entry.get("estimate"), observer=entry.get("observer"),
        )
        try:
            effort = self.law.update(t, self.dt, inputs)
        except ValidationError as exc:
            self.drops.drop("rejected_by_law", str(exc))
            return
        if not all(math.isfinite(v) for v in effort.tolist()):
            self.drops.drop("non_finite_output", f"control law returned {effort.tolist()}")
            return
        self.pub.publish(self.command_wire(self.saturate(effort), stamp))
        self.published += 1
        self.step_time_max = max(self.step_time_max, time.perf_counter() - t_start)

    def health_values(self) -> dict[str, Any]:
        out = super().health_values()
        out.update(commands=self.published, saturated_commands=self.saturated, incomplete=self.incomplete,
                   pending=len(self.pending))
        return out
