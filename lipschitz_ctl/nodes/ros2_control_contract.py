"""``ros2_control_contract``: the simulated arm behind exactly the topics a ros2_control robot offers.

A stand-in for a real robot running ``controller_manager`` with
``joint_state_broadcaster`` and an effort ``forward_command_controller``
(``effort_controllers/JointGroupEffortController``), so that the suite's nodes
can be shown to drive such a robot by parameters and remaps alone:

* publishes ``/joint_states`` (``sensor_msgs/JointState``, reliable, keep last
  10 like the broadcaster's system-default QoS): the joints in the
  broadcaster's order ``state_joints`` (not necessarily the controller's), the
  names the robot's URDF gives them, position (resolver-quantized), velocity
  (the drive's), effort (the torque applied over the period just ended), the
  header stamped with the node clock at the sample;
* subscribes ``/<controller_name>/commands`` (``std_msgs/Float64MultiArray``,
  reliable, keep last 10): ``data`` = one effort per joint in the
  controller's ``joints`` order, no layout, no stamp — ros2_control's effort
  interface. A message of another length or with NaN/Inf is rejected
  (counted), as the controller does. Like ``forward_command_controller``
  the last command is held until the next one; nothing is published back.

``mode:=lockstep`` is a test mode beside the contract (same topics and messages): the node also
publishes ``/clock`` (sim time from 0) and advances one period as soon as a command arrived after
the last sample (or after ``lockstep_timeout_s``), so a closed-loop test does not depend on the
machine's load, as the suite's plant does in lockstep.

The arm is :class:`~lipschitz_ctl.models.megatorque_sim.ArmSimulator` (5.100)
with the scenario's constants (torque saturation 240 / 40 N m), stepped once
per ``1 / rate_hz`` of the steady clock with the latest command (zero before
the first), as the hardware interface's read / update / write cycle would;
periods a late timer missed are integrated at the next tick (each published).
``arm_joints`` names which robot joint is the base and which the elbow.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from rclpy.node import Node

from ..errors import ConfigError
from .common import ParamSpec, declare_validated, in_range, one_of, string_list

CONTRACT_PARAMS = (
    ParamSpec("config_file", "", "megatorque scenario YAML ('' = config/megatorque.yaml)", read_only=True),
    ParamSpec("controller_name", "effort_controller", "the forward_command_controller: commands on "
              "/<controller_name>/commands", read_only=True),
    ParamSpec("joints", ["base_joint", "elbow_joint"], "the controller's joints, in its command order",
              string_list, read_only=True),
    ParamSpec("state_joints", ["elbow_joint", "base_joint"], "joint order of /joint_states (the broadcaster's)",
              string_list, read_only=True),
    ParamSpec("arm_joints", ["base_joint", "elbow_joint"], "which joint is the base and which the elbow",
              string_list, read_only=True),
    ParamSpec("rate_hz", 500.0, "control rate [Hz]", in_range(1.0, 10_000.0), read_only=True),
    ParamSpec("start_subscribers", 0, "start once this many /joint_states subscribers and a command publisher "
              "are matched (0: at once)", in_range(0, 1000, integer=True), read_only=True),
    ParamSpec("startup_timeout_s", 30.0, "start anyway after this wall time [s]", in_range(0.0, 86_400.0),
              read_only=True),
    ParamSpec("duration_s", 0.0, "stop after this much run time [s] (0 = run until shut down)", in_range(0.0, 1e7),
              read_only=True),
    ParamSpec("max_catch_up", 50, "most missed periods integrated at one tick", in_range(1, 100_000, integer=True),
              read_only=True),
    ParamSpec("mode", "realtime", "realtime: one period per 1/rate_hz of the steady clock; lockstep (a test "
              "mode, not part of ros2_control's contract): publish /clock, advance once a command answered "
              "the last sample (or after lockstep_timeout_s)", one_of("realtime", "lockstep"), read_only=True),
    ParamSpec("lockstep_timeout_s", 0.5, "lockstep: wall time to wait for a command before advancing",
              in_range(0.0, 3600.0, lo_open=True), read_only=True),
    ParamSpec("start_delay_s", 0.0, "after the start condition, wait this long for the last DDS matches [s]",
              in_range(0.0, 3600.0), read_only=True),
)


class Ros2ControlContractNode(Node):
    """The arm simulator behind joint_state_broadcaster's and forward_command_controller's topics."""

    def __init__(self, *, cfg: Mapping[str, Any] | None = None, node_name: str = "ros2_control_contract",
                 **kwargs: Any) -> None:
        from rclpy.clock import Clock, ClockType
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        from ..config import load_scenario_config
        from ..models.megatorque_sim import ArmSimulator

        super().__init__(node_name, **kwargs)
        self.p = declare_validated(self, CONTRACT_PARAMS)
        if cfg is None:
            cfg = load_scenario_config("megatorque", config_file=self.p["config_file"] or None)
        self.joints = tuple(self.p["joints"])
        self.state_joints = tuple(self.p["state_joints"])
        arm = tuple(self.p["arm_joints"])
        for key, names in (("joints", self.joints), ("state_joints", self.state_joints)):
            if sorted(names) != sorted(arm) or len(set(names)) != len(names):
                raise ConfigError(f"node {self.get_name()}: parameter {key} {list(names)} must name each of the "
                                  f"arm's joints {list(arm)} once")
        self._cmd_to_arm = [self.joints.index(j) for j in arm]  # arm index -> command element
        self._arm_of_state = [arm.index(j) for j in self.state_joints]  # state element -> arm index
        self.sim = ArmSimulator.from_config(cfg)
        self.dt = 1.0 / float(self.p["rate_hz"])
        self.command_topic = f"/{self.p['controller_name']}/commands"
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(JointState, "/joint_states", qos)
        self.sub = self.create_subscription(Float64MultiArray, self.command_topic, self._on_command, qos)
        self._msg_type = JointState
        self.lockstep = self.p["mode"] == "lockstep"
        self.timeouts = 0
        self._answered = False  # lockstep: a command arrived since the last sample
        self._published_at = 0.0
        self._ready_at: float | None = None
        if self.lockstep:
            from rosgraph_msgs.msg import Clock as ClockMsg

            self._clock_msg = ClockMsg
            self.pub_clock = self.create_publisher(ClockMsg, "/clock", qos)
        self.command = np.zeros(2)  # arm order
        self.commands = 0
        self.rejected = 0
        self.k = 0
        self.caught_up = 0
        self.finished = False
        self._t0: float | None = None  # steady clock at sample 0
        self._stamp0 = 0  # node clock [ns] at sample 0
        self._created = time.monotonic()
        self._last_warn = -math.inf
        period = 0.0005 if self.lockstep else self.dt
        self.timer = self.create_timer(period, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ------------------------------------------------------------------ commands
    def _on_command(self, msg: Any) -> None:
        data = np.asarray(msg.data, dtype=float)
        if data.shape != (len(self.joints),) or not np.all(np.isfinite(data)):
            self.rejected += 1
            now = time.monotonic()
            if now - self._last_warn > 1.0:
                self._last_warn = now
                self.get_logger().warning(
                    f"rejected command on {self.command_topic} ({self.rejected} so far): {data.size} values "
                    f"{data.tolist()[:6]}, expected {len(self.joints)} finite efforts for {list(self.joints)}")
            return
        self.command = data[self._cmd_to_arm]
        self.commands += 1
        self._answered = True

    # ---------------------------------------------------------------------- loop
    def _ready(self) -> bool:
        now = time.monotonic()
        if self._ready_at is None:
            need = int(self.p["start_subscribers"])
            if not need or (self.pub.get_subscription_count() >= need and self.sub.get_publisher_count() >= 1):
                self._ready_at = now
            elif now - self._created > float(self.p["startup_timeout_s"]):
                self.get_logger().warning("start-up timeout: starting without the expected subscribers")
                self._ready_at = now
            else:
                return False
        return now - self._ready_at >= float(self.p["start_delay_s"])

    def _tick(self) -> None:
        if self.finished:
            return
        if self.lockstep:
            self._lockstep_tick()
            return
        now = time.monotonic()
        if self._t0 is None:
            if not self._ready():
                return
            self._t0 = now
            self._stamp0 = self.get_clock().now().nanoseconds
            self.get_logger().info(f"started: {list(self.state_joints)} on /joint_states, efforts for "
                                   f"{list(self.joints)} on {self.command_topic}")
        due = min(int((now - self._t0) / self.dt) + 1, self.k + int(self.p["max_catch_up"]))
        if due > self.k + 1:
            self.caught_up += due - self.k - 1
        while self.k < due:
            if self.k:
                self.sim.step(self.command, self.dt)
            self._publish()
            self.k += 1
            duration = float(self.p["duration_s"])
            if duration and self.k * self.dt >= duration:
                self.finished = True
                self.get_logger().info(f"run of {self.k} samples done ({self.caught_up} periods caught up late)")
                return

    def _lockstep_tick(self) -> None:
        """Lockstep: sample 0 once ready; then the next period as soon as a command answered the last sample."""
        now = time.monotonic()
        if self._t0 is None:
            if not self._ready():
                return
            self._t0 = now
            self._stamp0 = 0
            self.get_logger().info(f"started (lockstep, /clock from 0): {list(self.state_joints)} on /joint_states, "
                                   f"efforts for {list(self.joints)} on {self.command_topic}")
        elif not self._answered:
            if now - self._published_at < float(self.p["lockstep_timeout_s"]):
                return
            self.timeouts += 1
        if self.k:
            self.sim.step(self.command, self.dt)
        self._answered = False
        clock = self._clock_msg()
        clock.clock.sec, clock.clock.nanosec = divmod(round(self.k * self.dt * 1e9), 1_000_000_000)
        self.pub_clock.publish(clock)
        self._publish()
        self._published_at = time.monotonic()
        self.k += 1
        duration = float(self.p["duration_s"])
        if duration and self.k * self.dt >= duration:
            self.finished = True
            self.get_logger().info(f"run of {self.k} samples done ({self.timeouts} lockstep timeouts)")

    def _publish(self) -> None:
        q, v = self.sim.measure()
        tau = self.sim.truth()["tau_applied"]
        msg = self._msg_type()
        ns = self._stamp0 + round(self.k * self.dt * 1e9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        msg.name = list(self.state_joints)
        msg.position = [float(q[i]) for i in self._arm_of_state]
        msg.velocity = [float(v[i]) for i in self._arm_of_state]
        msg.effort = [float(tau[i]) for i in self._arm_of_state]
        self.pub.publish(msg)

