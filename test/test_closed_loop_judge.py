"""ClosedLoopJudge (lipschitz_ctl.runtime.closed_loop): was the applied effort the controller's command?

Checked on hand-made sequences and against the plant's own record: a PlantLoop with its command
policy runs a controller that goes away and comes back, and the judge, fed only what the
estimator node sees (the published commands and the joint states' applied efforts), must call
closed exactly the periods the policy applied a fresh or late command.
"""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.errors import ConfigError
from lipschitz_ctl.runtime.closed_loop import ClosedLoopJudge
from lipschitz_ctl.runtime.plant_loop import quantize_stamp

DT = 0.002


def s(k: int) -> float:
    return quantize_stamp(k * DT)


def test_fresh_commands_are_closed_whatever_the_order_of_arrival():
    rng = np.random.default_rng(3)
    u = rng.uniform(-240.0, 240.0, size=200)
    for command_first in (True, False):
        j = ClosedLoopJudge(DT)
        assert j.sample(s(0), [0.0, 0.0], first=True)
        for k in range(1, 200):  # sample k applied the command for sample k-1
            if command_first:
                j.command(s(k - 1), [u[k - 1], 4.0])
                assert j.sample(s(k), [u[k - 1], 4.0])
            else:  # the joint state overtook the command: undecided, the last verdict stands
                assert j.sample(s(k), [u[k - 1], 4.0])
                j.command(s(k - 1), [u[k - 1], 4.0])
                assert j.closed
        assert j.open_samples == 0


def test_a_held_command_is_open_and_a_late_one_closed():
    j = ClosedLoopJudge(DT)
    j.sample(s(0), [0.0, 0.0], first=True)
    j.command(s(0), [10.0, 0.0])
    assert j.sample(s(1), [10.0, 0.0])
    # the command for sample 1 missed the plant: it held 10.0 over the period before sample 2
    assert j.sample(s(2), [10.0, 0.0])  # undecided yet: nothing stamped >= s(1) has come
    j.command(s(1), [11.0, 0.0])  # ... now it has: held, open
    assert not j.closed and j.open_samples == 1
    # the late command for sample 1 applied before sample 3 (the one for sample 2 missing too)
    j.command(s(3), [13.0, 0.0])
    assert j.sample(s(3), [11.0, 0.0]) and j.open_samples == 1
    # held again (11.0 matched already): open
    assert not j.sample(s(4), [11.0, 0.0])


def test_a_ramp_a_blend_and_zero_are_open():
    j = ClosedLoopJudge(DT)
    j.sample(s(0), [0.0, 0.0], first=True)
    for k, applied in ((1, 96.0), (2, 0.0), (3, 4.8)):  # ramping 100 -> 0, zero, blending 240 in
        j.command(s(k - 1), [100.0 if k == 1 else 240.0, 0.0])
        assert not j.sample(s(k), [applied, 0.0])
    assert j.open_samples == 3


def test_equal_consecutive_commands_are_not_a_hold():
    j = ClosedLoopJudge(DT)
    j.sample(s(0), [0.0, 0.0], first=True)
    for k in range(1, 20):  # saturated: 240 N m every period, each one fresh
        j.command(s(k - 1), [240.0, 4.0])
        assert j.sample(s(k), [240.0, 4.0])
    assert j.open_samples == 0


def test_an_effort_the_overspeed_guard_cut_is_open():
    from test_plant_loop import make

    loop, _ = make()
    judge = ClosedLoopJudge(DT)
    sample = loop.start(wall=0.0)
    judge.sample(sample.stamp, sample.reading.effort.tolist(), first=True)
    for k in range(40):  # full base torque: the unit mass passes 95 % of its 10 rad/s trip in 20 periods
        judge.command(sample.stamp, [240.0, 0.0])
        sample = loop.on_command(float(k), sample.stamp, [240.0, 0.0]).sample
        closed = judge.sample(sample.stamp, sample.reading.effort.tolist())
        assert closed == (sample.reading.effort[0] == 240.0)
    assert loop.overspeed_cuts > 0 and judge.open_samples == loop.overspeed_cuts


def test_the_waiting_samples_are_bounded_and_reset_forgets_everything():
    j = ClosedLoopJudge(DT, capacity=4)
    j.sample(s(0), [0.0, 0.0], first=True)
    for k in range(1, 11):  # the controller is gone: nothing can be judged
        assert j.sample(s(k), [5.0, 0.0])
    assert j.unjudged == 6 and j.closed
    j.command(s(20), [1.0, 0.0])  # it is back: the 4 kept samples were all holds
    assert not j.closed and j.open_samples == 4
    j.reset()
    assert j.closed and j.sample(s(0), [0.0, 0.0], first=True)
    with pytest.raises(ConfigError, match="period must be > 0"):
        ClosedLoopJudge(0.0)


def test_the_judge_agrees_with_the_plants_record_through_an_outage_late_commands_and_a_soft_restart():
    """Only fresh and late periods are closed: holds, the ramp, zero and the soft restart are open."""
    from test_plant_loop import make

    loop, _ = make(max_age_s=0.006)
    judged: dict[float, bool] = {}
    judge = ClosedLoopJudge(DT, on_judged=lambda st, closed: judged.__setitem__(st, closed))
    rng = np.random.default_rng(11)
    sample = loop.start(wall=0.0)
    judge.sample(sample.stamp, sample.reading.effort.tolist(), first=True)
    stamps, verdicts, expected = [], [], []
    backlog: list[tuple[float, list[float]]] = []
    wall = 0.0
    for k in range(400):
        u = [float(rng.uniform(-50.0, 50.0)), float(rng.uniform(-10.0, 10.0))]  # never near the trip speed
        wall += 1.0
        if 100 <= k < 160:  # the controller is gone: the plant advances on its timeout
            sample = loop.lockstep_check(wall + 10.0)
        elif 200 <= k < 260:  # every command two samples late
            backlog.append((sample.stamp, u))
            if len(backlog) > 2:
                st, v = backlog.pop(0)
                judge.command(st, v)
                assert loop.on_command(wall, st, v).reason is None
            sample = loop.lockstep_check(wall + 10.0)
        else:
            backlog.clear()
            judge.command(sample.stamp, u)
            verdict = loop.on_command(wall, sample.stamp, u)
            assert verdict.reason is None
            sample = verdict.sample
        expected.append(loop.log.kind[-1] in ("fresh", "late"))  # the plant's record of the period
        stamps.append(sample.stamp)
        verdicts.append(judge.sample(sample.stamp, sample.reading.effort.tolist()))
    judge.command(quantize_stamp(1e3), [0.0, 0.0])  # the evidence of the last samples
    kinds = loop.log.kind[: len(stamps)]
    assert {"fresh", "late", "hold", "ramp", "zero", "slew"} <= set(kinds) and loop.overspeed_cuts == 0
    assert [judged[st] for st in stamps] == expected  # every sample judged, as the plant applied it
    # in time: a sample is judged on arrival when the command for the sample before it came first;
    # with the commands two samples late the verdict is two samples old; the outage's samples wait
    # for the controller's return (the verdict stays the last one judged: closed)
    for k, v in enumerate(verdicts):
        if 100 <= k < 160:
            assert v, k
        elif 200 <= k < 262:
            assert v == expected[k - 2], k
        else:
            assert v == expected[k], k
    assert judge.open_samples == expected.count(False)
