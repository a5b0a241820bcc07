"""The pure safety pieces of the runtime (no ROS): admission, command policy, health, bounded logs, origin."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from lipschitz_ctl.errors import ConfigError, ValidationError
from lipschitz_ctl.runtime.admission import AdmissionPolicy, InputGate
from lipschitz_ctl.runtime.command_policy import CommandPolicy, CommandPolicyConfig
from lipschitz_ctl.runtime.health import OK, STALE, WARN, DropWindow, FrequencyStatus, Status, worst
from lipschitz_ctl.runtime.origin import OriginTracker
from lipschitz_ctl.runtime.ring import ROW_BLOCK, LatencyHistogram, RingTable

DT = 0.002


# ------------------------------------------------------------------------------- admission
def gate(**kw) -> InputGate:
    return InputGate("/joint_states", AdmissionPolicy(period=DT, **{"future_tolerance": 0.05, **kw}))


def test_a_future_stamp_is_refused_and_never_poisons_the_order():
    g = gate(min_spacing=0.5 * DT)
    now = 100.0
    assert g.admit(now, now) is None
    assert g.admit(now + 1e6, now) == "future" and "1e+06 s ahead" in g.detail and "tolerance 0.05 s" in g.detail
    assert g.last == now  # the refused stamp did not become the reference ...
    for k in range(1, 6):  # ... so the real samples that follow are all admitted
        assert g.admit(now + k * DT, now + k * DT) is None
    assert g.admitted == 6


def test_the_plants_own_lead_over_the_clock_is_inside_the_tolerance():
    g = gate()
    assert g.admit(10.0018, 10.0) is None  # 1.8 ms ahead (measured lead of the real-time plant)
    assert g.admit(10.0700, 10.0) == "future"  # 70 ms ahead


def test_order_staleness_spacing_and_gaps():
    g = gate(stale_after=0.1, min_spacing=0.5 * DT)
    assert g.admit(1.0, 1.0) is None
    assert g.admit(1.0, 1.0) == "duplicate"
    assert g.admit(0.998, 1.0) == "out_of_order"
    assert g.admit(1.0005, 1.001) == "rate_limited"  # a second sample in the same period
    assert g.admit(1.002, 1.2) == "stale" and "198.0 ms old > 100.0 ms" in g.detail
    assert g.admit(1.010, 1.010) is None  # 1.002 .. 1.008 never came: 4 missing grid slots
    assert g.missing == 4 and g.largest_gap == 4
    assert g.admit(float("nan"), 1.0) == "malformed"
    g.reset()  # a new epoch: the order starts again
    assert g.admit(0.0, None) is None


def test_admission_policy_rejects_bad_bounds():
    with pytest.raises(ConfigError, match="future_tolerance must be a finite number > 0"):
        AdmissionPolicy(period=DT, future_tolerance=0.0)
    with pytest.raises(ConfigError, match=r"min_spacing 0\.002 must be < period"):
        AdmissionPolicy(period=DT, min_spacing=DT)


# -------------------------------------------------------------------------- command policy
def policy(**kw) -> CommandPolicy:
    return CommandPolicy(CommandPolicyConfig(period=DT, limits=(240.0, 40.0), **kw))


def run_ticks(p: CommandPolicy, k0: int, commands: dict[int, list[float]], n: int) -> list[tuple[list[float], str]]:
    """Ticks k0..k0+n-1: publish sample k, offer its command if any, take the effort."""
    out = []
    for k in range(k0, k0 + n):
        p.sample(k * DT)
        if k in commands:
            assert p.offer(k * DT, commands[k]) is None
        out.append(p.effort())
    return out


def test_fresh_commands_pass_unchanged():
    p = policy()
    cmds = {k: [float(k), -float(k) / 10] for k in range(20)}
    out = run_ticks(p, 0, cmds, 20)
    assert [e for e, _ in out] == [cmds[k] for k in range(20)] and {kind for _, kind in out} == {"fresh"}
    assert p.fresh == 20 and p.trips == 0


def test_hold_then_ramp_to_zero_then_soft_restart():
    p = policy(hold_s=0.02, ramp_s=0.05, restart_ramp_s=0.1)
    run_ticks(p, 0, {0: [200.0, 30.0]}, 1)
    lost = run_ticks(p, 1, {}, 40)  # the controller is gone
    kinds = [k for _, k in lost]
    assert kinds[:10] == ["hold"] * 10 and all(e == [200.0, 30.0] for e, _ in lost[:10])  # 20 ms held
    ramp = [e for e, k in lost if k == "ramp"]
    assert len(ramp) == 24 and kinds[34:] == ["zero"] * 6  # 50 ms ramp (25 periods, the last one at 0)
    assert all(a[0] > b[0] > 0 for a, b in itertools.pairwise(ramp))  # monotonically down, never a step
    assert np.isclose(ramp[0][0], 200.0 * (1 - 1 / 25)) and p.trips == 1 and p.watchdog_active
    back = run_ticks(p, 41, {k: [200.0, -30.0] for k in range(41, 100)}, 59)
    slew = [e for e, k in back if k == "slew"]
    # 0.1 s = 50 periods from zero to the command: the j-th applied period gets j/50 of it
    np.testing.assert_allclose(slew, [[200.0 * j / 50, -30.0 * j / 50] for j in range(1, 50)], rtol=1e-12)
    steps = np.diff(np.array([[0.0, 0.0]] + [e for e, _ in back]), axis=0)
    assert np.all(np.abs(steps[:, 0]) <= 4.0 + 1e-9) and np.all(np.abs(steps[:, 1]) <= 0.6 + 1e-9)  # no step
    assert back[49] == ([200.0, -30.0], "fresh") and p.slewed_periods == 49  # the command itself from the 50th
    assert not p.watchdog_active and p.trips == 1


def test_the_soft_restart_follows_a_reversing_command_and_ends_after_restart_ramp_s():
    """A saturating controller reversing every 5 periods: each restart period has the command's sign
    (a gain ramp, no lag), and the command passes unchanged from the 50th period on. (The former
    slew limit, held until the effort caught up, never caught up with it: the restart never ended,
    the effort lagged the command by up to 0.2 s and the Megatorque's base went into a limit cycle.)"""
    p = policy(hold_s=0.02, ramp_s=0.05, restart_ramp_s=0.1)
    run_ticks(p, 0, {0: [240.0, 4.0]}, 1)
    run_ticks(p, 1, {}, 40)  # tripped, at zero
    cmds = {k: [240.0 if (k // 5) % 2 == 0 else -240.0, 4.0] for k in range(41, 141)}
    back = run_ticks(p, 41, cmds, 100)
    for j, (e, kind) in enumerate(back, start=1):
        u = cmds[40 + j]
        if j < 50:
            assert kind == "slew" and e == pytest.approx([u[0] * j / 50, u[1] * j / 50], rel=1e-12)
        else:
            assert kind == "fresh" and e == u
    assert p.slewed_periods == 49 and not p.restarting


def test_a_trip_during_the_soft_restart_restarts_from_the_effort_it_ramped_to():
    p = policy(hold_s=0.02, ramp_s=0.05, restart_ramp_s=0.1)
    run_ticks(p, 0, {0: [200.0, 0.0]}, 1)
    run_ticks(p, 1, {}, 40)
    run_ticks(p, 41, {k: [200.0, 0.0] for k in range(41, 51)}, 10)  # 10 restart periods: 40 N m
    lost = run_ticks(p, 51, {}, 15)  # gone again: held 10 periods, then ramping down from 40
    assert lost[9] == ([40.0, 0.0], "hold") and lost[10][1] == "ramp" and p.trips == 2
    e0 = lost[-1][0][0]
    back = run_ticks(p, 66, {k: [100.0, 0.0] for k in range(66, 116)}, 50)
    assert back[0][0][0] == pytest.approx(e0 + (100.0 - e0) / 50, rel=1e-12)  # from where the ramp left it
    assert back[48][1] == "slew" and back[49] == ([100.0, 0.0], "fresh")


def test_late_commands_are_applied_and_old_or_duplicate_ones_refused():
    p = policy(max_age_s=0.006)
    p.sample(0.0)
    assert p.offer(0.0, [1.0, 1.0]) is None
    p.effort()
    p.sample(DT)
    p.effort()  # no command for sample 1 in its period: held
    p.sample(2 * DT)
    assert p.offer(DT, [2.0, 2.0]) is None  # late by one period: still the newest information
    assert p.effort() == ([2.0, 2.0], "late") and p.late == 1
    assert p.offer(DT, [9.0, 9.0]) == "duplicate"
    assert p.offer(0.0, [9.0, 9.0]) == "out_of_order"
    assert p.offer(3 * DT, [9.0, 9.0]) == "future" and "> latest sample" in p.detail
    for k in range(3, 8):
        p.sample(k * DT)
    assert p.offer(3 * DT, [9.0, 9.0]) == "stale" and "max age 0.006 s" in p.detail


def test_efforts_beyond_the_limits_are_saturated_and_counted():
    p = policy()
    p.sample(0.0)
    assert p.offer(0.0, [1e6, -1e6]) is None
    assert p.effort() == ([240.0, -40.0], "fresh") and p.saturated == 1
    with pytest.raises(ValidationError, match="NaN/Inf"):
        p.sample(DT)
        p.offer(DT, [math.nan, 0.0])


def test_refusing_commands_holds_then_ramps_to_zero():
    p = policy()
    run_ticks(p, 0, {0: [100.0, 0.0]}, 1)
    p.refusing = True
    p.sample(DT)
    assert p.offer(DT, [5.0, 5.0]) == "refused" and p.refused == 1
    out = run_ticks(p, 2, {}, 60)
    assert out[-1] == ([0.0, 0.0], "zero") and p.trips == 1


def test_a_command_before_any_sample_is_refused():
    p = policy()
    assert p.offer(0.0, [0.0, 0.0]) == "not_running"
    with pytest.raises(ValidationError, match="2 joints"):
        p.sample(0.0)
        p.offer(0.0, [0.0])


# -------------------------------------------------------------------------------- health
def test_frequency_status_decays_and_goes_stale():
    f = FrequencyStatus("/joint_states", min_hz=450.0, max_hz=550.0, window=5, stale_after_s=0.5)
    assert f.update(0.0).level == STALE  # nothing ever received
    t = 0.0
    for second in range(1, 4):
        for i in range(500):
            t = (second - 1) + i / 500
            f.tick(t)
        st = f.update(float(second))
    assert st.level == OK and abs(f.rate_hz() - 500.0) < 1.0
    # the publisher dies: the rate decays and the level goes STALE within the timeout
    st = f.update(3.4)
    assert st.level == OK  # 0.4 s since the last event: not stale yet
    st = f.update(4.0)
    assert st.level == STALE and "no /joint_states for 1.00 s" in st.message
    for _ in range(6):
        st = f.update(st.values["last_event_age_s"] + 10.0)
    assert f.rate_hz() == 0.0


def test_frequency_bounds_warn():
    f = FrequencyStatus("/x", min_hz=450.0, max_hz=550.0, tolerance=0.1)
    f.update(0.0)
    for i in range(100):
        f.tick(i / 100)
    st = f.update(1.0)
    assert st.level == WARN and "100.0 Hz < 405.0 Hz" in st.message


def test_drops_judged_per_window_and_worst_status():
    w = DropWindow()
    assert w.update({"malformed": 3}).level == WARN
    assert w.update({"malformed": 3}).level == OK  # nothing new: back to OK, the total still reported
    assert w.total == {"malformed": 3}
    assert worst([Status(OK, "ok"), Status(WARN, "a"), Status(STALE, "b")]).level == STALE
    assert worst([Status(WARN, "a"), Status(WARN, "b")]).message == "a; b"


# ----------------------------------------------------------------------------- ring + origin
def test_ring_table_keeps_the_last_rows_in_order():
    r = RingTable([("t", 1), ("x", 2)], capacity=4)
    for k in range(10):
        r.append([k, 2 * k, 3 * k])
    assert len(r) == 4 and r.dropped == 6
    assert r.column("t").tolist() == [6, 7, 8, 9] and r.column("x")[:, 1].tolist() == [18, 21, 24, 27]


@pytest.mark.parametrize("capacity", [1, 5, ROW_BLOCK, ROW_BLOCK + 3, 1000])
def test_ring_table_reads_every_row_appended_across_blocks_and_wraps(rng, capacity):
    """Rows are written into the array a block at a time: reads at any point (inside a block, at its
    edge, after the ring wrapped several times) give exactly the last ``capacity`` rows appended."""
    r = RingTable([("t", 1), ("x", 3)], capacity=capacity)
    ref: list[list[float]] = []
    for k in range(5 * ROW_BLOCK + 7):
        row = rng.normal(size=4).tolist()
        r.append(row)
        ref.append(row)
        if k % 29 == 0 or k in (ROW_BLOCK - 1, ROW_BLOCK, 2 * ROW_BLOCK + 1):
            assert np.array_equal(r.rows(), np.array(ref[-capacity:]))
    assert np.array_equal(r.rows(), np.array(ref[-capacity:]))
    assert len(r) == min(len(ref), capacity) and r.dropped == max(0, len(ref) - capacity)
    assert np.array_equal(r.column("x"), np.array(ref[-capacity:])[:, 1:])


def test_ring_table_refuses_a_row_of_the_wrong_width_and_marks_non_numbers():
    r = RingTable([("t", 1), ("x", 2)], capacity=10)
    r.append([0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match=r"a row of 2 values for a table of 3 columns \['t', 'x'\]"):
        r.append([1.0, 2.0])
    assert len(r) == 1  # nothing appended
    r.append([1.0, "x", 3.0])  # type: ignore[list-item]
    r.append([2.0, 4.0, 6.0])
    with pytest.raises(ValueError, match="1 of the last 3 rows appended to the table were not numbers"):
        r.rows()
    rows = r.rows()  # the others as given, the bad one NaN
    assert rows[0].tolist() == [0.0, 1.0, 2.0] and np.isnan(rows[1]).all() and rows[2].tolist() == [2.0, 4.0, 6.0]


def test_latency_histogram_matches_numpy_percentiles(rng):
    lat = rng.gamma(2.0, 3e-4, size=20_000)
    h = LatencyHistogram()
    for x in lat:
        h.add(float(x))
    for q in (50, 99):
        assert abs(h.percentile(q) - np.percentile(lat, q)) <= 2e-6  # 1-us bins
    assert h.max == lat.max() and h.count == lat.size and h.overflow == 0


def test_origin_tracker_resumes_time_and_detects_a_new_epoch():
    o = OriginTracker(lockstep=False)
    assert o.time_of(5.0, DT) is None  # real time: nothing before the origin is known
    assert o.update(1000.0, "arm/a") is False
    assert o.time_of(1013.37, DT) == pytest.approx(13.37)  # a node started late resumes the experiment's time
    assert o.update(1000.0, "arm/a") is False  # the latched repeat
    assert o.update(2000.0, "arm/b") is True  # the plant restarted
    lock = OriginTracker(lockstep=True)
    assert lock.time_of(0.006, DT) == 3 * DT and lock.update(0.0, "x") is False


def test_cut_skips_the_hold_and_ramps_at_once():
    p = policy(hold_s=0.02, ramp_s=0.01)
    run_ticks(p, 0, {0: [100.0, 10.0]}, 1)
    p.cut()
    out = run_ticks(p, 1, {}, 6)
    assert [k for _, k in out] == ["ramp"] * 4 + ["zero"] * 2 and out[0][0] == [80.0, 8.0] and p.trips == 1


def test_start_up_handshake_names_what_is_not_matched_yet():
    from lipschitz_ctl.nodes.readiness import Report, unmatched

    plant_topics = {"/joint_states", "/plant/origin", "/clock"}
    est = Report("estimator", frozenset({"/estimator/estimate"}), {"/joint_states": 1, "/plant/origin": 1})
    ctl = Report("controller", frozenset({"/joint_commands"}),
                 {"/joint_states": 1, "/plant/origin": 1, "/estimator/estimate": 0})
    named = ["estimator", "controller"]
    assert unmatched(named, {"estimator": est}, plant_topics) == "controller has not reported its inputs' matches yet"
    why = unmatched(named, {"estimator": est, "controller": ctl}, plant_topics)
    assert why == "controller is matched with 0 of the 1 publishers of /estimator/estimate"
    ctl2 = Report("controller", ctl.publishes, {**ctl.matched, "/estimator/estimate": 1})
    assert unmatched(named, {"estimator": est, "controller": ctl2}, plant_topics) == ""
    lock = Report("estimator", est.publishes, {**est.matched, "/clock": 0})  # lockstep: /clock not matched yet
    assert "0 of the 1 publishers of /clock" in unmatched(["estimator"], {"estimator": lock}, plant_topics)


def test_overspeed_guard_cuts_only_effort_that_accelerates_beyond_the_fraction():
    from lipschitz_ctl.runtime.command_policy import overspeed_guard

    trip = [22.0, 22.0]
    assert overspeed_guard([100.0, 4.0], [10.0, 20.0], trip, 0.95) == ([100.0, 4.0], False)  # below 20.9
    assert overspeed_guard([100.0, 4.0], [-21.5, 21.5], trip, 0.95) == ([100.0, 0.0], True)  # base brakes: passes
    assert overspeed_guard([-5.0, 4.0], [-21.5, 21.5], trip, 0.0) == ([-5.0, 4.0], False)  # off
