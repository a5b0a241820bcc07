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
watchdog trip); after a trip, returning commands go through a soft restart
(blended in from the trip's effort over ``restart_ramp_s``, then unchanged). Efforts beyond the drive's limits are
saturated and counted. A second publisher on ``/joint_commands`` is an ERROR
on ``/diagnostics`` and, with ``refuse_multiple_publishers``, every command is
refused while it persists (hold, then ramp to zero).

Lifecycle (a managed node, ``rclpy.lifecycle``)
------------------------------------------------
The plant is a lifecycle node with the standard services ``/plant/change_state``,
``/plant/get_state`` (``lifecycle_msgs``). *configure*: the driver is
configured and the publishers/subscriptions are created; *activate*: the
driver is activated and the run starts — at once with ``autostart`` false
(the in-process harness has matched the graph itself), after the start-up
handshake below with ``autostart`` true; *deactivate*: the run ends, the
driver is deactivated (zero torque) and commands are dropped as
``not_running``; *cleanup*: publishers and subscriptions are destroyed, the
driver is cleaned up; *shutdown* from any state: the same in order. A second
activation starts a new run (new epoch, k = 0) on the driver's current state.
The ``plant`` executable configures and activates itself unless
``wait_for_manager`` is true (then it stays *unconfigured* until a lifecycle
manager calls ``~/change_state``). While not active no torque is applied: the
driver is not active (its applied effort is zero) and no sample is published.

The scheduling, command acceptance, watchdog and logging are the pure
:class:`~lipschitz_ctl.runtime.plant_loop.PlantLoop`; this node is its ROS adapter.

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
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from msg_utils.conversions import array_cdr, joint_state_cdr, read_array_cdr, sec_to_stamp_fields, stamp_cdr
from msg_utils.errors import MalformedMessageError
from msg_utils.topics import CLOCK, GROUND_TRUTH, JOINT_COMMANDS, JOINT_STATES, MATCHES, ORIGIN

from ..drivers.base import DriverState, LifecycleDriver
from ..runtime.command_policy import CommandPolicy, CommandPolicyConfig
from ..runtime.health import ERROR, WARN, FrequencyStatus, Status
from ..runtime.origin import new_epoch
from ..runtime.plant_log import KINDS, PlantLog
from ..runtime.plant_loop import PlantLoop, PlantLoopConfig, Sample
from ..runtime.ring import LatencyHistogram
from .common import (
    ParamSpec,
    in_range,
    string_list,
)
from .readiness import Report, unmatched
from .readiness import parse as parse_matches
from .suite_node import SuiteNode, steady_now

__all__ = ["KINDS", "PLANT_PARAMS", "PlantLog", "PlantNode"]

PLANT_PARAMS = (
    ParamSpec("rate_hz", 0.0, "tick rate [Hz] (0 = 1/scenario period)",
              in_range(1.0, 10_000.0, also=0.0), read_only=True),
    ParamSpec("command_hold_s", 0.02, "hold the last effort this long without a valid command [s]",
              in_range(0.0, 10.0)),
    ParamSpec("command_ramp_s", 0.05, "then ramp it linearly to zero over this [s] (the hold's end is a trip)",
              in_range(0.0, 60.0)),
    ParamSpec("restart_ramp_s", 0.1,
              "after a trip, blend returning commands in from the trip's effort over this [s] (soft restart)",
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
    ParamSpec("autostart", True, "on activation, start once the start-up handshake is complete "
              "(false: start at activation — the harness matches the graph itself)", read_only=True),
    ParamSpec("wait_for_manager", False, "plant executable: stay unconfigured until a lifecycle manager calls "
              "~/change_state (false: configure and activate at start-up)", read_only=True),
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


_OK = TransitionCallbackReturn.SUCCESS
_FAIL = TransitionCallbackReturn.FAILURE


class PlantNode(SuiteNode, LifecycleNode):
    """The plant: a driver behind ROS topics, as a lifecycle node (see the module docstring).

    ``keep_log`` keeps a :class:`PlantLog` of the last ``log_capacity`` samples (the
    in-process harness reads it); the latency histogram is always kept (constant memory).
    The node starts *unconfigured*; :meth:`trigger_configure` and :meth:`trigger_activate`
    (or ``~/change_state``) bring it up.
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
        super().__init__(node_name, cfg=cfg, extra_params=PLANT_PARAMS, **kwargs)
        rate = float(self.p["rate_hz"]) or 1.0 / self.dt
        self.period = 1.0 / rate
        self.driver = driver if driver is not None else self.setup.driver(self.p)
        self.names = self.driver.joint_names
        self.n = len(self.names)
        # validated here (a bad value is a ConfigError at construction), used at every activation
        self.loop_cfg = PlantLoopConfig(
            dt=self.dt,
            period=self.period,
            lockstep=self.lockstep,
            policy=CommandPolicyConfig(
                period=self.dt,
                limits=tuple(float(v) for v in self.driver.limits.effort),
                hold_s=float(self.p["command_hold_s"]),
                ramp_s=float(self.p["command_ramp_s"]),
                restart_ramp_s=float(self.p["restart_ramp_s"]),
                max_age_s=float(self.p["command_max_age_s"]),
            ),
            n_ticks=round(float(self.p["duration_s"]) / self.dt) if self.p["duration_s"] else None,
            lockstep_timeout_s=float(self.p["lockstep_timeout_s"]),
            overspeed_fraction=float(self.p["overspeed_guard"]),
            command_publishers=int(self.p["command_publishers"]),
            refuse_multiple_publishers=bool(self.p["refuse_multiple_publishers"]),
            publish_truth=bool(self.p["publish_truth"]),
        )
        self.keep_log = keep_log
        self.log_capacity = max(1, int(log_capacity))
        self.reported: dict[str, Report] = {}  # start-up handshake (readiness.py)
        self.pub_state: Any = None
        self.pub_origin: Any = None
        self.pub_truth: Any = None
        self.pub_clock: Any = None
        self.sub_cmd: Any = None
        self.sub_matches: Any = None
        self._graph_timer: Any = None
        self._graph_publishers = 0  # publishers of the command topic in the graph, as of the last check
        self.truth_published = 0  # /plant/ground_truth messages sent (lazy: only while someone is matched)
        #: Called (no arguments, must not raise) after each command was handled: real time, the loop is
        #: then idle until the next tick — where work that must not delay a sample's command goes (the
        #: in-process recorder writes its queue here). Lockstep: after the next sample went out.
        self.idle_hooks: list[Callable[[], None]] = []
        #: Lockstep: called with each ``/clock`` time [ns] right after it is published, before the sample
        #: stamped with it (the in-process harness sets its nodes' sim-time clocks here instead of
        #: delivering ``/clock`` to them over DDS: :func:`lipschitz_ctl.harness.sim_time.drive_sim_time`).
        self.clock_hooks: list[Callable[[int], None]] = []
        self.loop = self._new_loop()
        self.epoch = new_epoch(self.scenario)
        from rclpy.task import Future

        self.done = Future()  # completed when the run's duration has elapsed (or the run was deactivated)
        self.command_rate = self._new_command_rate()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer: Any = None
        self._lock_timer: Any = None
        self._start_timer: Any = None
        self._activated_wall = time.monotonic()
        self._ready_since: float | None = None
        self._waiting_for = ""
        self.add_on_set_parameters_callback(self._on_params)

    def _new_loop(self) -> PlantLoop:
        return PlantLoop(self.driver, self.loop_cfg, count_publishers=self._command_publisher_count,
                         on_event=self._on_loop_event, keep_log=self.keep_log, log_capacity=self.log_capacity)

    def _new_command_rate(self) -> FrequencyStatus:
        rate = 1.0 / self.period
        return FrequencyStatus(
            JOINT_COMMANDS,
            min_hz=0.0 if self.lockstep else 0.9 * rate,
            max_hz=math.inf if self.lockstep else 1.1 * rate,
            stale_after_s=float(self.p["input_timeout_s"]), key="command_",
        )

    # -------------------------------------------------------------------- views of the loop
    policy: CommandPolicy = property(lambda self: self.loop.policy)  # type: ignore[assignment]
    log: PlantLog = property(lambda self: self.loop.log)  # type: ignore[assignment]
    latency: LatencyHistogram = property(lambda self: self.loop.latency)  # type: ignore[assignment]
    k: int = property(lambda self: self.loop.k)  # type: ignore[assignment]
    ticks: int = property(lambda self: self.loop.ticks)  # type: ignore[assignment]
    started: bool = property(lambda self: self.loop.started)  # type: ignore[assignment]
    finished: bool = property(lambda self: self.loop.finished)  # type: ignore[assignment]
    truth_labels = property(lambda self: self.loop.truth_labels)
    origin_stamp = property(lambda self: self.loop.origin_stamp)
    current_stamp = property(lambda self: self.loop.current_stamp)
    lockstep_timeouts: int = property(lambda self: self.loop.lockstep_timeouts)  # type: ignore[assignment]
    overspeed_cuts: int = property(lambda self: self.loop.overspeed_cuts)  # type: ignore[assignment]
    overruns: int = property(lambda self: self.loop.overruns)  # type: ignore[assignment]
    skipped_periods: int = property(lambda self: self.loop.skipped_periods)  # type: ignore[assignment]
    publishers_seen: int = property(lambda self: self.loop.publishers_seen)  # type: ignore[assignment]
    multiple_publishers: bool = property(lambda self: self.loop.multiple_publishers)  # type: ignore[assignment]

    @property
    def watchdog_trips(self) -> int:
        return self.policy.trips

    @property
    def watchdog_active(self) -> bool:
        return self.policy.watchdog_active

    @property
    def late_commands(self) -> int:
        return self.policy.late

    @property
    def lifecycle_state(self) -> str:
        """The managed node's state label (``unconfigured``, ``inactive``, ``active``, ``finalized``)."""
        return str(self._state_machine.current_state[1])

    def inputs_flowing(self) -> bool:
        """The run is on (started, not finished)."""
        return self.loop.started and not self.loop.finished

    def _command_publisher_count(self) -> int:
        # The subscription's matched writers, now: DDS matches a writer before its first sample is
        # delivered, so a second publisher is seen from its first command (the graph cache is updated by
        # another thread: one spoofed command got in on the graph count alone, measured). And the
        # graph's count as of the last periodic check (graph_check_period_s): a publisher that never
        # matches (incompatible QoS) is still reported, and querying the graph on every command cost
        # 14 µs of a lockstep cycle (measured) for what only changes with discovery.
        if self.sub_cmd is None:
            return self.count_publishers(JOINT_COMMANDS)
        return max(self._graph_publishers, self.sub_cmd.get_publisher_count())

    def _on_loop_event(self, level: str, message: str) -> None:
        # one call site per severity: rclpy's logger refuses a call site whose severity changes
        log = self.get_logger()
        if level == "error":
            log.error(message)
        elif level == "warning":
            log.warning(message)
        else:
            log.info(message)

    # ------------------------------------------------------------------------ lifecycle
    def _transition(self, what: str, action: Callable[[], TransitionCallbackReturn]) -> TransitionCallbackReturn:
        """Run a transition; an exception is logged (rclpy would turn it into a silent ERROR)."""
        try:
            return action()
        except Exception as exc:  # logged and reported as the transition's failure
            self.get_logger().error(f"{what} failed: {type(exc).__name__}: {exc}")
            return TransitionCallbackReturn.ERROR

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Configure the driver, create the publishers and subscriptions."""
        return self._transition("configure", self._configure)

    def _configure(self) -> TransitionCallbackReturn:
        from diagnostic_msgs.msg import DiagnosticStatus
        from rosgraph_msgs.msg import Clock as ClockMsg
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray, Header

        self.driver.configure()
        self.pub_state = self.create_publisher(JointState, JOINT_STATES, self.qos(JOINT_STATES))
        self.pub_origin = self.create_publisher(Header, ORIGIN, self.qos(ORIGIN))
        self.pub_truth = self.create_publisher(Float64MultiArray, GROUND_TRUTH, self.qos(GROUND_TRUTH))
        self.pub_clock = self.create_publisher(ClockMsg, CLOCK, self.qos(CLOCK)) if self.lockstep else None
        self.sub_cmd = self.create_subscription(
            Float64MultiArray, JOINT_COMMANDS, self.on_command, self.qos(JOINT_COMMANDS), raw=True
        )
        self.sub_matches = self.create_subscription(DiagnosticStatus, MATCHES, self._on_matches, self.qos(MATCHES))
        self._graph_timer = self.create_timer(float(self.p["graph_check_period_s"]), self._check_publishers,
                                              clock=self._steady)
        if self.loop.started or self.loop.finished:  # configured again after a cleanup: a new run
            self._new_run()
        return _OK

    def _new_run(self) -> None:
        from rclpy.task import Future

        self.loop = self._new_loop()
        self.epoch = new_epoch(self.scenario)
        self.done = Future()
        self.command_rate = self._new_command_rate()

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Activate the driver and start the run (at once, or after the start-up handshake with ``autostart``)."""
        return self._transition("activate", self._activate)

    def _activate(self) -> TransitionCallbackReturn:
        if self.driver.state is DriverState.ERROR:
            self.get_logger().error(f"cannot activate: the drive is in error ({self.driver.fault}); "
                                    "set reset_drive or clean up and configure again")
            return _FAIL
        self.driver.activate()
        if self.loop.started or self.loop.finished:  # activated again after a deactivation: a new run
            self._new_run()
        self._activated_wall = time.monotonic()
        self._ready_since = None
        if self.p["autostart"]:
            self._start_timer = self.create_timer(0.01, self._maybe_start, clock=self._steady)
        else:
            self.start()
        return _OK

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """End the run and deactivate the driver: zero torque, commands dropped."""
        return self._transition("deactivate", self._deactivate)

    def _deactivate(self) -> TransitionCallbackReturn:
        self.stop()
        self._cancel(self._start_timer)
        self._start_timer = None
        self.power_down()
        return _OK

    def power_down(self) -> None:
        """Zero torque: deactivate an active driver (applied effort 0); a driver in error applies zero already."""
        if self.driver.state is DriverState.ACTIVE:
            self.driver.deactivate()

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Destroy publishers and subscriptions, clean the driver up."""
        return self._transition("cleanup", self._cleanup)

    def _cleanup(self) -> TransitionCallbackReturn:
        self._cancel(self._graph_timer)
        if self._graph_timer is not None:
            self.destroy_timer(self._graph_timer)
        self._graph_timer = None
        for attr in ("pub_state", "pub_origin", "pub_truth", "pub_clock"):
            pub = getattr(self, attr)
            if pub is not None:
                self.destroy_publisher(pub)
            setattr(self, attr, None)
        for attr in ("sub_cmd", "sub_matches"):
            sub = getattr(self, attr)
            if sub is not None:
                self.destroy_subscription(sub)
            setattr(self, attr, None)
        if self.driver.state is DriverState.ERROR:
            self.get_logger().info(f"cleanup clears the drive fault: {self.driver.fault}")
            self.driver.reset()
        if self.driver.state is DriverState.INACTIVE:
            self.driver.cleanup()
        return _OK

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """From any state: end the run, zero torque, release everything."""
        return self._transition("shutdown", self._shutdown)

    def _shutdown(self) -> TransitionCallbackReturn:
        self._deactivate()
        return self._cleanup()

    @staticmethod
    def _cancel(tmr: Any) -> None:
        if tmr is not None:
            tmr.cancel()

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
        if self.pub_state is None:
            return False, "not configured"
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
        timed_out = now - self._activated_wall > float(self.p["startup_timeout_s"])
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
        """Publish the origin and the first sample and start ticking (idempotent).

        An unconfigured or inactive node is configured and activated first (the transitions a
        lifecycle manager would request).
        """
        if self.loop.started:
            return
        if self.lifecycle_state == "unconfigured":
            self.trigger_configure()
        if self.lifecycle_state == "inactive":
            self.trigger_activate()  # autostart false: the run starts inside the activation
            if self.loop.started:
                return
        if self.driver.state is not DriverState.ACTIVE or self.pub_state is None:
            raise RuntimeError(f"the plant starts only when active (lifecycle state {self.lifecycle_state}, "
                               f"drive {self.driver.state.value})")
        if self._start_timer is not None:
            self._start_timer.cancel()
            self._start_timer = None
        self._graph_publishers = self.count_publishers(JOINT_COMMANDS)
        if self.lockstep:
            self._publish(self.loop.start(time.perf_counter()))
            self._lock_timer = self.create_timer(
                min(0.005, float(self.p["lockstep_timeout_s"]) / 4), self._lockstep_check, clock=self._steady
            )
        else:
            self.loop.start(time.perf_counter())
            self._timer = self.create_timer(self.period, self._realtime_tick, clock=self._steady)

    def stop(self) -> None:
        """Stop ticking; the node stays up (commands are then dropped). Idempotent."""
        first = self.loop.started and not self.loop.finished
        self.loop.stop()
        if not self.done.done():
            self.done.set_result(self.loop.k)
        for tmr in (self._timer, self._lock_timer):
            self._cancel(tmr)
        self._timer = self._lock_timer = None
        if first and self.p["shutdown_when_done"]:
            # The process ends from its spin loop (nodes/entry.py polls ``finished``); shutting the
            # context down here, inside a timer callback, raced with the rest of that spin.
            self.get_logger().info(f"run of {self.loop.ticks} samples done: shutting down")
            self.health.publish()  # last health report

    # --------------------------------------------------------------------- publish
    def _publish(self, sample: Sample | None) -> None:
        """Publish ``sample`` (the clock in lockstep, the origin before the first one, truth if any)."""
        if sample is None:
            if self.loop.finished:
                self.stop()
            return
        from std_msgs.msg import Header

        stamp = sample.stamp
        if sample.origin is not None:
            origin = Header()
            origin.stamp.sec, origin.stamp.nanosec = sec_to_stamp_fields(sample.origin)
            origin.frame_id = self.epoch
            self.pub_origin.publish(origin)
        if self.pub_clock is not None:
            sec, nanosec = sec_to_stamp_fields(stamp)
            self.pub_clock.publish(stamp_cdr(sec, nanosec))  # rosgraph_msgs/Clock as CDR bytes
            for hook in self.clock_hooks:
                hook(sec * 1_000_000_000 + nanosec)
        r = sample.reading
        msg_state = joint_state_cdr(self.names, r.position, r.velocity, r.effort, stamp)
        published = time.perf_counter()
        self.pub_state.publish(msg_state)
        if sample.truth and self.loop.truth_labels is not None and self.pub_truth.get_subscription_count():
            # lazy publisher (volatile topic: with nobody matched nothing is lost); counted for the bag checks
            self.pub_truth.publish(array_cdr(self.loop.truth_labels, list(sample.truth), stamp))
            self.truth_published += 1
        # latency from the publication; the lockstep timeout from the end of it
        self.loop.mark_published(stamp, published, sent=time.perf_counter())

    # --------------------------------------------------------------------- commands
    def on_command(self, data: bytes) -> None:
        """Validate a command (CDR bytes, raw subscription) and hand it to the loop (latency measured for
        every command); then run the :attr:`idle_hooks`."""
        received = time.perf_counter()
        try:
            self._on_command(data, received)
        finally:
            for hook in self.idle_hooks:
                hook()

    def _on_command(self, data: bytes, received: float) -> None:
        try:
            values, stamp = read_array_cdr(data, self.names)
        except MalformedMessageError as exc:
            self.drops.drop("malformed", str(exc))
            return
        verdict = self.loop.on_command(received, stamp, values.tolist())
        if verdict.reason is not None:
            self.drops.drop(verdict.reason, verdict.detail)
            return
        self.command_rate.tick(steady_now())
        if verdict.sample is not None or self.loop.finished:
            self._publish(verdict.sample)

    def _check_publishers(self) -> None:
        """A second publisher on the command topic: ERROR, and refuse commands while it persists (if set)."""
        self._graph_publishers = self.count_publishers(JOINT_COMMANDS)
        self.loop.check_publishers()

    # --------------------------------------------------------------------- ticking
    def _lockstep_check(self) -> None:
        if self.loop.finished:
            return
        before = self.loop.lockstep_timeouts
        sample = self.loop.lockstep_check(time.perf_counter())
        if sample is not None or self.loop.lockstep_timeouts != before:
            self._publish(sample)

    def _realtime_tick(self) -> None:
        clock = self.clock_now() if self.loop.origin_stamp is None else 0.0  # the node clock: first tick only
        self._publish(self.loop.realtime_tick(time.perf_counter(), clock))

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
        applied = np.asarray(getattr(self.driver, "applied", np.zeros(self.n)), dtype=float)
        out.update(
            lifecycle_state=self.lifecycle_state,
            ticks=self.loop.ticks,
            run_time_s=self.loop.run_time,
            started=self.loop.started,
            waiting_for=self._waiting_for if not self.loop.started else "",
            watchdog_trips=pol.trips,
            watchdog_active=pol.watchdog_active,
            fresh_commands=pol.fresh,
            late_commands=pol.late,
            held_periods=pol.held_periods,
            ramped_periods=pol.ramped_periods,
            zero_periods=pol.zero_periods,
            slewed_periods=pol.slewed_periods,
            saturated_commands=pol.saturated,
            overspeed_cuts=self.loop.overspeed_cuts,
            refused_commands=pol.refused,
            command_publishers=self.loop.publishers_seen,
            latency_p99_ms=p99 * 1e3 if p99 is not None else -1.0,
            latency_max_ms=self.latency.max * 1e3,
            overruns=self.loop.overruns,
            skipped_periods=self.loop.skipped_periods,
            lockstep_timeouts=self.loop.lockstep_timeouts,
            drive_state=self.driver.state.value,
            drive_fault=self.driver.fault,
            applied_effort_max=float(np.max(np.abs(applied))) if applied.size else 0.0,
        )
        return out

    def health_statuses(self) -> list[Status]:
        out = super().health_statuses()
        if self.driver.state is DriverState.ERROR:
            out.append(Status(ERROR, self.driver.fault or "drive in error"))
        if self.loop.multiple_publishers:
            out.append(Status(ERROR, f"{self.loop.publishers_seen} publishers on {JOINT_COMMANDS} "
                                     f"(expected {self.p['command_publishers']})"
                                     + (": commands refused" if self.policy.refusing else "")))
        if self.policy.watchdog_active:
            out.append(Status(WARN, "watchdog: no valid command, effort ramped to zero"))
        if self.loop.started and not self.loop.finished:
            out.append(self.command_rate.update(steady_now()))
        return out
