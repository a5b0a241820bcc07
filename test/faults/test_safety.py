"""Issue 10, items 1-8 and 11: nothing bad reaches the actuator, across processes, in real time.

The four Megatorque nodes as their colcon executables on their own domain; this process
injects the faults through a probe node and reads what the nodes report on /diagnostics.
Everything asserted holds however loaded the machine is: counts and levels the nodes report,
bounds on the stamp grid (the plant's policy counts periods, not wall time), exit codes; the
tracking comparisons are against the same run's pre-fault error.
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from lipschitz_ctl.harness.processes import Graph, NodeProcess, Probe

LIMITS = np.array([240.0, 40.0])
CONSUMERS = ("observer", "estimator", "controller")
DT = 0.002


def latest(diags: list[tuple[float, Any]], node: str, since: float = -math.inf
           ) -> tuple[int, str, dict[str, str]] | None:
    """The last /diagnostics status of ``node`` received after ``since`` (monotonic): (level, message, values)."""
    for t, arr in reversed(diags):
        if t < since:
            break
        for st in arr.status:
            if st.name == f"lipschitz_ctl: {node}":
                return st.level[0], st.message, {kv.key: kv.value for kv in st.values}
    return None


def value(diags: list[tuple[float, Any]], node: str, key: str, default: float = math.nan,
          since: float = -math.inf) -> float:
    st = latest(diags, node, since)
    return float(st[2].get(key, default)) if st else default


def wait_diag(probe: Probe, diags: list[tuple[float, Any]], node: str,
              pred: Callable[[tuple[int, str, dict[str, str]]], bool], timeout: float, what: str,
              since: float = -math.inf) -> None:
    def ok() -> bool:
        st = latest(diags, node, since)
        return st is not None and pred(st)

    probe.spin_until(ok, timeout, f"{node}: {what}")


class Running:
    """The loop up and running, with the probe's recordings."""

    def __init__(self, g: Graph, *, plant: dict[str, Any] | None = None) -> None:
        self.g = g
        self.probe = g.probe()
        mode = g.mode
        self.states = self.probe.subscribe("/joint_states", mode=mode)
        self.cmds = self.probe.subscribe("/joint_commands", mode=mode)
        self.truth = self.probe.subscribe("/plant/ground_truth", mode=mode)
        self.origin = self.probe.subscribe("/plant/origin", mode=mode)
        self.diags = self.probe.subscribe("/diagnostics", mode=mode)
        self._rows: list[tuple[float, float]] = []  # (stamp, q1) of self.truth, converted by e1()
        self.procs: dict[str, NodeProcess] = {n: g.start(n) for n in CONSUMERS}
        # the plant starts once the probe's subscriptions are matched too (its /joint_states one counted):
        # under load discovery took longer than a lockstep run's first 3 s, whose samples the probe lost
        start = {"start_subscribers": len(CONSUMERS) + 1}
        self.procs["plant"] = g.start("plant", **{**start, **(plant or {})})

    def run_time(self) -> float:
        """The latest ground-truth sample's run time (stamp − t₀); 0 before the first one."""
        if not self.truth or not self.origin:
            return 0.0
        o = self.origin[-1][1].stamp
        return float(self.truth[-1][1].data[-1]) - (o.sec + 1e-9 * o.nanosec)

    def wait_running(self, commands: int = 250) -> None:
        self.probe.spin_until(lambda: len(self.cmds) >= commands, 90, f"{commands} commands")

    def fresh(self) -> float:
        return value(self.diags, "plant", "fresh_commands", 0.0)

    def spin_until_fresh_grows(self, by: int, timeout: float = 60) -> None:
        """The plant applies ``by`` more fresh commands (as it reports on /diagnostics)."""
        f0 = self.fresh()
        self.probe.spin_until(lambda: self.fresh() >= f0 + by, timeout, f"{by} more fresh commands")

    def assert_within_limits(self, *, ignore: tuple[float, float] | None = None) -> None:
        """Every command published and every effort the drive applied stayed within 240 / 40 N m.

        ``ignore``: efforts of commands this process published itself (a spoofer's), not the controller's.
        """
        cmds = np.array([list(m.data)[:2] for _, m in self.cmds if ignore is None or tuple(m.data[:2]) != ignore])
        applied = np.array([list(m.effort) for _, m in self.states])
        assert cmds.size and np.all(np.abs(cmds) <= LIMITS), np.abs(cmds).max(axis=0)
        assert applied.size and np.all(np.abs(applied) <= LIMITS), np.abs(applied).max(axis=0)

    def e1(self) -> tuple[np.ndarray, np.ndarray]:
        """(t, q1 - q_d1(t)) from the ground truth, t = stamp - t0 of the experiment's origin.

        Converts only the samples received since the last call (waits evaluate this repeatedly
        while the recording grows by 500 samples a second).
        """
        o = self.origin[-1][1].stamp
        t0 = o.sec + 1e-9 * o.nanosec
        lab = self.truth[0][1].layout.dim[0].label.split(",")
        i_q, i_s = lab.index("q[0]"), lab.index("stamp")
        n = len(self.truth)
        if n > len(self._rows):
            self._rows.extend((m.data[i_s], m.data[i_q]) for _, m in self.truth[len(self._rows):n])
        rows = np.array(self._rows[:n]).reshape(-1, 2)
        t = rows[:, 0] - t0
        return t, rows[:, 1] - 0.5 * np.sin(np.pi * t)

    def peak_e1(self, a: float, b: float) -> float:
        """Peak |e1| over the samples in [a, b) (a loaded machine's plant publishes fewer than 500/s:
        it integrates the periods it fell behind without a sample; at least 10 are needed)."""
        t, e = self.e1()
        m = (t >= a) & (t < b)
        assert np.count_nonzero(m) >= 10, f"no ground truth in [{a}, {b}) s"
        return float(np.max(np.abs(e[m])))

    def stop(self) -> dict[str, int]:
        """SIGINT every running node; their exit statuses."""
        live = [p for p in self.procs.values() if p.alive]
        for p in live:
            p.send(signal.SIGINT)
        return {p.name: p.wait(20) for p in live}


def test_a_future_stamped_sample_never_stops_control(launch):
    from sensor_msgs.msg import JointState

    from msg_utils.conversions import make_joint_state
    from msg_utils.qos import topic_qos

    r = Running(launch("realtime"))
    r.wait_running()
    pub = r.probe.node.create_publisher(JointState, "/joint_states", topic_qos("/joint_states", "realtime"))
    r.probe.spin_for(0.3)
    def done() -> bool:
        return all(value(r.diags, n, "dropped.future", 0.0) >= 1 for n in CONSUMERS)

    sent = 0
    while not done() and sent < 200:  # best effort: repeat until each consumer has seen at least one
        now = r.probe.node.get_clock().now().nanoseconds * 1e-9  # 10^6 s ahead: it used to stop the loop
        pub.publish(make_joint_state(["base", "elbow"], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], now + 1e6))
        sent += 1
        r.probe.spin_for(0.05)
    for node in CONSUMERS:  # every one that arrived was refused
        wait_diag(r.probe, r.diags, node, lambda st: 1 <= int(st[2].get("dropped.future", 0)) <= sent, 30,
                  "the future stamps dropped")
    r.spin_until_fresh_grows(200)  # ... and control goes on: the ordering was not poisoned
    for node in CONSUMERS:
        assert value(r.diags, node, "dropped.out_of_order", 0.0) == 0.0
    r.assert_within_limits()
    rcs = r.stop()  # the observer no longer loops on a 5e8-period gap: it answers SIGINT like the rest
    assert set(rcs.values()) == {0}, rcs


def test_a_restarted_controller_resumes_the_experiments_time(launch):
    r = Running(launch("realtime"))
    r.wait_running()
    r.probe.spin_until(lambda: value(r.diags, "plant", "run_time_s", 0.0) >= 3.0, 60, "3 s of run time")
    killed_at = value(r.diags, "plant", "run_time_s")
    r.procs["controller"].kill()
    wait_diag(r.probe, r.diags, "plant", lambda st: int(st[2]["watchdog_trips"]) >= 1, 30, "a watchdog trip")
    r.probe.spin_until(lambda: value(r.diags, "plant", "run_time_s", 0.0) >= killed_at + 2.0, 60, "2 s more")
    # On the stamp grid (the effort of sample k acted over the period before it): after the last
    # command, held for 20 ms, ramped down over 50 ms (config: command_hold_s, command_ramp_s), then
    # zero for good. The probe may miss the few commands in flight when the writer was killed:
    # allow 10 periods for them.
    o = r.origin[-1][1].stamp
    t0 = o.sec + 1e-9 * o.nanosec
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec - t0 for _, m in r.states])
    eff = np.array([list(m.effort) for _, m in r.states])
    last_cmd = max(m.data[-1] for _, m in r.cmds) - t0
    slack = 10 * DT
    zero = t > last_cmd + 0.02 + 0.05 + slack
    assert np.count_nonzero(zero) > 100 and np.all(eff[zero] == 0.0)
    down = t > last_cmd + slack  # held, then ramped: never rising
    assert np.all(np.diff(np.abs(eff[down, 0])) <= 1e-9) and np.all(np.diff(np.abs(eff[down, 1])) <= 1e-9)
    restart = time.monotonic()
    r.procs["controller2"] = r.g.start("controller", name="controller2")  # the same node name, a new process
    wait_diag(r.probe, r.diags, "controller", lambda st: not math.isnan(float(st[2].get("run_time_s", "nan"))),
              60, "the restarted controller running", since=restart)
    t_ctl = value(r.diags, "controller", "run_time_s", since=restart)
    t_plant = value(r.diags, "plant", "run_time_s")
    assert t_ctl > 5.0 and abs(t_ctl - t_plant) < 2.0, (t_ctl, t_plant)  # the experiment's time, not its own
    r.spin_until_fresh_grows(500)  # commands are back ...
    assert value(r.diags, "plant", "slewed_periods", 0.0) > 0  # ... through the soft restart: no torque step
    r.assert_within_limits()
    assert set(r.stop().values()) == {0}
    # (that tracking recovers is asserted in lockstep below: in real time it depends on the machine's load)


def test_tracking_recovers_after_a_controller_restart(launch):
    """Lockstep (deterministic whatever the load): the plant advances on its watchdog while the
    controller is dead, the restarted controller (soft restart, the estimator held while the loop
    was open) brings the arm back to the thesis's tracking bound."""
    r = Running(launch("lockstep"), plant={"lockstep_timeout_s": 0.004})
    r.probe.spin_until(lambda: r.run_time() >= 3.0, 120, "3 s of run time")
    pre = r.peak_e1(2.0, 3.0)
    r.procs["controller"].kill()
    r.probe.spin_until(lambda: r.run_time() >= 4.0, 120, "1 s without the controller")
    assert r.peak_e1(3.8, 4.0) > 0.1  # the arm really was adrift
    r.procs["controller2"] = r.g.start("controller", name="controller2")
    r.probe.spin_until(lambda: r.run_time() >= 8.0, 300, "8 s of run time")
    post = r.peak_e1(7.0, 8.0)
    assert post < 0.04, (pre, post)  # Sec. 5.2.3's bound on the tracking error, as before the fault
    st = latest(r.diags, "plant")
    assert st is not None and st[2]["drive_state"] == "active"  # no velocity trip on the way back
    r.assert_within_limits()
    assert set(r.stop().values()) == {0}


def test_the_plant_waits_for_the_consumers_it_names(launch):
    g = launch("realtime")
    procs = {n: g.start(n) for n in ("observer", "controller")}
    procs["plant"] = g.start("plant")  # start_nodes: [observer, estimator, controller]
    probe = g.probe()
    states = probe.subscribe("/joint_states")
    diags = probe.subscribe("/diagnostics")
    wait_diag(probe, diags, "plant", lambda st: "estimator" in st[2].get("waiting_for", ""), 60,
              "waiting for the estimator")
    probe.spin_for(2.0)
    assert states == [] and value(diags, "plant", "ticks", 0.0) == 0.0  # not a sample without the estimator
    procs["estimator"] = g.start("estimator")
    probe.spin_until(lambda: len(states) >= 500, 90, "the loop running")
    for node in CONSUMERS:  # every consumer had the run from its first samples on (not 0.66 s late)
        wait_diag(probe, diags, node, lambda st: float(st[2].get("first_run_time_s", "nan")) <= 0.02, 30,
                  "the first sample handled")
    for p in procs.values():
        p.send(signal.SIGINT)
    assert {p.wait(20) for p in procs.values()} == {0}


def test_a_dead_plant_makes_every_consumer_report_stale(launch):
    r = Running(launch("realtime"))
    r.wait_running()
    for node in CONSUMERS:  # (OK, or WARN on a loaded machine: its rate may be below 450 Hz)
        wait_diag(r.probe, r.diags, node, lambda st: st[0] in (0, 1), 30, "reporting, not STALE, while running")
    r.procs["plant"].kill()
    for node in CONSUMERS:  # input_timeout_s 0.5 + one diagnostics period
        wait_diag(r.probe, r.diags, node, lambda st: st[0] == 3 and "stale" in st[1], 15, "STALE")
        assert float(latest(r.diags, node)[2]["input_rate_hz"]) < 450.0  # it decays (it used to stay at 498.5)
    assert set(r.stop().values()) == {0}


def flood_nan_joint_states(r: Running, mode: str, n: int = 10_000) -> None:
    """Publish ``n`` joint states with a NaN position on /joint_states (the probe's own recording of
    that topic stopped first: it would receive the flood) and wait until every consumer counted drops."""
    from sensor_msgs.msg import JointState

    from msg_utils.conversions import make_joint_state
    from msg_utils.qos import topic_qos

    r.probe.unsubscribe("/joint_states")
    pub = r.probe.node.create_publisher(JointState, "/joint_states", topic_qos("/joint_states", mode))
    bad = make_joint_state(["base", "elbow"], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], 0.0)
    bad.position = [math.nan, 0.0]
    r.probe.spin_for(0.3)
    for i in range(n):
        pub.publish(bad)
        if i % 500 == 0:
            r.probe.spin_for(0.0)
    r.probe.node.destroy_publisher(pub)
    for node in CONSUMERS:
        wait_diag(r.probe, r.diags, node, lambda st: int(st[2].get("dropped.malformed", 0)) > 0, 30,
                  "the flood dropped")


def test_a_flood_of_nan_joint_states_is_dropped_and_control_goes_on(launch):
    """Real time: every consumer drops the flood and counts it, commands keep coming, nothing beyond
    the limits reaches the drive. (Whether tracking is back within the thesis's bound a second later
    depends on how long the flood starved the loop of CPU on this machine: asserted in lockstep below.)"""
    r = Running(launch("realtime"))
    r.wait_running()
    r.probe.spin_until(lambda: value(r.diags, "plant", "run_time_s", 0.0) >= 3.0, 60, "3 s of run time")
    flood_nan_joint_states(r, "realtime")
    r.spin_until_fresh_grows(500)  # control goes on after the flood
    for node in CONSUMERS:  # nothing malformed reached a step(): the steps ran on the real samples only
        st = latest(r.diags, node)
        assert st is not None and float(st[2]["samples"]) > 0 and float(st[2].get("dropped.non_finite_output", 0)) == 0
    r.assert_within_limits()
    assert set(r.stop().values()) == {0}


def test_tracking_recovers_after_a_flood_of_nan_joint_states(launch):
    """Lockstep (deterministic whatever the load): the flood is dropped and counted by every consumer
    and the arm tracks within the thesis's bound afterwards, as before it; no velocity trip."""
    r = Running(launch("lockstep"))
    r.probe.spin_until(lambda: r.run_time() >= 3.0, 120, "3 s of run time")
    pre = r.peak_e1(2.0, 3.0)
    flood_nan_joint_states(r, "lockstep")
    t_end = r.run_time()
    r.probe.spin_until(lambda: r.run_time() >= t_end + 3.0, 300, "3 s of run time after the flood")
    post = r.peak_e1(t_end + 2.0, t_end + 3.0)
    assert post < 0.04, (pre, post)  # Sec. 5.2.3's bound on the tracking error, as before the fault
    st = latest(r.diags, "plant")
    assert st is not None and st[2]["drive_state"] == "active"
    r.assert_within_limits()
    assert set(r.stop().values()) == {0}


def test_a_spoofed_command_publisher_is_refused_and_detected(launch):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from msg_utils.conversions import make_array
    from msg_utils.qos import topic_qos

    r = Running(launch("realtime"))
    r.wait_running()
    node = r.probe.node
    spoof = node.create_publisher(Float64MultiArray, "/joint_commands", topic_qos("/joint_commands", "realtime"))
    last: list[float] = []
    node.create_subscription(JointState, "/joint_states",
                             lambda m: last.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec),
                             topic_qos("/joint_states", "realtime"))
    sent = 0
    r.probe.spin_until(lambda: bool(last), 30, "a sample to echo")
    while sent < 500:  # well-formed commands echoing the current stamp, with +-1e6 N m
        r.probe.spin_for(0.002)
        spoof.publish(make_array(["base", "elbow"], [1e6, -1e6], last[-1]))
        sent += 1
    wait_diag(r.probe, r.diags, "plant", lambda st: st[0] == 2 and "publishers on /joint_commands" in st[1], 30,
              "ERROR: a second command publisher")
    node.destroy_publisher(spoof)
    r.spin_until_fresh_grows(500)  # accepted again once the intruder is gone
    # At most the intruder's first command can get through: it may arrive before its writer shows in the
    # graph and in the subscription's matched count (measured: 0 or 1 per run); clipped to the limits, counted,
    # and the effort ramps down from the moment it is seen.
    assert value(r.diags, "plant", "saturated_commands") <= 1.0
    assert value(r.diags, "plant", "refused_commands") > 0
    r.assert_within_limits(ignore=(1e6, -1e6))
    assert set(r.stop().values()) == {0}
