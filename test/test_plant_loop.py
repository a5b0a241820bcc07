"""The plant's run loop without ROS (lipschitz_ctl.runtime.plant_loop): explicit time, injected publisher count.

A unit-mass joint per axis (q'' = effort, integrated exactly over each period) stands in for the
drive, so every sample the loop produces can be checked against a closed-form computation here.
"""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.drivers.base import JointLimits, JointReading, LifecycleDriver
from lipschitz_ctl.errors import ConfigError
from lipschitz_ctl.runtime.command_policy import CommandPolicyConfig
from lipschitz_ctl.runtime.plant_loop import PlantLoop, PlantLoopConfig, quantize_stamp
from msg_utils.conversions import sec_to_stamp_fields

DT = 0.002
LIMITS = (240.0, 40.0)
TRIP = (10.0, 20.0)  # velocity trips [rad/s]


class UnitMass(LifecycleDriver):
    """q'' = u per joint, exact over a period with u held: q += v dt + u dt²/2, v += u dt."""

    def __init__(self) -> None:
        super().__init__(("base", "elbow"), JointLimits(np.array(LIMITS), np.array(TRIP)), DT)
        self.q = np.zeros(2)
        self.v = np.zeros(2)
        self.t = 0.0
        self.writes = 0

    def _on_read(self) -> JointReading:
        return JointReading(self.t, self.q.copy(), self.v.copy(), self.applied.copy(), {"q_base": float(self.q[0])})

    def _on_write(self, applied: np.ndarray) -> None:
        self.q = self.q + self.v * DT + 0.5 * applied * DT**2
        self.v = self.v + applied * DT
        self.t += DT
        self.writes += 1


def make(*, lockstep: bool = True, n_ticks: int | None = None, publishers: list[int] | None = None,
         events: list[tuple[str, str]] | None = None, **kw) -> tuple[PlantLoop, UnitMass]:
    drv = UnitMass()
    drv.configure()
    drv.activate()
    pol = CommandPolicyConfig(period=DT, limits=LIMITS, hold_s=0.02, ramp_s=0.05, restart_ramp_s=0.1,
                              max_age_s=kw.pop("max_age_s", 0.02))
    cfg = PlantLoopConfig(dt=DT, period=DT, lockstep=lockstep, policy=pol, n_ticks=n_ticks, **kw)
    count = publishers if publishers is not None else [1]
    loop = PlantLoop(drv, cfg, count_publishers=lambda: count[0],
                     on_event=(lambda lvl, msg: events.append((lvl, msg))) if events is not None else
                     (lambda lvl, msg: None))
    return loop, drv


def test_stamps_are_the_nanosecond_values_a_message_carries():
    for t in (0.0, DT, 3 * DT, 1234.567891234, 0.1 + 0.2):
        sec, nsec = sec_to_stamp_fields(t)
        assert quantize_stamp(t) == float(sec) + 1e-9 * float(nsec)
    assert quantize_stamp(11 * DT) == 0.022000000000000002 != 11 * DT  # k dt is not what the wire carries


def test_lockstep_advances_on_the_fresh_command_and_matches_exact_integration():
    loop, drv = make(n_ticks=50)
    s0 = loop.start(wall=0.0)
    assert s0 is not None and s0.k == 0 and s0.stamp == 0.0 and s0.origin == 0.0 and s0.truth == (0.0,)
    assert loop.truth_labels == ("q_base",)
    rng = np.random.default_rng(7)
    u = rng.uniform(-30.0, 30.0, size=(49, 2))
    q, v = np.zeros(2), np.zeros(2)
    stamp = s0.stamp
    for k in range(49):
        verdict = loop.on_command(wall=0.001 * k, stamp=stamp, values=u[k].tolist())
        assert verdict.reason is None and verdict.sample is not None
        q, v = q + v * DT + 0.5 * u[k] * DT**2, v + u[k] * DT  # independent closed form
        s = verdict.sample
        assert s.k == k + 1 and s.stamp == quantize_stamp((k + 1) * DT) and s.origin is None
        np.testing.assert_allclose(s.reading.position, q, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(s.reading.velocity, v, rtol=1e-12, atol=1e-15)
        assert np.array_equal(s.reading.effort, u[k])  # within limits: the command is applied unchanged
        stamp = s.stamp
    assert loop.ticks == 50 and drv.writes == 49 and not loop.finished
    # the command for the last sample (k = 49) ends the run without integrating past t_final
    last = loop.on_command(wall=1.0, stamp=stamp, values=[1.0, 1.0])
    assert last.reason is None and last.sample is None and loop.finished and drv.writes == 49
    assert loop.log.kind == ["fresh"] * 50 and len(loop.log) == 50
    assert loop.on_command(wall=1.1, stamp=stamp, values=[1.0, 1.0]).reason == "not_running"


def test_lockstep_timeout_advances_with_the_hold_then_the_watchdog_ramps_to_zero():
    loop, drv = make(lockstep_timeout_s=0.5)
    s = loop.start(wall=10.0)
    s = loop.on_command(10.001, s.stamp, [200.0, 30.0]).sample
    assert loop.lockstep_check(10.4) is None and loop.lockstep_timeouts == 0  # not yet: 0.399 s < 0.5 s
    wall = 10.001
    samples = []
    for _ in range(40):  # the controller is gone: every period advances on the timeout
        wall += 0.6
        samples.append(loop.lockstep_check(wall))
    assert all(x is not None for x in samples) and loop.lockstep_timeouts == 40
    kinds = loop.log.kind[1:]
    assert kinds[:10] == ["hold"] * 10 and kinds[10:34] == ["ramp"] * 24 and kinds[34:] == ["zero"] * 6
    assert np.all(loop.log.commanded[1:11] == [200.0, 30.0])
    assert loop.policy.trips == 1 and loop.policy.watchdog_active and np.all(drv.applied == 0.0)
    # the controller returns: soft restart from zero, the j-th period gets j/50 of the command (0.1 s)
    stamp = samples[-1].stamp
    for _ in range(5):
        stamp = loop.on_command(wall, stamp, [200.0, -30.0]).sample.stamp
    assert loop.log.kind[-5:] == ["slew"] * 5
    np.testing.assert_allclose(loop.log.commanded[-1], [200.0 * 5 / 50, -30.0 * 5 / 50], rtol=1e-12)
    assert not loop.policy.watchdog_active


def test_a_command_for_an_older_sample_is_late_and_no_advance_in_lockstep():
    loop, _ = make(max_age_s=0.02)
    s0 = loop.start(0.0)
    s1 = loop.lockstep_check(1.0)  # timed out: sample 1 published without a command for sample 0
    v = loop.on_command(1.01, s0.stamp, [5.0, 5.0])  # the command for sample 0, one period late
    assert v.reason is None and v.sample is None and loop.policy.late == 1  # late: no advance
    assert loop.on_command(1.02, s0.stamp, [6.0, 6.0]).reason == "duplicate"
    assert loop.on_command(1.03, s1.stamp + DT, [6.0, 6.0]).reason == "future"
    s2 = loop.lockstep_check(2.0)
    assert s2 is not None and loop.log.kind[-1] == "late" and np.array_equal(s2.reading.effort, [5.0, 5.0])


def test_realtime_first_tick_sets_the_origin_and_skipped_periods_are_integrated():
    loop, drv = make(lockstep=False, n_ticks=100)
    assert loop.start(wall=50.0) is None  # real time: the first tick samples
    s0 = loop.realtime_tick(wall=50.0, clock=1000.0)
    assert s0.k == 0 and s0.origin == quantize_stamp(1000.0) and s0.stamp == quantize_stamp(1000.0)
    s1 = loop.realtime_tick(50.0 + DT, 1000.0 + DT)
    assert s1.k == 1 and s1.stamp == quantize_stamp(1000.0 + DT) and loop.overruns == 0
    # the timer stalls: the next tick comes 4.2 periods later; 3 whole periods are integrated unsampled
    s = loop.realtime_tick(50.0 + 5.2 * DT, 1000.0 + 5.2 * DT)
    assert loop.skipped_periods == 3 and s.k == 5 and drv.writes == 5 and loop.overruns == 1
    assert s.stamp == quantize_stamp(1000.0 + 5 * DT)  # stamps stay on the grid t0 + k dt
    np.testing.assert_allclose(loop.log.lateness, [0.0, 0.0, 3.2 * DT], atol=1e-12)


def test_realtime_run_ends_after_n_ticks_without_integrating_past_t_final():
    loop, drv = make(lockstep=False, n_ticks=3)
    loop.start(0.0)
    stamps = []
    for k in range(5):
        s = loop.realtime_tick(k * DT, k * DT)
        stamps.append(None if s is None else s.k)
    assert stamps == [0, 1, 2, None, None] and loop.finished and drv.writes == 2


def test_a_second_publisher_refuses_every_command_and_skips_the_hold():
    events: list[tuple[str, str]] = []
    count = [1]
    loop, _ = make(publishers=count, events=events)
    s = loop.start(0.0)
    for _ in range(5):
        s = loop.on_command(0.0, s.stamp, [100.0, 0.0]).sample
    count[0] = 2  # an intruder appears on the command topic
    v = loop.on_command(0.1, s.stamp, [100.0, 0.0])
    assert v.reason == "refused" and "multiple publishers" in v.detail and loop.multiple_publishers
    assert events == [("error", "2 publishers on the command topic (expected 1): refusing every command "
                                "while they persist")]
    s = loop.lockstep_check(1.0)
    assert loop.log.kind[-1] == "ramp"  # cut: no hold, ramping from the first period on
    count[0] = 1  # gone again
    v = loop.on_command(1.1, s.stamp, [100.0, 0.0])
    assert v.reason is None and events[-1] == ("info", "1 publisher(s) on the command topic again: commands accepted")
    assert loop.policy.refused == 1


def test_a_second_publisher_is_only_reported_when_refusal_is_off():
    events: list[tuple[str, str]] = []
    loop, _ = make(publishers=[3], events=events, refuse_multiple_publishers=False, command_publishers=2)
    s = loop.start(0.0)
    assert loop.on_command(0.0, s.stamp, [1.0, 1.0]).reason is None
    assert events == [("error", "3 publishers on the command topic (expected 2): commands still accepted "
                                "(refuse_multiple_publishers is false)")]


def test_commands_before_the_start_are_not_running_and_latency_is_measured_from_publication():
    loop, _ = make()
    assert loop.on_command(0.0, 0.0, [0.0, 0.0]).reason == "not_running"
    s = loop.start(0.0)
    loop.mark_published(s.stamp, 5.000)
    loop.on_command(5.003, s.stamp, [0.0, 0.0])
    assert loop.latency.count == 1 and np.isclose(loop.latency.max, 0.003)
    with pytest.raises(ConfigError, match="already started"):
        loop.start(6.0)


def test_overspeed_guard_cuts_accelerating_effort_near_the_trip():
    loop, drv = make(overspeed_fraction=0.5)
    drv.v = np.array([6.0, -1.0])  # base above 0.5 * 10 rad/s
    s = loop.start(0.0)
    s = loop.on_command(0.0, s.stamp, [50.0, 5.0]).sample
    assert np.array_equal(s.reading.effort, [0.0, 5.0]) and loop.overspeed_cuts == 1
    s = loop.on_command(0.0, s.stamp, [-50.0, 5.0]).sample  # braking passes
    assert np.array_equal(s.reading.effort, [-50.0, 5.0]) and loop.overspeed_cuts == 1


def test_the_loop_configuration_is_validated():
    pol = CommandPolicyConfig(period=DT, limits=LIMITS)
    with pytest.raises(ConfigError, match=r"plant loop dt must be a finite number > 0, got 0\.0"):
        PlantLoopConfig(dt=0.0, period=DT, lockstep=True, policy=pol)
    with pytest.raises(ConfigError, match="n_ticks must be >= 1"):
        PlantLoopConfig(dt=DT, period=DT, lockstep=True, policy=pol, n_ticks=0)
    with pytest.raises(ConfigError, match=r"overspeed_fraction must be in \[0, 1\], got 1.5"):
        PlantLoopConfig(dt=DT, period=DT, lockstep=True, policy=pol, overspeed_fraction=1.5)
    drv = UnitMass()
    cfg = PlantLoopConfig(dt=DT, period=DT, lockstep=True, policy=CommandPolicyConfig(period=DT, limits=(1.0,)))
    with pytest.raises(ConfigError, match="1 effort limits, the driver 2 joints"):
        PlantLoop(drv, cfg)


def test_the_lockstep_timeout_counts_from_the_end_of_the_publication():
    loop, _ = make(lockstep_timeout_s=0.5)
    s = loop.start(wall=0.0)
    loop.mark_published(s.stamp, 0.1, sent=0.3)  # publishing took 0.2 s
    assert loop.lockstep_check(0.75) is None  # 0.45 s after the publication ended
    assert loop.lockstep_check(0.8) is not None and loop.lockstep_timeouts == 1
