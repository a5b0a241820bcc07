"""The plant's run loop without ROS: sampling, command acceptance, watchdog, scheduling, logging.

:class:`PlantLoop` is what the ``plant`` node (:mod:`lipschitz_ctl.nodes.plant`)
does between its subscriptions and its publishers, with every time passed in
explicitly (``wall``: a monotonic wall clock [s]; ``clock``: the node clock
[s]) and the command topic's publisher count injected as a function. The node
publishes the :class:`Sample` objects this loop returns and hands it every
command; nothing here imports rclpy.

Sampling
    Sample k is stamped t_k = k·dt in lockstep (the plant owns the clock) and
    t₀ + k·dt in real time, t₀ the node clock at the first tick; stamps are
    rounded to the nanosecond exactly as ``builtin_interfaces/Time`` carries
    them, so a command echoing a stamp matches it bit for bit.

Commands (:meth:`PlantLoop.on_command`)
    Through :class:`~lipschitz_ctl.runtime.command_policy.CommandPolicy`
    (fresh, late, refused; hold → ramp → zero; soft restart), after a
    publisher check: more than ``command_publishers`` publishers on the
    command topic is reported and, with ``refuse_multiple_publishers``, every
    command is refused while it persists (the hold is skipped: the last
    accepted command may be the intruder's).

Lockstep advance rule
    The plant integrates one period and publishes the next sample as soon as
    the command for the current sample (the *fresh* one) is accepted, or when
    ``lockstep_timeout_s`` of wall time has passed without it
    (:meth:`PlantLoop.lockstep_check`; the command policy then holds/ramps).

Real-time rule
    Each tick integrates the period just ended; if the timer fell behind by
    whole periods, those are integrated too with what the policy applies
    (counted as ``skipped_periods``), so simulated time keeps up with the clock.

End of the run
    With ``n_ticks`` = N the run ends once the command for sample N − 1 is
    in: the effort chosen for it is logged, nothing is integrated past t_final.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..drivers.base import JointDriver, JointReading
from ..errors import ConfigError
from .command_policy import CommandPolicy, CommandPolicyConfig, overspeed_guard
from .plant_log import PlantLog
from .ring import LatencyHistogram

#: Published stamps remembered for the latency measurement.
_STAMP_MEMORY = 256


def quantize_stamp(t: float) -> float:
    """``t`` [s] as a ``builtin_interfaces/Time`` carries it (rounded to the ns) and reads back."""
    total = round(t * 1e9)
    return float(total // 1_000_000_000) + 1e-9 * float(total % 1_000_000_000)


@dataclass(frozen=True)
class PlantLoopConfig:
    """Timing, limits and rules of one run of :class:`PlantLoop`.

    Parameters
    ----------
    dt
        Sampling period of the scenario [s] (stamps advance by it).
    period
        Real-time tick period [s] (``1/rate_hz``).
    lockstep
        The plant owns the clock (advance on the fresh command) instead of a wall-clock timer.
    policy
        The command policy's timing and effort limits.
    n_ticks
        Samples in the run (None: until stopped).
    lockstep_timeout_s
        Lockstep: wall time to wait for the fresh command before advancing [s].
    overspeed_fraction
        Overspeed guard: fraction of each joint's velocity trip (0 = off).
    command_publishers
        Publishers expected on the command topic; more is reported.
    refuse_multiple_publishers
        Refuse every command while there are more.
    publish_truth
        Report the driver's ground truth with each sample.
    """

    dt: float
    period: float
    lockstep: bool
    policy: CommandPolicyConfig
    n_ticks: int | None = None
    lockstep_timeout_s: float = 0.5
    overspeed_fraction: float = 0.95
    command_publishers: int = 1
    refuse_multiple_publishers: bool = True
    publish_truth: bool = True

    def __post_init__(self) -> None:
        for name in ("dt", "period", "lockstep_timeout_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ConfigError(f"plant loop {name} must be a finite number > 0, got {v!r}")
        if self.n_ticks is not None and self.n_ticks < 1:
            raise ConfigError(f"plant loop n_ticks must be >= 1 (or None), got {self.n_ticks}")
        if self.command_publishers < 1:
            raise ConfigError(f"plant loop command_publishers must be >= 1, got {self.command_publishers}")
        if not 0.0 <= self.overspeed_fraction <= 1.0:
            raise ConfigError(f"plant loop overspeed_fraction must be in [0, 1], got {self.overspeed_fraction}")


@dataclass(frozen=True)
class Sample:
    """A sample to publish: index k, stamp (ns-exact), the reading and its ground truth.

    ``origin`` is the experiment's t₀ to publish (latched) before this sample, on the first sample only.
    """

    k: int
    stamp: float
    reading: JointReading
    truth: tuple[float, ...]
    origin: float | None = None


@dataclass(frozen=True)
class Verdict:
    """What became of a command: ``reason`` None if accepted (else the drop reason), and the sample
    to publish if the loop advanced on it (lockstep)."""

    reason: str | None
    detail: str = ""
    sample: Sample | None = None


def _quiet(level: str, message: str) -> None:
    """The default event sink: nothing."""


class PlantLoop:
    """One run of the plant: a driver, the command policy and the scheduling rules (module docstring).

    Parameters
    ----------
    driver
        An ACTIVE driver (read and written here only).
    cfg
        The run's rules.
    count_publishers
        Returns the current number of publishers on the command topic (checked at every
        command and before every applied period); None: always one.
    on_event
        Called with ``(level, message)`` (levels ``info``, ``warning``, ``error``) when the
        publisher count crosses the expected number or the driver reports a new fault.
    keep_log, log_capacity
        Keep a :class:`PlantLog` of the last ``log_capacity`` samples.
    """

    def __init__(
        self,
        driver: JointDriver,
        cfg: PlantLoopConfig,
        *,
        count_publishers: Callable[[], int] | None = None,
        on_event: Callable[[str, str], None] = _quiet,
        keep_log: bool = True,
        log_capacity: int = 60_000,
    ) -> None:
        if len(cfg.policy.limits) != len(driver.joint_names):
            raise ConfigError(f"command policy has {len(cfg.policy.limits)} effort limits, the driver "
                              f"{len(driver.joint_names)} joints {list(driver.joint_names)}")
        self.driver = driver
        self.cfg = cfg
        self.n = len(driver.joint_names)
        self.policy = CommandPolicy(cfg.policy)
        self._count_publishers = count_publishers if count_publishers is not None else (lambda: 1)
        self._event = on_event
        self.keep_log = keep_log
        self.log = PlantLog(self.n, max(1, int(log_capacity)))
        self.latency = LatencyHistogram()
        self.truth_labels: tuple[str, ...] | None = None
        self._trip = [float(v) for v in driver.limits.velocity]
        self._last_velocity: list[float] | None = None
        self._published_at: dict[float, float] = {}
        self._published_order: deque[float] = deque()
        self._fault_seen = ""
        # run state
        self.k = 0
        self.started = False
        self.finished = False
        self.current_stamp: float | None = None
        self.origin_stamp: float | None = None
        self._t0_stamp: float | None = None
        self._t0_wall: float | None = None
        self._wait_since: float | None = None
        # counters
        self.ticks = 0
        self.lockstep_timeouts = 0
        self.overspeed_cuts = 0
        self.overruns = 0
        self.skipped_periods = 0
        self.publishers_seen = 1
        self.multiple_publishers = False

    # ------------------------------------------------------------------------ start / stop
    def start(self, wall: float) -> Sample | None:
        """Begin the run at wall time ``wall``: lockstep returns sample 0 (with origin 0); real time
        returns None (its first tick samples). Raises if already started."""
        if self.started:
            raise ConfigError("the plant loop was already started (one run per loop)")
        self.started = True
        if not self.cfg.lockstep:
            return None
        self._wait_since = wall
        return self._sample(self.driver.read(), clock=0.0)

    def stop(self) -> None:
        """End the run (idempotent); later commands are refused as ``not_running``."""
        self.finished = True

    @property
    def done(self) -> bool:
        """True once the command for the last sample (k = N − 1) is in: stop, do not integrate."""
        return self.cfg.n_ticks is not None and self.k + 1 >= self.cfg.n_ticks

    @property
    def run_time(self) -> float:
        """Simulated time of the current sample, k·dt [s]."""
        return self.k * self.cfg.dt

    # ----------------------------------------------------------------------------- samples
    def _sample(self, reading: JointReading, *, clock: float) -> Sample:
        origin = None
        if self.cfg.lockstep:
            if self.origin_stamp is None:
                self.origin_stamp = origin = quantize_stamp(0.0)
            stamp = self.k * self.cfg.dt
        else:
            if self._t0_stamp is None:
                self._t0_stamp = clock
                self.origin_stamp = origin = quantize_stamp(clock)
            stamp = self._t0_stamp + self.k * self.cfg.dt
        stamp = quantize_stamp(stamp)
        self.current_stamp = stamp
        self.policy.sample(stamp)
        truth: tuple[float, ...] = ()
        if self.cfg.publish_truth and reading.truth:
            if self.truth_labels is None:
                self.truth_labels = tuple(reading.truth)
            truth = tuple(float(reading.truth[k]) for k in self.truth_labels)
        if self.keep_log:
            self.log.add_sample(stamp, self.k, reading, list(truth))
        self._last_velocity = reading.velocity.tolist()
        self.ticks += 1
        return Sample(self.k, stamp, reading, truth, origin)

    def mark_published(self, stamp: float, wall: float, *, sent: float | None = None) -> None:
        """The sample stamped ``stamp`` went out at wall time ``wall`` (command latency is measured from it);
        ``sent``: when its messages were all published (lockstep: the timeout counts from then, default ``wall``)."""
        if self.cfg.lockstep and stamp == self.current_stamp:
            self._wait_since = wall if sent is None else sent
        self._published_at[stamp] = wall
        self._published_order.append(stamp)
        if len(self._published_order) > _STAMP_MEMORY:
            self._published_at.pop(self._published_order.popleft(), None)

    # ---------------------------------------------------------------------------- commands
    def on_command(self, wall: float, stamp: float, values: Sequence[float]) -> Verdict:
        """A validated command (efforts in joint order) for the sample ``stamp``, received at ``wall``.

        Returns the verdict; in lockstep, the sample to publish next when it was the fresh command.
        """
        published = self._published_at.get(stamp)
        if published is not None:
            self.latency.add(wall - published)
        self.check_publishers()  # every command: a second publisher is refused from its first message
        if self.finished or not self.started:
            return Verdict("not_running", f"command stamped {stamp:.6f} "
                           + ("after the run ended" if self.finished else "before the run started"))
        why = self.policy.offer(stamp, list(values))
        if why is not None:
            return Verdict(why, self.policy.detail)
        if self.cfg.lockstep and self.policy.fresh_pending:
            return Verdict(None, "", self.advance(wall, publishers_checked=True))
        return Verdict(None)

    def check_publishers(self) -> None:
        """Judge the command topic's publisher count: report a change, refuse commands while there are too many."""
        n = int(self._count_publishers())
        self.publishers_seen = n
        expected = self.cfg.command_publishers
        multiple = n > expected
        refuse_cfg = self.cfg.refuse_multiple_publishers
        if multiple and not self.multiple_publishers:
            self._event("error", f"{n} publishers on the command topic (expected {expected}): "
                        + ("refusing every command while they persist" if refuse_cfg
                           else "commands still accepted (refuse_multiple_publishers is false)"))
        elif self.multiple_publishers and not multiple:
            self._event("info", f"{n} publisher(s) on the command topic again: commands accepted")
        refuse = multiple and refuse_cfg
        if refuse and not self.policy.refusing:
            self.policy.cut()  # no hold, and the pending command is dropped: it may already be the intruder's
        self.multiple_publishers = multiple
        self.policy.refusing = refuse

    # --------------------------------------------------------------------------- applying
    def _guarded(self, effort: list[float]) -> list[float]:
        """``effort`` through the overspeed guard (on the drive velocities of the last sample)."""
        if self._last_velocity is None:
            return effort
        out, cut = overspeed_guard(effort, self._last_velocity, self._trip, self.cfg.overspeed_fraction)
        if cut:
            self.overspeed_cuts += 1
        return out

    def _apply(self, publishers_checked: bool = False) -> list[float]:
        if not publishers_checked:  # once more at the tick: a command accepted in the discovery race is dropped
            self.check_publishers()
        effort, kind = self.policy.effort()
        effort = self._guarded(effort)
        if self.keep_log:
            self.log.add_period(effort, kind)
        self.driver.write(effort)
        return effort

    def _apply_and_read(self, publishers_checked: bool = False) -> JointReading:
        self._apply(publishers_checked)
        self.k += 1
        reading = self.driver.read()
        fault = self.driver.fault
        if fault and fault != self._fault_seen:
            self._fault_seen = fault
            self._event("error", fault)
        elif not fault:
            self._fault_seen = ""
        return reading

    def _finish(self) -> None:
        """Log the effort chosen for the final sample and stop; never integrate past t_final."""
        effort, kind = self.policy.effort()
        if self.keep_log:
            self.log.add_period(effort, kind)
        self.stop()

    # --------------------------------------------------------------------------- lockstep
    def advance(self, wall: float, *, publishers_checked: bool = False) -> Sample | None:
        """Lockstep: integrate one period and return the next sample (None once the run is over).

        ``publishers_checked``: the command topic's publishers were judged in this same call (the fresh
        command's :meth:`on_command`), so the tick's own check is skipped.
        """
        if self.finished:
            return None
        if self.done:
            self._finish()
            return None
        sample = self._sample(self._apply_and_read(publishers_checked), clock=0.0)
        self._wait_since = wall
        return sample

    def lockstep_check(self, wall: float) -> Sample | None:
        """Lockstep: advance without the fresh command once ``lockstep_timeout_s`` has passed since the
        last sample (counted); None if not yet (or not running)."""
        if self.finished or self._wait_since is None:
            return None
        if wall - self._wait_since >= self.cfg.lockstep_timeout_s:
            self.lockstep_timeouts += 1
            return self.advance(wall)
        return None

    # -------------------------------------------------------------------------- real time
    def realtime_tick(self, wall: float, clock: float) -> Sample | None:
        """Real time: the timer fired at ``wall`` (node clock ``clock``); the sample to publish, or None."""
        if self.finished:
            return None
        period = self.cfg.period
        if self._t0_wall is None:
            self._t0_wall = wall
            if self.keep_log:
                self.log.add_tick(wall, 0.0)
            return self._sample(self.driver.read(), clock=clock)
        lateness = wall - (self._t0_wall + self.k * period + period)
        if lateness > period:
            self.overruns += 1
        if self.keep_log:
            self.log.add_tick(wall, lateness)
        # The simulated physics runs on wall time: if the timer fell behind by whole periods,
        # integrate them too (with what the command policy applies), so that simulated time keeps
        # up with the clock the other nodes stamp and evaluate their references with.
        behind = int((wall - self._t0_wall) / period + 0.5) - (self.k + 1)
        if behind > 0 and not self.done:
            for _ in range(behind):
                effort, _kind = self.policy.effort()
                self.driver.write(self._guarded(effort))
                self.k += 1
                self.skipped_periods += 1
                if self.done:
                    break
        if self.done:
            self._finish()
            return None
        return self._sample(self._apply_and_read(), clock=clock)
