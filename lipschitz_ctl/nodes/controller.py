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

from msg_utils.conversions import JointSample, array_cdr, read_array_cdr
from msg_utils.errors import MalformedMessageError
from msg_utils.topics import ESTIMATE, JOINT_COMMANDS, OBSERVER_STATE

from ..errors import ConfigError, ValidationError
from .adapters import ARM_ESTIMATE_LABELS, ControlInputs, controller_law, make_control_law, make_observer, wiring
from .common import ParamSpec, in_range, limit_list
from .sample_consumer import SampleConsumer

CONTROLLER_PARAMS = (
    ParamSpec("law", "", "control law: '' = scenario default; megatorque: adaptive (5.79) | ideal (5.107)",
              read_only=True),
    ParamSpec("max_pending", 50, "samples waiting for their other inputs before the oldest is dropped",
              in_range(1, 10_000, integer=True)),
    ParamSpec("effort_limits", [], "saturate published efforts at these [N m] ([] = the scenario's drive limits)",
              limit_list, read_only=True, dynamic_typing=True),
)


class ControllerNode(SampleConsumer):
    """Joins its inputs by stamp and publishes one saturated command per complete sample."""

    def __init__(self, *, cfg: Mapping[str, Any] | None = None, node_name: str = "controller", **kwargs: Any) -> None:
        from std_msgs.msg import Float64MultiArray

        super().__init__(node_name, cfg=cfg, extra_params=CONTROLLER_PARAMS, **kwargs)
        self.law_name = controller_law(self.scenario, self.p["law"])
        self.wiring = wiring(self.scenario, self.cfg, law=self.law_name)
        self.law = make_control_law(self.scenario, self.cfg, self.law_name)
        limits = [float(v) for v in self.p["effort_limits"]] or list(self.wiring.effort_limits)
        if len(limits) != len(self.names):
            raise ConfigError(f"node {self.get_name()}: parameter effort_limits has {len(limits)} entries, "
                              f"the scenario has {len(self.names)} joints {list(self.names)}")
        self.limits = limits
        self.inputs = self.wiring.controller_inputs
        self.pending: dict[float, dict[str, Any]] = {}
        self.pub = self.create_publisher(Float64MultiArray, JOINT_COMMANDS, self.qos(JOINT_COMMANDS))
        self.published = 0
        self.saturated = 0
        self.incomplete = 0
        self._gates = {"estimate": self.input_gate(ESTIMATE), "observer": self.input_gate(OBSERVER_STATE)}
        self._labels: dict[str, tuple[str, ...]] = {}
        if "estimate" in self.inputs:
            self._labels["estimate"] = ARM_ESTIMATE_LABELS
            self.sub_est = self.create_subscription(
                Float64MultiArray, ESTIMATE, lambda m: self._on_array("estimate", m), self.qos(ESTIMATE), raw=True
            )
        if "observer" in self.inputs:
            self._labels["observer"] = make_observer(self.scenario, self.cfg).labels
            self.sub_obs = self.create_subscription(
                Float64MultiArray, OBSERVER_STATE, lambda m: self._on_array("observer", m), self.qos(OBSERVER_STATE),
                raw=True,
            )

    def on_new_epoch(self) -> None:
        self.law = make_control_law(self.scenario, self.cfg, self.law_name)
        self.pending.clear()
        for gate in self._gates.values():
            gate.reset()

    # ---------------------------------------------------------------------- inputs
    def on_sample(self, t: float, sample: JointSample) -> None:
        self._add(sample.stamp, "joint_states", sample)

    def _on_array(self, key: str, data: Any) -> None:  # CDR bytes (raw subscription)
        try:
            values, stamp = read_array_cdr(data, self._labels[key])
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
            t=t, dt=self.dt, joint_states=entry.get("joint_states"), estimate=entry.get("estimate"),
            observer=entry.get("observer"),
        )
        try:
            effort = self.law.compute(inputs)
        except ValidationError as exc:
            self.drops.drop("rejected_by_law", str(exc))
            return
        if not all(math.isfinite(v) for v in effort.tolist()):
            self.drops.drop("non_finite_output", f"control law returned {effort.tolist()}")
            return
        self.pub.publish(array_cdr(self.names, self.saturate(effort), stamp))
        self.published += 1
        self.step_time_max = max(self.step_time_max, time.perf_counter() - t_start)

    def health_values(self) -> dict[str, Any]:
        out = super().health_values()
        out.update(commands=self.published, saturated_commands=self.saturated, incomplete=self.incomplete,
                   pending=len(self.pending))
        return out
