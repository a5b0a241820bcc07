"""The ``plant`` node: owns a JointDriver, publishes joint states, applies commands, runs the watchdog.

Topics
------
publishes ``/joint_states`` (``sensor_msgs/JointState``: names, resolver-quantized
position, drive velocity, applied effort; stamp = sampling time from the node
clock), ``/plant/ground_truth`` (labelled Float64MultiArray, simulation only),
``/clock`` (lockstep only) and ``/diagnostics``; subscribes ``/joint_commands``
(labelled Float64MultiArray, efforts in joint-name order + ``stamp``).

Modes
-----
*realtime*: a wall-clock timer at ``rate_hz``; each tick integrates the
driver over the period just ended with the command received for the previous
sample (ZOH), reads it and publishes. *lockstep*: the plant owns the clock:
it publishes ``/clock`` and the sample of step k, then advances one period as
soon as the command stamped t_k arrives (or after ``lockstep_timeout_s`` of
wall time).

Watchdog
--------
A tick without a fresh valid command holds the last one; after
``watchdog_periods`` such ticks in a row the plant applies zero effort
(a watchdog trip) until valid commands return.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from rclpy.clock import Clock, ClockType

from msg_utils.conversions import make_array, make_joint_state, read_array, stamp_to_sec
from msg_utils.errors import MalformedMessageError
from msg_utils.topics import CLOCK, GROUND_TRUTH, JOINT_COMMANDS, JOINT_STATES

from ..drivers.base import DriverState, JointReading, LifecycleDriver
from .adapters import make_driver
from .common import ParamSpec, non_negative_int, non_negative_number, positive_int, positive_number
from .suite_node import SuiteNode

PLANT_PARAMS = (
    ParamSpec("rate_hz", 0.0, "tick rate [Hz] (0 = 1/scenario period)", non_negative_number, read_only=True),
    ParamSpec("watchdog_periods", 5, "zero effort after this many ticks without a valid command", positive_int),
    ParamSpec("lockstep_timeout_s", 0.5, "lockstep: wall time to wait for a command before advancing",
              positive_number),
    ParamSpec("duration_s", 0.0, "stop after this much run time [s] (0 = run until shut down)",
              non_negative_number, read_only=True),
    ParamSpec("publish_truth", True, "publish /plant/ground_truth (simulation only)"),
    ParamSpec("start_subscribers", 0, "wait for this many /joint_states subscribers before starting",
              non_negative_int, read_only=True),
    ParamSpec("start_delay_s", 0.0, "after the subscribers are there, wait this long for the rest of the graph [s]",
              non_negative_number, read_only=True),
    ParamSpec("startup_timeout_s", 10.0, "start anyway after this wall time [s]", positive_number, read_only=True),
    ParamSpec("shutdown_when_done", False, "end the process (exit 0) after duration_s",
              read_only=True),
    ParamSpec("autostart", True, "start ticking by itself (the harness starts it explicitly)", read_only=True),
    ParamSpec("velocity_trip_rev_s", 0.0, "arm: drive velocity trip [rev/s] (0 = rated drive.max_speed_rev_s)",
              non_negative_number, read_only=True),
    ParamSpec("reset_drive", False, "set true to reset a latched drive fault (velocity trip)"),
)


@dataclass
class PlantLog:
    """What the plant saw and did, per published sample (for metrics; simulation runs)."""

    stamp: list[float] = field(default_factory=list)
    tick: list[int] = field(default_factory=list)
    t: list[float] = field(default_factory=list)
    position: list[np.ndarray] = field(default_factory=list)
    velocity: list[np.ndarray] = field(default_factory=list)
    effort: list[np.ndarray] = field(default_factory=list)
    truth: list[list[float]] = field(default_factory=list)
    commanded: list[np.ndarray] = field(default_factory=list)
    fresh: list[bool] = field(default_factory=list)
    tick_wall: list[float] = field(default_factory=list)
    latency: list[float] = field(default_factory=list)
    lateness: list[float] = field(default_factory=list)


class PlantNode(SuiteNode):
    """The plant: a driver behind ROS topics (see the module docstring)."""

    def __init__(
        self,
        *,
        driver: LifecycleDriver | None = None,
        cfg: Mapping[str, Any] | None = None,
        node_name: str = "plant",
        keep_log: bool = True,
        **kwargs: Any,
    ) -> None:
        from rosgraph_msgs.msg import Clock as ClockMsg
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        super().__init__(node_name, cfg=cfg, extra_params=PLANT_PARAMS, **kwargs)
        rate = float(self.p["rate_hz"]) or 1.0 / self.dt
        self.period = 1.0 / rate
        self.driver = driver if driver is not None else make_driver(
            self.scenario, self.cfg, velocity_trip_rev_s=float(self.p["velocity_trip_rev_s"])
        )
        self.names = self.driver.joint_names
        self.n = len(self.names)
        self.driver.configure()
        self.driver.activate()
        self.pub_state = self.create_publisher(JointState, JOINT_STATES, self.qos(JOINT_STATES))
        self.pub_truth = self.create_publisher(Float64MultiArray, GROUND_TRUTH, self.qos(GROUND_TRUTH))
        self.pub_clock = self.create_publisher(ClockMsg, CLOCK, self.qos(CLOCK)) if self.lockstep else None
        self.sub_cmd = self.create_subscription(
            Float64MultiArray, JOINT_COMMANDS, self.on_command, self.qos(JOINT_COMMANDS)
        )
        self.keep_log = keep_log
        self.log = PlantLog()
        self.truth_labels: tuple[str, ...] | None = None
        # loop state
        self.k = 0
        self.n_ticks = round(float(self.p["duration_s"]) / self.dt) if self.p["duration_s"] else None
        self.started = False
        self.finished = False
        from rclpy.task import Future

        self.done = Future()  # completed when the run's duration has elapsed
        self.current_stamp: float | None = None
        self._published_at: float = 0.0
        self.fresh_cmd: np.ndarray | None = None
        self.last_valid = np.zeros(self.n)
        self.accepted_stamp: float | None = None
        self.since_command = 0
        self.watchdog_active = False
        self.watchdog_trips = 0
        self.lockstep_timeouts = 0
        self.late_commands = 0
        self.overruns = 0
        self.skipped_periods = 0
        self.ticks = 0
        self._t0_wall: float | None = None
        self._t0_stamp: float | None = None
        self._last_tick_wall: float | None = None
        self._wait_since: float | None = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._fault_seen = ""
        self._timer: Any = None
        self._created_wall = time.monotonic()
        self._start_timer: Any = None
        self._ready_since: float | None = None
        if self.p["autostart"]:
            self._start_timer = self.create_timer(0.01, self._maybe_start, clock=self._steady)
        self._lock_timer: Any = None
        self.add_on_set_parameters_callback(self._on_params)

    # ----------------------------------------------------------------- start / stop
    def _maybe_start(self) -> None:
        want = int(self.p["start_subscribers"])
        ready = self.pub_state.get_subscription_count() >= want and (
            want == 0 or self.count_publishers(JOINT_COMMANDS) >= 1
        )
        now = time.monotonic()
        timed_out = now - self._created_wall > float(self.p["startup_timeout_s"])
        if ready and self._ready_since is None:
            self._ready_since = now
        settled = self._ready_since is not None and now - self._ready_since >= float(self.p["start_delay_s"])
        if settled or timed_out:
            if timed_out and not ready:
                self.get_logger().warning(
                    f"starting without {want} subscribers after {self.p['startup_timeout_s']} s "
                    f"(have {self.pub_state.get_subscription_count()})"
                )
            self.start()

    def start(self) -> None:
        """Publish the first sample and start ticking (idempotent)."""
        if self.started:
            return
        self.started = True
        if self._start_timer is not None:
            self._start_timer.cancel()
        if self.lockstep:
            self._publish_sample(self.driver.read())
            self._wait_since = time.monotonic()
            self._lock_timer = self.create_timer(
                min(0.005, float(self.p["lockstep_timeout_s"]) / 4), self._lockstep_check, clock=self._steady
            )
        else:
            self._timer = self.create_timer(self.period, self._realtime_tick, clock=self._steady)

    def stop(self) -> None:
        """Stop ticking; the node stays up (commands are then ignored). Idempotent."""
        if self.finished:
            return
        self.finished = True
        if not self.done.done():
            self.done.set_result(self.k)
        for tmr in (self._timer, self._lock_timer):
            if tmr is not None:
                tmr.cancel()
        if self.p["shutdown_when_done"]:
            # The process ends from its spin loop (nodes/entry.py polls ``finished``); shutting the
            # context down here, inside a timer callback, raced with the rest of that spin.
            self.get_logger().info(f"run of {self.ticks} samples done: shutting down")
            self.health.publish()  # last health report

    # --------------------------------------------------------------------- publish
    def _stamp(self) -> float:
        """Sampling time of sample k on the node clock.

        Lockstep: the plant owns the clock, t_k = k dt. Real time: t_0 + k dt with t_0 the node
        clock at the first tick — the instant the simulated sensor is sampled, which keeps the
        stamps on the physics' grid even when the timer fires late or whole periods are skipped
        (the consumers' run time stamp - t_0 is then exactly k dt).
        """
        if self.lockstep:
            return self.k * self.dt
        if self._t0_stamp is None:
            self._t0_stamp = self.get_clock().now().nanoseconds * 1e-9
        return self._t0_stamp + self.k * self.dt

    def _publish_sample(self, reading: JointReading) -> None:
        from rosgraph_msgs.msg import Clock as ClockMsg

        stamp = self._stamp()
        if self.pub_clock is not None:
            msg = ClockMsg()
            sec, nsec = divmod(round(stamp * 1e9), 1_000_000_000)
            msg.clock.sec, msg.clock.nanosec = int(sec), int(nsec)
            self.pub_clock.publish(msg)
        msg_state = make_joint_state(self.names, reading.position, reading.velocity, reading.effort, stamp)
        # the stamp exactly as every subscriber will read it back (commands echo it)
        stamp = stamp_to_sec(msg_state.header.stamp)  # type: ignore[attr-defined]
        self.current_stamp = stamp
        self.fresh_cmd = None
        self._published_at = time.perf_counter()
        self.pub_state.publish(msg_state)
        truth_values: list[float] = []
        if self.p["publish_truth"] and reading.truth:
            if self.truth_labels is None:
                self.truth_labels = tuple(reading.truth)
            truth_values = [float(reading.truth[k]) for k in self.truth_labels]
            self.pub_truth.publish(make_array(self.truth_labels, truth_values, stamp))
        if self.keep_log:
            lg = self.log
            lg.stamp.append(stamp)
            lg.tick.append(self.k)
            lg.t.append(reading.t)
            lg.position.append(reading.position)
            lg.velocity.append(reading.velocity)
            lg.effort.append(reading.effort)
            lg.truth.append(truth_values)
        self.ticks += 1

    # --------------------------------------------------------------------- commands
    def on_command(self, msg: Any) -> None:
        """Validate a command; accept it only for the sample just published."""
        try:
            values, stamp = read_array(msg, self.names)
        except MalformedMessageError as exc:
            self.drops.drop("malformed", str(exc))
            return
        if self.current_stamp is None or self.finished:
            self.drops.drop("not_running", f"command stamped {stamp:.6f} before start/after stop")
            return
        if self.accepted_stamp is not None and stamp <= self.accepted_stamp:
            self.drops.drop("out_of_order", f"command stamped {stamp:.6f} <= last accepted {self.accepted_stamp:.6f}")
            return
        if stamp < self.current_stamp:
            self.late_commands += 1
            self.drops.drop("stale", f"command for {stamp:.6f} arrived after sample {self.current_stamp:.6f}")
            return
        if stamp > self.current_stamp:
            self.drops.drop("future", f"command stamped {stamp:.6f} > latest sample {self.current_stamp:.6f}")
            return
        self.accepted_stamp = stamp
        self.fresh_cmd = values
        if self.keep_log:
            self.log.latency.append(time.perf_counter() - self._published_at)
        if self.lockstep:
            self._lockstep_advance()

    def _effort_to_apply(self) -> tuple[np.ndarray, bool]:
        """The effort for the period starting at the current sample, with the watchdog applied."""
        if self.fresh_cmd is not None:
            cmd, fresh = self.fresh_cmd, True
            self.last_valid = cmd
            self.since_command = 0
            if self.watchdog_active:
                self.watchdog_active = False
                self.get_logger().info("valid commands are back: watchdog released")
        else:
            fresh = False
            self.since_command += 1
            if self.since_command >= int(self.p["watchdog_periods"]):
                if not self.watchdog_active:
                    self.watchdog_active = True
                    self.watchdog_trips += 1
                    self.get_logger().warning(
                        f"watchdog: no valid command for {self.since_command} periods, applying zero effort"
                    )
                cmd = np.zeros(self.n)
            else:
                cmd = self.last_valid
        return cmd, fresh

    def _apply_and_read(self) -> JointReading:
        cmd, fresh = self._effort_to_apply()
        if self.keep_log:
            self.log.commanded.append(np.asarray(cmd, dtype=float).copy())
            self.log.fresh.append(fresh)
        self.driver.write(cmd)
        self.k += 1
        reading = self.driver.read()
        if self.driver.fault and self.driver.fault != self._fault_seen:
            self._fault_seen = self.driver.fault
            self.get_logger().error(self.driver.fault)
        elif not self.driver.fault:
            self._fault_seen = ""
        return reading

    def _done(self) -> bool:
        """True once the command for the last sample (k = N − 1, N = duration/dt) is in: stop, do not integrate."""
        return self.n_ticks is not None and self.k + 1 >= self.n_ticks

    # --------------------------------------------------------------------- lockstep
    def _lockstep_advance(self) -> None:
        if self.finished:
            return
        if self._done():
            self._finish()
            return
        self._publish_sample(self._apply_and_read())
        self._wait_since = time.monotonic()

    def _lockstep_check(self) -> None:
        if self.finished or self._wait_since is None:
            return
        if time.monotonic() - self._wait_since >= float(self.p["lockstep_timeout_s"]):
            self.lockstep_timeouts += 1
            self._lockstep_advance()

    # --------------------------------------------------------------------- realtime
    def _realtime_tick(self) -> None:
        now = time.perf_counter()
        if self._t0_wall is None:
            self._t0_wall = now
            self._publish_sample(self.driver.read())
            self._last_tick_wall = now
            if self.keep_log:
                self.log.tick_wall.append(now)
                self.log.lateness.append(0.0)
            return
        lateness = now - (self._t0_wall + self.k * self.period + self.period)
        if lateness > self.period:
            self.overruns += 1
        if self.keep_log:
            self.log.tick_wall.append(now)
            self.log.lateness.append(lateness)
        self._last_tick_wall = now
        # The simulated physics runs on wall time: if the timer fell behind by whole periods,
        # integrate them too (same effort held), so that simulated time keeps up with the clock
        # the other nodes stamp and evaluate their references with.
        behind = int((now - self._t0_wall) / self.period + 0.5) - (self.k + 1)
        if behind > 0 and not self._done():
            self.skipped_periods += behind
            for _ in range(behind):
                cmd, _fresh = self._effort_to_apply()
                self.driver.write(cmd)
                self.k += 1
                if self._done():
                    break
        if self._done():
            self._finish()
            return
        self._publish_sample(self._apply_and_read())

    def _finish(self) -> None:
        """Log the command computed for the final sample and stop; never integrate past t_final."""
        cmd, fresh = self._effort_to_apply()
        if self.keep_log:
            self.log.commanded.append(np.asarray(cmd, dtype=float).copy())
            self.log.fresh.append(fresh)
        self.stop()

    # ------------------------------------------------------------------- parameters
    def _on_params(self, params: Any) -> Any:
        from rcl_interfaces.msg import SetParametersResult

        for prm in params:
            if prm.name == "reset_drive" and prm.value is True:
                if self.driver.state is not DriverState.ERROR:
                    return SetParametersResult(
                        successful=False, reason=f"reset_drive: the drive is {self.driver.state.value}, not in error"
                    )
                self.driver.reset()
                self.driver.activate()
                self.get_logger().info("drive fault reset; drive re-enabled")
        return SetParametersResult(successful=True)

    # ---------------------------------------------------------------------- health
    def health_values(self) -> dict[str, Any]:
        out = super().health_values()
        out.update(
            ticks=self.ticks,
            watchdog_trips=self.watchdog_trips,
            watchdog_active=self.watchdog_active,
            overruns=self.overruns,
            skipped_periods=self.skipped_periods,
            late_commands=self.late_commands,
            lockstep_timeouts=self.lockstep_timeouts,
            drive_state=self.driver.state.value,
            drive_fault=self.driver.fault,
        )
        return out

    def health_level(self) -> tuple[int, str]:
        if self.driver.state is DriverState.ERROR:
            return 2, self.driver.fault or "drive in error"
        if self.watchdog_active:
            return 1, "watchdog: no valid command, zero effort applied"
        return super().health_level()
