"""The ``plant`` node: owns a JointDriver, publishes joint states, applies commands through the command policy.

Topics
------
publishes ``/joint_states`` (``sensor_msgs/JointState``: names, resolver-quantized
position, drive velocity, applied effort; stamp = sampling time from the node
clock), ``/plant/origin`` (latched ``std_msgs/Header``: the experiment's t₀ and
epoch id), ``/plant/ground_truth`` (labelled Float64MultiArray, simulation
only), ``/clock`` (lockstep only) and ``/diagnostics``; subscribes
``/joint_commands`` (labelled Float64MultiArray, efforts in joint-name order +
``stamp``).

Modes
-----
*realtime*: a steady-clock timer at ``rate_hz``; each tick integrates the
driver over the period just ended with the effort the command policy chose
for it (ZOH), reads it and publishes. *lockstep*: the plant owns the clock: it
publishes ``/clock`` and the sample of step k, then advances one period as
soon as the command stamped t_k arrives (or after ``lockstep_timeout_s`` of
wall time).

What reaches the drive (:class:`~lipschitz_ctl.runtime.command_policy.CommandPolicy`)
------------------------------------------------------------------------------------
The command for the current sample, or a late one (for an earlier sample, at
most ``command_max_age_s`` old); without either the last applied effort is
held for ``command_hold_s``, then ramped to zero over ``command_ramp_s`` (a
watchdog trip); after a trip, returning commands are slew-limited (full
effort in ``restart_ramp_s``). Efforts beyond the drive's limits are
saturated and counted. A second publisher on ``/joint_commands`` is an ERROR
on ``/diagnostics`` and, with ``refuse_multiple_publishers``, every command is
refused while it persists (hold, then ramp to zero).

Start-up
--------
With ``start_nodes`` the plant starts only once every named node is in the
graph, every topic those nodes subscribe to has a publisher, every discovered
subscriber of ``/joint_states`` is matched and a command publisher is matched
(then ``start_delay_s`` more); ``start_subscribers`` additionally asks for a
number of matched ``/joint_states`` subscribers. After ``startup_timeout_s``
it starts anyway, with a warning.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np
from rclpy.clock import Clock, ClockType

from msg_utils.conversions import (
    array_cdr,
    joint_state_cdr,
    read_array_cdr,
    sec_to_stamp_fields,
    stamp_cdr,
    stamp_to_sec,
)
from msg_utils.errors import MalformedMessageError
from msg_utils.topics import CLOCK, GROUND_TRUTH, JOINT_COMMANDS, JOINT_STATES, MATCHES, ORIGIN

from ..drivers.base import DriverState, JointReading, LifecycleDriver
from ..runtime.command_policy import CommandPolicy, CommandPolicyConfig, overspeed_guard
from ..runtime.health import ERROR, WARN, FrequencyStatus, Status
from ..runtime.origin import new_epoch
from ..runtime.ring import LatencyHistogram, RingTable
from .adapters import make_driver
from .common import (
    ParamSpec,
    in_range,
    string_list,
)
from .readiness import Report, unmatched
from .readiness import parse as parse_matches
from .suite_node import SuiteNode, steady_now

PLANT_PARAMS = (
    ParamSpec("rate_hz", 0.0, "tick rate [Hz] (0 = 1/scenario period)",
              in_range(1.0, 10_000.0, also=0.0), read_only=True),
    ParamSpec("command_hold_s", 0.02, "hold the last effort this long without a valid command [s]",
              in_range(0.0, 10.0)),
    ParamSpec("command_ramp_s", 0.05, "then ramp it linearly to zero over this [s] (the hold's end is a trip)",
              in_range(0.0, 60.0)),
    ParamSpec("restart_ramp_s", 0.1, "after a trip, slew returning commands: full effort in this [s]",
              in_range(0.0, 60.0)),
    ParamSpec("command_max_age_s", 0.02, "accept a late command for a sample at most this old [s]",
              in_range(0.0, 10.0)),
    ParamSpec("lockstep_timeout_s", 0.5, "lockstep: wall time to wait for a command before advancing",
              in_range(0.0, 3600.0, lo_open=True)),
    ParamSpec("duration_s", 0.0, "stop after this much run time [s] (0 = run until shut down)",
              in_range(0.0, 1e7), read_only=True),
    ParamSpec("publish_truth", True, "publish /plant/ground_truth (simulation only)"),
    ParamSpec("start_subscribers", 0, "wait for this many matched /joint_states subscribers before starting",
              in_range(0, 1000, integer=True), read_only=True),
    ParamSpec("start_nodes", [], "wait until these nodes are in the graph with all their inputs published",
              string_list, read_only=True, dynamic_typing=True),
    ParamSpec("start_delay_s", 0.0, "after the graph is complete, wait this long for the last matches [s]",
              in_range(0.0, 3600.0), read_only=True),
    ParamSpec("startup_timeout_s", 10.0, "start anyway after this wall time [s]",
              in_range(0.0, 86_400.0, lo_open=True), read_only=True),
    ParamSpec("shutdown_when_done", False, "end the process (exit 0) after duration_s",
              read_only=True),
    ParamSpec("autostart", True, "start ticking by itself (the harness starts it explicitly)", read_only=True),
    ParamSpec("velocity_trip_rev_s", 0.0, "arm: drive velocity trip [rev/s] (0 = rated drive.max_speed_rev_s)",
              in_range(0.0, 100.0), read_only=True),
    ParamSpec("reset_drive", False, "set true to reset a latched drive fault (velocity trip)"),
    ParamSpec("command_publishers", 1, "publishers expected on /joint_commands; more is an ERROR",
              in_range(1, 100, integer=True)),
    ParamSpec("refuse_multiple_publishers", True, "refuse every command while /joint_commands has more "
              "publishers than command_publishers"),
    ParamSpec("overspeed_guard", 0.95, "cut effort that drives a joint further above this fraction of its "
              "velocity trip (0 = off): a recovering controller's overshoot coasts instead of tripping",
              in_range(0.0, 1.0)),
    ParamSpec("graph_check_period_s", 0.1, "period of the command-publisher check [s] (steady clock)",
              in_range(0.0, 60.0, lo_open=True), read_only=True),
)

#: How the effort of a period was chosen (the kinds of CommandPolicy.effort()).
KINDS = ("fresh", "late", "slew", "hold", "ramp", "zero")
_KIND_CODE = {k: float(i) for i, k in enumerate(KINDS)}


class PlantLog:
    """What the plant saw and did, for metrics — bounded: the last ``capacity`` samples are kept.

    Samples (one row per published sample), periods (the effort applied after
    each sample and how it was chosen) and, in real time, the wall time and
    lateness of every tick.
    """

    def __init__(self, n_joints: int, capacity: int) -> None:
        self.n = n_joints
        self.capacity = int(capacity)
        self._samples: RingTable | None = None
        self.truth_width = 0
        self._periods = RingTable([("commanded", n_joints), ("kind", 1)], capacity)
        self._ticks = RingTable([("tick_wall", 1), ("lateness", 1)], capacity + 1)

    def add_sample(self, stamp: float, tick: int, reading: JointReading, truth: list[float]) -> None:
        if self._samples is None:
            n = self.n
            self.truth_width = len(truth)
            self._samples = RingTable([("stamp", 1), ("tick", 1), ("t", 1), ("position", n), ("velocity", n),
                                       ("effort", n), ("truth", len(truth))], self.capacity)
        self._samples.append([stamp, float(tick), reading.t, *reading.position.tolist(), *reading.velocity.tolist(),
                              *reading.effort.tolist(), *truth])

    def add_period(self, effort: list[float], kind: str) -> None:
        self._periods.append([*effort, _KIND_CODE[kind]])

    def add_tick(self, wall: float, lateness: float) -> None:
        self._ticks.append([wall, lateness])

    def _col(self, name: str) -> np.ndarray:
        if self._samples is None:
            return np.zeros((0, self.n)) if name in ("position", "velocity", "effort") else np.zeros(0)
        return self._samples.column(name)

    @property
    def dropped(self) -> int:
        """Samples no longer kept (the run was longer than the capacity)."""
        return self._samples.dropped if self._samples is not None else 0

    stamp = property(lambda self: self._col("stamp"))
    t = property(lambda self: self._col("t"))
    position = property(lambda self: self._col("position"))
    velocity = property(lambda self: self._col("velocity"))
    effort = property(lambda self: self._col("effort"))

    @property
    def tick(self) -> np.ndarray:
        return self._col("tick").astype(int)

    @property
    def truth(self) -> np.ndarray:
        if self._samples is None or not self.truth_width:
            return np.zeros((len(self), 0))
        return self._samples.rows()[:, self._samples.slices["truth"]]

    @property
    def commanded(self) -> np.ndarray:
        return self._periods.rows()[:, : self.n]

    @property
    def kind(self) -> list[str]:
        return [KINDS[int(c)] for c in self._periods.column("kind")]

    @property
    def fresh(self) -> np.ndarray:
        """Per period: the command computed for its sample was applied."""
        return self._periods.column("kind") == _KIND_CODE["fresh"]

    @property
    def tick_wall(self) -> np.ndarray:
        return self._ticks.column("tick_wall")

    @property
    def lateness(self) -> np.ndarray:
        return self._ticks.column("lateness")

    def __len__(self) -> int:
        return len(self._samples) if self._samples is not None else 0


class PlantNode(SuiteNode):
    """The plant: a driver behind ROS topics (see the module docstring).

    ``keep_log`` keeps a :class:`PlantLog` of the last ``log_capacity`` samples (the
    in-process harness reads it); the latency histogram is always kept (constant memory).
    """

    def __init__(
        self,
        *,
        driver: LifecycleDriver | None = None,
        cfg: Mapping[str, Any] | None = None,
        node_name: str = "plant",
        keep_log: bool = True,
        log_capacity: int = 60_000,
        **kwargs: Any,
    ) -> None:
        from rosgraph_msgs.msg import Clock as ClockMsg
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray, Header

        super().__init__(node_name, cfg=cfg, extra_params=PLANT_PARAMS, **kwargs)
        rate = float(self.p["rate_hz"]) or 1.0 / self.dt
        self.period = 1.0 / rate
        self.driver = driver if driver is not None else make_driver(
            self.scenario, self.cfg, velocity_trip_rev_s=float(self.p["velocity_trip_rev_s"])
        )
        self.names = self.driver.joint_names
        self.n = len(self.names)
        self.policy = CommandPolicy(CommandPolicyConfig(
            period=self.dt,
            limits=tuple(float(v) for v in self.driver.limits.effort),
            hold_s=float(self.p["command_hold_s"]),
            ramp_s=float(self.p["command_ramp_s"]),
            restart_ramp_s=float(self.p["restart_ramp_s"]),
            max_age_s=float(self.p["command_max_age_s"]),
        ))
        self.driver.configure()
        self.driver.activate()
        self.pub_state = self.create_publisher(JointState, JOINT_STATES, self.qos(JOINT_STATES))
        self.pub_origin = self.create_publisher(Header, ORIGIN, self.qos(ORIGIN))
        self.pub_truth = self.create_publisher(Float64MultiArray, GROUND_TRUTH, self.qos(GROUND_TRUTH))
        self.pub_clock = self.create_publisher(ClockMsg, CLOCK, self.qos(CLOCK)) if self.lockstep else None
        self.sub_cmd = self.create_subscription(
            Float64MultiArray, JOINT_COMMANDS, self.on_command, self.qos(JOINT_COMMANDS), raw=True
        )
        from diagnostic_msgs.msg import DiagnosticStatus

        self.reported: dict[str, Report] = {}  # start-up handshake (readiness.py)
        self.sub_matches = self.create_subscription(DiagnosticStatus, MATCHES, self._on_matches, self.qos(MATCHES))
        self.keep_log = keep_log
        self.log = PlantLog(self.n, max(1, int(log_capacity)))
        self.latency = LatencyHistogram()
        self.truth_labels: tuple[str, ...] | None = None
        self.epoch = new_epoch(self.scenario)
        self.origin_stamp: float | None = None
        # loop state
        self.k = 0
        self.n_ticks = round(float(self.p["duration_s"]) / self.dt) if self.p["duration_s"] else None
        self.started = False
        self.finished = False
        from rclpy.task import Future

        self.done = Future()  # completed when the run's duration has elapsed
        self.current_stamp: float | None = None
        self._published_at: dict[float, float] = {}
        self._published_order: deque[float] = deque()
        self.lockstep_timeouts = 0
        self.overspeed_cuts = 0
        self._last_velocity: list[float] | None = None
        self._trip = [float(v) for v in self.driver.limits.velocity]
        self.overruns = 0
        self.skipped_periods = 0
        self.ticks = 0
        self.publishers_seen = 1
        self.multiple_publishers = False
        self.command_rate = FrequencyStatus(
            JOINT_COMMANDS,
            min_hz=0.0 if self.lockstep else 0.9 * rate,
            max_hz=math.inf if self.lockstep else 1.1 * rate,
            stale_after_s=float(self.p["input_timeout_s"]), key="command_",
        )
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
        self._waiting_for = ""
        if self.p["autostart"]:
            self._start_timer = self.create_timer(0.01, self._maybe_start, clock=self._steady)
        self._lock_timer: Any = None
        self._graph_timer = self.create_timer(float(self.p["graph_check_period_s"]), self._check_publishers,
                                              clock=self._steady)
        self.add_on_set_parameters_callback(self._on_params)

    # -------------------------------------------------------------------- compatibility views
    @property
    def watchdog_trips(self) -> int:
        return self.policy.trips

    @property
    def watchdog_active(self) -> bool:
        return self.policy.watchdog_active

    @property
    def late_commands(self) -> int:
        return self.policy.late

    # ----------------------------------------------------------------- start / stop
    def _on_matches(self, msg: Any) -> None:
        report = parse_matches(msg)
        self.reported[report.node] = report

    def graph_ready(self) -> tuple[bool, str]:
        """Whether the nodes of ``start_nodes`` can receive all their inputs (and what is missing).

        Each named node must have reported (:mod:`.readiness`) that every one of its input
        subscriptions is matched with every publisher of that topic among the named nodes and the
        plant — the plant cannot observe other nodes' matches itself; the plant's own
        ``/joint_states`` publisher must be matched with every subscriber discovered, and a command
        publisher matched. ``start_subscribers`` asks in addition for a number of matched
        ``/joint_states`` subscribers.
        """
        want = int(self.p["start_subscribers"])
        matched = self.pub_state.get_subscription_count()
        if matched < want:
            return False, f"{matched}/{want} /joint_states subscribers"
        named = list(self.p["start_nodes"])
        if not named:
            return True, ""
        own = {p.topic_name for p in self.publishers}
        why = unmatched(named, self.reported, own)
        if why:
            return False, why
        discovered = len(self.get_subscriptions_info_by_topic(JOINT_STATES))
        if matched < discovered:
            return False, f"/joint_states matched {matched} of {discovered} discovered subscribers"
        commanders = self.count_publishers(JOINT_COMMANDS)
        if commanders < 1 or self.sub_cmd.get_publisher_count() < commanders:
            return False, f"/joint_commands: {self.sub_cmd.get_publisher_count()} of {commanders} publishers matched"
        return True, ""

    def _maybe_start(self) -> None:
        ready, why = self.graph_ready()
        self._waiting_for = why
        now = time.monotonic()
        timed_out = now - self._created_wall > float(self.p["startup_timeout_s"])
        if ready and self._ready_since is None:
            self._ready_since = now
        elif not ready:
            self._ready_since = None
        settled = self._ready_since is not None and now - self._ready_since >= float(self.p["start_delay_s"])
        if settled or timed_out:
            if timed_out and not ready:
                self.get_logger().warning(
                    f"starting after {self.p['startup_timeout_s']} s without a complete graph: {why}"
                )
            self.start()

    def start(self) -> None:
        """Publish the origin and the first sample and start ticking (idempotent)."""
        if self.started:
            return
        self.started = True
        if self._start_timer is not None:
            self._start_timer.cancel()
        if self.lockstep:
            self._publish_origin(0.0)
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
    def _publish_origin(self, t0: float) -> None:
        from std_msgs.msg import Header

        msg = Header()
        msg.stamp.sec, msg.stamp.nanosec = sec_to_stamp_fields(t0)
        msg.frame_id = self.epoch
        self.origin_stamp = stamp_to_sec(msg.stamp)
        self.pub_origin.publish(msg)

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
            self._t0_stamp = self.clock_now()
            self._publish_origin(self._t0_stamp)
        return self._t0_stamp + self.k * self.dt

    def _publish_sample(self, reading: JointReading) -> None:
        stamp = self._stamp()
        sec, nsec = sec_to_stamp_fields(stamp)
        if self.pub_clock is not None:
            self.pub_clock.publish(stamp_cdr(sec, nsec))  # rosgraph_msgs/Clock
        msg_state = joint_state_cdr(self.names, reading.position, reading.velocity, reading.effort, stamp)
        # the stamp exactly as every subscriber will read it back (commands echo it): stamp_to_sec of (sec, nsec)
        stamp = float(sec) + 1e-9 * float(nsec)
        self.current_stamp = stamp
        self.policy.sample(stamp)
        now = time.perf_counter()
        self._published_at[stamp] = now
        self._published_order.append(stamp)
        if len(self._published_order) > 256:
            self._published_at.pop(self._published_order.popleft(), None)
        self.pub_state.publish(msg_state)
        truth_values: list[float] = []
        if self.p["publish_truth"] and reading.truth:
            if self.truth_labels is None:
                self.truth_labels = tuple(reading.truth)
            truth_values = [float(reading.truth[k]) for k in self.truth_labels]
            self.pub_truth.publish(array_cdr(self.truth_labels, truth_values, stamp))
        if self.keep_log:
            self.log.add_sample(stamp, self.k, reading, truth_values)
        self._last_velocity = reading.velocity.tolist()
        self.ticks += 1

    # --------------------------------------------------------------------- commands
    def on_command(self, data: bytes) -> None:
        """Validate a command (CDR bytes) and offer it to the command policy (latency measured for every command)."""
        try:
            values, stamp = read_array_cdr(data, self.names)
        except MalformedMessageError as exc:
            self.drops.drop("malformed", str(exc))
            return
        published = self._published_at.get(stamp)
        if published is not None:
            self.latency.add(time.perf_counter() - published)
        self._check_publishers()  # every command: a second publisher is refused from its first message (~4 us)
        if self.finished:
            self.drops.drop("not_running", f"command stamped {stamp:.6f} after the run ended")
            return
        why = self.policy.offer(stamp, values.tolist())
        if why is not None:
            self.drops.drop(why, self.policy.detail)
            return
        self.command_rate.tick(steady_now())
        if self.lockstep and self.policy.fresh_pending:
            self._lockstep_advance()

    def _check_publishers(self) -> None:
        """A second publisher on the command topic: ERROR, and refuse commands while it persists (if set)."""
        # the graph's count, and the subscription's matched writers: DDS matches a writer before its
        # first sample is delivered, while the graph cache is updated by another thread (measured:
        # one spoofed command got in on the graph count alone)
        n = max(self.count_publishers(JOINT_COMMANDS), self.sub_cmd.get_publisher_count())
        self.publishers_seen = n
        expected = int(self.p["command_publishers"])
        multiple = n > expected
        if multiple and not self.multiple_publishers:
            self.get_logger().error(
                f"{n} publishers on {JOINT_COMMANDS} (expected {expected}): "
                + ("refusing every command while they persist" if self.p["refuse_multiple_publishers"]
                   else "commands still accepted (refuse_multiple_publishers is false)")
            )
        elif self.multiple_publishers and not multiple:
            self.get_logger().info(f"{n} publisher(s) on {JOINT_COMMANDS} again: commands accepted")
        refuse = multiple and bool(self.p["refuse_multiple_publishers"])
        if refuse and not self.policy.refusing:
            self.policy.cut()  # no hold, and the pending command is dropped: it may already be the intruder's
        self.multiple_publishers = multiple
        self.policy.refusing = refuse

    def _guarded(self, effort: list[float]) -> list[float]:
        """``effort`` through the overspeed guard (on the drive velocities of the last sample)."""
        if self._last_velocity is None:
            return effort
        out, cut = overspeed_guard(effort, self._last_velocity, self._trip, float(self.p["overspeed_guard"]))
        if cut:
            self.overspeed_cuts += 1
        return out

    def _apply(self) -> np.ndarray:
        self._check_publishers()  # once more at the tick: a command accepted in the discovery race is dropped
        effort, kind = self.policy.effort()
        effort = self._guarded(effort)
        if self.keep_log:
            self.log.add_period(effort, kind)
        self.driver.write(effort)
        return np.asarray(effort)

    def _apply_and_read(self) -> JointReading:
        self._apply()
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
                self.log.add_tick(now, 0.0)
            return
        lateness = now - (self._t0_wall + self.k * self.period + self.period)
        if lateness > self.period:
            self.overruns += 1
        if self.keep_log:
            self.log.add_tick(now, lateness)
        self._last_tick_wall = now
        # The simulated physics runs on wall time: if the timer fell behind by whole periods,
        # integrate them too (with what the command policy applies), so that simulated time keeps
        # up with the clock the other nodes stamp and evaluate their references with.
        behind = int((now - self._t0_wall) / self.period + 0.5) - (self.k + 1)
        if behind > 0 and not self._done():
            for _ in range(behind):
                effort, _kind = self.policy.effort()
                self.driver.write(self._guarded(effort))
                self.k += 1
                self.skipped_periods += 1
                if self._done():
                    break
        if self._done():
            self._finish()
            return
        self._publish_sample(self._apply_and_read())

    def _finish(self) -> None:
        """Log the effort chosen for the final sample and stop; never integrate past t_final."""
        effort, kind = self.policy.effort()
        if self.keep_log:
            self.log.add_period(effort, kind)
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
        pol = self.policy
        p99 = self.latency.percentile(99)
        out.update(
            ticks=self.ticks,
            run_time_s=self.k * self.dt,
            started=self.started,
            waiting_for=self._waiting_for if not self.started else "",
            watchdog_trips=pol.trips,
            watchdog_active=pol.watchdog_active,
            fresh_commands=pol.fresh,
            late_commands=pol.late,
            held_periods=pol.held_periods,
            ramped_periods=pol.ramped_periods,
            zero_periods=pol.zero_periods,
            slewed_periods=pol.slewed_periods,
            saturated_commands=pol.saturated,
            overspeed_cuts=self.overspeed_cuts,
            refused_commands=pol.refused,
            command_publishers=self.publishers_seen,
            latency_p99_ms=p99 * 1e3 if p99 is not None else -1.0,
            latency_max_ms=self.latency.max * 1e3,
            overruns=self.overruns,
            skipped_periods=self.skipped_periods,
            lockstep_timeouts=self.lockstep_timeouts,
            drive_state=self.driver.state.value,
            drive_fault=self.driver.fault,
        )
        return out

    def health_statuses(self) -> list[Status]:
        out = super().health_statuses()
        if self.driver.state is DriverState.ERROR:
            out.append(Status(ERROR, self.driver.fault or "drive in error"))
        if self.multiple_publishers:
            out.append(Status(ERROR, f"{self.publishers_seen} publishers on {JOINT_COMMANDS} "
                                     f"(expected {self.p['command_publishers']})"
                                     + (": commands refused" if self.policy.refusing else "")))
        if self.policy.watchdog_active:
            out.append(Status(WARN, "watchdog: no valid command, effort ramped to zero"))
        if self.started and not self.finished:
            out.append(self.command_rate.update(steady_now()))
        return out
