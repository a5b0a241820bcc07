"""``large_scale_plant``: the interconnected plant of Chapter 3 as one managed node behind its driver.

Publishes each subsystem's output on its own topic ``/subsystem_<i>/y``
(labelled ``Float64MultiArray`` + stamp), the whole state on
``/plant/ground_truth`` (simulation only), ``/plant/origin``, ``/clock``
(lockstep) and ``/diagnostics``; subscribes ``/subsystem_<i>/u`` of every
subsystem. The inputs of one sample are gathered per stamp; once every
subsystem's uᵢ for it is in, the stacked u goes through the same pure
:class:`~lipschitz_ctl.runtime.plant_loop.PlantLoop` as the ``plant`` node
(acceptance, watchdog hold → ramp → zero, lockstep advance, real-time
catch-up). A sample some subsystem never answers is covered by the watchdog
(lockstep: after ``lockstep_timeout_s``). Lifecycle as the ``plant`` node:
configure → driver + topics, activate → run, deactivate → zero input,
cleanup → released.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from std_msgs.msg import Float64MultiArray

from msg_utils.conversions import make_array, read_array, sec_to_stamp_fields
from msg_utils.errors import MalformedMessageError
from msg_utils.qos import topic_qos
from msg_utils.topics import CLOCK, DIAGNOSTICS, GROUND_TRUTH, ORIGIN, subsystem_input, subsystem_output

from ..drivers.base import DriverState
from ..drivers.large_scale import LargeScaleDriver
from ..runtime.command_policy import CommandPolicyConfig
from ..runtime.health import ERROR, DropWindow, Status, worst
from ..runtime.origin import new_epoch
from ..runtime.plant_loop import PlantLoop, PlantLoopConfig, Sample
from .common import DropCounter, Health
from .subsystem_controller import input_labels, output_labels

_OK = TransitionCallbackReturn.SUCCESS


class LargeScalePlantNode(LifecycleNode):
    """The interconnected plant (3.7): one node, N output topics, N input topics (module docstring).

    Parameters
    ----------
    driver
        The simulated interconnected system (UNCONFIGURED; configured at ``configure``).
    mode
        ``lockstep`` (the plant owns ``/clock``) or ``realtime``.
    n_ticks
        Samples in the run (None: until stopped).
    lockstep_timeout_s
        Lockstep: wall time to wait for every uᵢ of a sample before the watchdog advances.
    hold_s, ramp_s, restart_ramp_s, max_age_s
        The command policy's timing (as the ``plant`` node's parameters).
    keep_log, log_capacity
        Keep the run's :class:`~lipschitz_ctl.runtime.plant_log.PlantLog`.
    scenario
        Prefix of the epoch id published on ``/plant/origin``.
    kwargs
        Passed to ``rclpy.lifecycle.LifecycleNode`` (``context``, ``parameter_overrides``).
    """

    def __init__(self, *, driver: LargeScaleDriver, mode: str = "lockstep", n_ticks: int | None = None,
                 lockstep_timeout_s: float = 0.5, hold_s: float = 0.02, ramp_s: float = 0.05,
                 restart_ramp_s: float = 0.1, max_age_s: float = 0.02, keep_log: bool = True,
                 log_capacity: int = 60_000, diagnostics_period_s: float = 1.0, scenario: str = "large-scale",
                 node_name: str = "large_scale_plant", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.driver = driver
        self.mode = mode
        self.lockstep = mode == "lockstep"
        self.N = driver.N
        self.y_labels = [output_labels(i + 1, driver.C[i].shape[0]) for i in range(self.N)]
        self.u_labels = [input_labels(i + 1, driver.m[i]) for i in range(self.N)]
        self.loop_cfg = PlantLoopConfig(
            dt=driver.dt, period=driver.dt, lockstep=self.lockstep,
            policy=CommandPolicyConfig(period=driver.dt, limits=tuple(float(v) for v in driver.limits.effort),
                                       hold_s=hold_s, ramp_s=ramp_s, restart_ramp_s=restart_ramp_s,
                                       max_age_s=max_age_s),
            n_ticks=n_ticks, lockstep_timeout_s=lockstep_timeout_s, overspeed_fraction=0.0,
        )
        self.keep_log = keep_log
        self.log_capacity = log_capacity
        self.loop = self._new_loop()
        self.epoch = new_epoch(scenario)  # the bag's /plant/origin tells replay which scenario it was
        self.drops = DropCounter(self.get_logger())
        self._drop_window = DropWindow()
        self.health = Health(self, self.health_values, self.health_status, period_s=diagnostics_period_s,
                             qos=topic_qos(DIAGNOSTICS, mode))
        from rclpy.task import Future

        self.done = Future()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.pub_y: list[Any] = []
        self.sub_u: list[Any] = []
        self.pub_truth: Any = None
        self.pub_origin: Any = None
        self.pub_clock: Any = None
        self._timer: Any = None
        self._pending: dict[float, dict[int, list[float]]] = {}

    def _new_loop(self) -> PlantLoop:
        return PlantLoop(self.driver, self.loop_cfg, count_publishers=self._max_publishers,
                         on_event=self._on_loop_event, keep_log=self.keep_log, log_capacity=self.log_capacity)

    def _max_publishers(self) -> int:
        return max((s.get_publisher_count() for s in self.sub_u), default=1) or 1

    def _on_loop_event(self, level: str, message: str) -> None:
        log = self.get_logger()
        if level == "error":
            log.error(message)
        else:
            log.info(message)

    @property
    def lifecycle_state(self) -> str:
        """The managed node's state label."""
        return str(self._state_machine.current_state[1])

    # ------------------------------------------------------------------------- lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Configure the driver; create the N output publishers and N input subscriptions."""
        from rosgraph_msgs.msg import Clock as ClockMsg
        from std_msgs.msg import Header

        self.driver.configure()
        self.pub_y = [self.create_publisher(Float64MultiArray, subsystem_output(i + 1),
                                            topic_qos(subsystem_output(i + 1), self.mode)) for i in range(self.N)]
        self.sub_u = [self.create_subscription(Float64MultiArray, subsystem_input(i + 1), self._input_callback(i),
                                               topic_qos(subsystem_input(i + 1), self.mode)) for i in range(self.N)]
        self.pub_truth = self.create_publisher(Float64MultiArray, GROUND_TRUTH, topic_qos(GROUND_TRUTH, self.mode))
        self.pub_origin = self.create_publisher(Header, ORIGIN, topic_qos(ORIGIN, self.mode))
        self.pub_clock = self.create_publisher(ClockMsg, CLOCK, topic_qos(CLOCK, self.mode)) if self.lockstep else None
        return _OK

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Activate the driver and start the run: publish the first sample (lockstep) or start the timer."""
        self.driver.activate()
        if self.lockstep:
            self._publish(self.loop.start(time.perf_counter()))
            self._timer = self.create_timer(min(0.005, self.loop_cfg.lockstep_timeout_s / 4), self._lockstep_check,
                                            clock=self._steady)
        else:
            self.loop.start(time.perf_counter())
            self._timer = self.create_timer(self.driver.dt, self._realtime_tick, clock=self._steady)
        return _OK

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """End the run; zero input (the driver is deactivated)."""
        self.stop()
        if self.driver.state is DriverState.ACTIVE:
            self.driver.deactivate()
        return _OK

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Release the topics and the driver."""
        for pub in [*self.pub_y, self.pub_truth, self.pub_origin, self.pub_clock]:
            if pub is not None:
                self.destroy_publisher(pub)
        for sub in self.sub_u:
            self.destroy_subscription(sub)
        self.pub_y, self.sub_u = [], []
        self.pub_truth = self.pub_origin = self.pub_clock = None
        if self.driver.state is DriverState.INACTIVE:
            self.driver.cleanup()
        return _OK

    def stop(self) -> None:
        """Stop ticking (idempotent)."""
        self.loop.stop()
        if not self.done.done():
            self.done.set_result(self.loop.k)
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None

    # ---------------------------------------------------------------------------- inputs
    def _input_callback(self, i: int) -> Any:
        def cb(msg: Any) -> None:
            self.on_input(i, msg)

        return cb

    def on_input(self, i: int, msg: Any) -> None:
        """uᵢ for the sample ``stamp``; once every subsystem's is in, the stacked u goes to the loop."""
        try:
            values, stamp = read_array(msg, self.u_labels[i])
        except MalformedMessageError as exc:
            self.drops.drop("malformed", str(exc))
            return
        cur = self.loop.current_stamp
        if cur is not None and stamp < cur - self.loop_cfg.policy.max_age_s - 1e-9:
            self.drops.drop("stale", f"u{i + 1} for {stamp:.6f}, the current sample is {cur:.6f}")
            return
        got = self._pending.setdefault(stamp, {})
        got[i] = values.tolist()
        if len(got) < self.N:
            return
        del self._pending[stamp]
        for old in [s for s in self._pending if s < stamp]:  # incomplete older samples: never complete now
            del self._pending[old]
        u = [v for j in range(self.N) for v in got[j]]
        verdict = self.loop.on_command(time.perf_counter(), stamp, u)
        if verdict.reason is not None:
            self.drops.drop(verdict.reason, verdict.detail)
            return
        if verdict.sample is not None or self.loop.finished:
            self._publish(verdict.sample)

    # ---------------------------------------------------------------------------- ticking
    def _lockstep_check(self) -> None:
        if self.loop.finished:
            return
        before = self.loop.lockstep_timeouts
        sample = self.loop.lockstep_check(time.perf_counter())
        if sample is not None or self.loop.lockstep_timeouts != before:
            self._publish(sample)

    def _realtime_tick(self) -> None:
        clock = self.get_clock().now().nanoseconds * 1e-9 if self.loop.origin_stamp is None else 0.0
        self._publish(self.loop.realtime_tick(time.perf_counter(), clock))

    def _publish(self, sample: Sample | None) -> None:
        if sample is None:
            if self.loop.finished:
                self.stop()
            return
        from rosgraph_msgs.msg import Clock as ClockMsg
        from std_msgs.msg import Header

        stamp = sample.stamp
        if sample.origin is not None:
            origin = Header()
            origin.stamp.sec, origin.stamp.nanosec = sec_to_stamp_fields(sample.origin)
            origin.frame_id = self.epoch
            self.pub_origin.publish(origin)
        if self.pub_clock is not None:
            msg = ClockMsg()
            msg.clock.sec, msg.clock.nanosec = sec_to_stamp_fields(stamp)
            self.pub_clock.publish(msg)
        y = sample.reading.position
        published = time.perf_counter()
        j = 0
        for i, pub in enumerate(self.pub_y):
            width = len(self.y_labels[i])
            pub.publish(make_array(self.y_labels[i], y[j : j + width], stamp))
            j += width
        if sample.truth and self.loop.truth_labels is not None:
            self.pub_truth.publish(make_array(self.loop.truth_labels, list(sample.truth), stamp))
        self.loop.mark_published(stamp, published, sent=time.perf_counter())

    # ---------------------------------------------------------------------------- health
    def health_values(self) -> dict[str, Any]:
        """Numbers on /diagnostics."""
        pol = self.loop.policy
        out: dict[str, Any] = {
            "mode": self.mode, "subsystems": self.N, "lifecycle_state": self.lifecycle_state,
            "ticks": self.loop.ticks, "run_time_s": self.loop.run_time, "fresh_commands": pol.fresh,
            "watchdog_trips": pol.trips, "lockstep_timeouts": self.loop.lockstep_timeouts,
            "drive_state": self.driver.state.value,
            "applied_input_max": float(np.max(np.abs(self.driver.applied))) if self.driver.applied.size else 0.0,
            "dropped": self.drops.total,
        }
        out.update({f"dropped.{k}": v for k, v in self.drops.counts.items()})
        return out

    def health_status(self) -> Status:
        """Drops since the last report, multiple publishers, watchdog."""
        out = [self._drop_window.update(self.drops.counts)]
        if self.loop.multiple_publishers:
            out.append(Status(ERROR, f"{self.loop.publishers_seen} publishers on a subsystem input topic"))
        return worst(out)

