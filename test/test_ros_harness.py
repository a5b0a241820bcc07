"""The ROS 2 node suite in-process (real rclpy, real messages, real DDS on an isolated domain).

Lockstep equals the offline simulation and is deterministic; bags read back with third-party
readers; replay reproduces the live estimates; fault tests (malformed input, controller
stopped mid-run, velocity trip, a bag cut in half).
"""

from __future__ import annotations

import copy
import shutil
from pathlib import Path

import numpy as np
import pytest

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.drivers.base import DriverState
from lipschitz_ctl.errors import ConfigError
from lipschitz_ctl.harness import Loop, LoopOptions
from lipschitz_ctl.harness.results import run_logs, timing_metrics
from lipschitz_ctl.scenarios.flexible_link import trajectory_from_logs
from lipschitz_ctl.scenarios.megatorque import trace_from_logs
from msg_utils import bags

SECONDS = 1.0


def mt_cfg(seconds: float = SECONDS, **over):
    cfg = load_scenario_config("megatorque", overrides=[f"sim.t_final={seconds}"])
    for k, v in over.items():
        sec, key = k.split("__")
        cfg[sec][key] = v
    return cfg


def run_loop(scenario, cfg, tmp: Path, name: str, **kw):
    opts = LoopOptions(mode=kw.pop("mode", "lockstep"), seconds=kw.pop("seconds", SECONDS), bag_dir=tmp,
                       bag_name=name, **kw)
    loop = Loop(scenario, cfg, opts)
    return loop


@pytest.fixture(scope="module")
def lockstep_runs(tmp_path_factory):
    """Two identical 1-s lockstep runs of the Megatorque loop, with their traces and bags."""
    from lipschitz_ctl.scenarios.megatorque import run_closed_loop

    tmp = tmp_path_factory.mktemp("lockstep")
    cfg = mt_cfg()
    out = []
    for i in range(3):  # run 2: every message over DDS (intra_process off)
        with run_loop("megatorque", cfg, tmp, f"run{i}", intra_process=i < 2) as loop:
            loop.run()
            delivery = loop.delivery
            out.append({
                "delivered": dict(delivery.delivered) if delivery is not None else None,
                "sent_over_dds": dict(delivery.sent_over_dds) if delivery is not None else None,
                "trace": trace_from_logs(run_logs(loop), cfg),
                "timing": timing_metrics(loop),
                "published": loop.published_counts(),
                "bag": loop.bag,
                "clocks_ns": {name: node.get_clock().now().nanoseconds for name, node in loop.nodes.items()},
                "clock_subscriptions": loop.nodes["plant"].count_subscribers("/clock"),
                "last_stamp_ns": round(loop.nodes["plant"].current_stamp * 1e9),
            })
    return {"runs": out, "offline": run_closed_loop(cfg, "adaptive"), "cfg": cfg}


def test_lockstep_equals_offline_simulation(lockstep_runs):
    tr, off = lockstep_runs["runs"][0]["trace"], lockstep_runs["offline"]
    assert tr.t.shape == off.t.shape == (500,)
    # the same floating-point operations in the same order: identical, not just close
    assert np.array_equal(tr.q, off.q) and np.array_equal(tr.qd, off.qd)
    assert np.array_equal(tr.tau_cmd, off.tau_cmd)
    assert np.array_equal(tr.theta_hat, off.theta_hat) and np.array_equal(tr.theta_star, off.theta_star)
    timing = lockstep_runs["runs"][0]["timing"]
    assert timing["missed_ticks"] == 0 and timing["lockstep_timeouts"] == 0
    assert all(not d for d in timing["dropped"].values())


def _per_tick_streams(bag_paths):
    """Each bag's messages per topic (without /diagnostics: wall-clock rates inside) and its origins."""
    streams, origins = [], []
    for bag in bag_paths:
        s: dict[str, list[bytes]] = {}
        for m in bags.iter_raw(bag):
            if m.topic == "/plant/origin":  # t0 = 0 in both, but each run is a new epoch (its id differs)
                origins.append(m.data)
            elif m.topic != "/diagnostics":  # wall-clock rates inside
                s.setdefault(m.topic, []).append(m.data)
        streams.append(s)
    return streams, origins


def test_lockstep_is_deterministic(lockstep_runs):
    streams, origins = _per_tick_streams(r["bag"] for r in lockstep_runs["runs"][:2])
    assert streams[0].keys() == streams[1].keys() and len(streams[0]) == 6
    for topic in streams[0]:
        assert streams[0][topic] == streams[1][topic], topic
    assert len(origins) == 2 and origins[0][4:12] == origins[1][4:12] == bytes(8)  # CDR: stamp 0 s 0 ns
    assert origins[0] != origins[1]  # ... and different epoch ids


def test_in_process_delivery_carries_estimate_and_command_and_changes_no_byte(lockstep_runs):
    """harness/intra_delivery.py: the 500 estimates reach the controller and the 500 commands the plant
    and the estimator in-process (nothing of theirs over DDS; the observer's output, which no node in
    the process subscribes to, over DDS for the bag's sake); the bag is byte for byte the one of the
    same run with every message over DDS."""
    runs = lockstep_runs["runs"]
    for run in runs[:2]:
        assert run["delivered"] == {"/estimator/estimate": 500, "/observer/state": 0, "/joint_commands": 1000}
        assert run["sent_over_dds"] == {"/estimator/estimate": 0, "/observer/state": 500, "/joint_commands": 0}
    assert runs[2]["delivered"] is None
    streams, _ = _per_tick_streams([runs[0]["bag"], runs[2]["bag"]])
    assert streams[0].keys() == streams[1].keys() and len(streams[0]) == 6
    for topic in streams[0]:
        assert streams[0][topic] == streams[1][topic], topic
    for key in ("last_stamp_ns", "published"):
        assert runs[0][key] == runs[2][key], key
    sim = [{k: v for k, v in run["clocks_ns"].items() if k != "recorder"} for run in (runs[0], runs[2])]  # wall
    assert sim[0] == sim[1]


def test_a_subscriber_in_another_process_gets_the_commands_over_dds(tmp_path):
    """A subscriber outside the served ones (here a node of another context: its own DDS participant, as
    another process is) switches the command topic to DDS: it receives every command, the plant and the
    estimator get theirs from DDS too, and the run is still the offline simulation."""
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray

    from lipschitz_ctl.harness.ros_env import ros_context
    from lipschitz_ctl.scenarios.megatorque import run_closed_loop
    from msg_utils.qos import topic_qos

    cfg = mt_cfg(0.4)
    with ros_context() as other_ctx:
        outsider = Node("outsider", context=other_ctx)
        got: list[bytes] = []
        outsider.create_subscription(Float64MultiArray, "/joint_commands", got.append,
                                     topic_qos("/joint_commands", "lockstep", depth=400), raw=True)  # read after
        from rclpy.experimental import EventsExecutor

        other = EventsExecutor(context=other_ctx)
        other.add_node(outsider)
        with run_loop("megatorque", cfg, tmp_path, "outsider", seconds=0.4, record=False) as loop:
            ctl = loop.nodes["controller"]
            loop.spin_until(lambda: ctl.pub.get_subscription_count() >= 3, 15.0, "the outsider's discovery")
            loop.run()
            delivery = loop.delivery
            assert delivery.sent_over_dds["/joint_commands"] == 200 and delivery.delivered["/joint_commands"] == 0
            assert delivery.delivered["/estimator/estimate"] == 200  # nobody outside listens to the estimate
            tr = trace_from_logs(run_logs(loop), cfg)
            judge = loop.nodes["estimator"].judge
            assert judge is not None and judge.open_samples == 0
        end = __import__("time").monotonic() + 10.0
        while len(got) < 200 and __import__("time").monotonic() < end:
            other.spin_once(timeout_sec=0.05)
        other.shutdown()
        outsider.destroy_node()
    assert len(got) == 200
    off = run_closed_loop(cfg, "adaptive")
    assert np.array_equal(tr.tau_cmd, off.tau_cmd) and np.array_equal(tr.q, off.q)


def test_sim_time_nodes_are_driven_by_the_plant_and_follow_clock(lockstep_runs):
    """harness/sim_time.py: no /clock subscription left in the process (the plant sets the clocks as it
    publishes) and every node's clock at the last /clock (test_bag_counts_with_third_party_readers: /clock
    is still published, once per sample)."""
    for run in lockstep_runs["runs"]:
        assert run["clock_subscriptions"] == 0  # plant, observer, estimator, controller: no TimeSource subscribed
        assert run["last_stamp_ns"] == 998_000_000
        clocks = {name: ns for name, ns in run["clocks_ns"].items() if name != "recorder"}
        assert clocks == dict.fromkeys(("plant", "observer", "estimator", "controller"), run["last_stamp_ns"])


def test_bag_counts_with_third_party_readers(lockstep_runs):
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader

    run = lockstep_runs["runs"][0]
    with AnyReader([run["bag"]]) as r:
        counts = {c.topic: c.msgcount for c in r.connections if c.msgcount}
    assert counts == {t: n for t, n in run["published"].items() if n}  # (no /diagnostics in 1 s of sim time)
    assert counts["/joint_states"] == 500 and counts["/clock"] == 500
    third: dict[str, int] = {}
    for m in read_ros2_messages(str(bags.mcap_file(run["bag"]))):
        third[m.channel.topic] = third.get(m.channel.topic, 0) + 1
        if m.channel.topic == "/joint_states" and third[m.channel.topic] == 1:
            assert list(m.ros_msg.name) == ["base", "elbow"]
    assert third == counts


def test_replay_reproduces_live_estimates(lockstep_runs):
    from lipschitz_ctl.replay import replay_offline

    r = replay_offline(lockstep_runs["runs"][0]["bag"], cfg=lockstep_runs["cfg"])
    assert r["scenario"] == "megatorque" and r["samples"] == 500 and r["mode"] == "lockstep"
    assert r["estimate_vs_live"]["identical"] and r["estimate_vs_live"]["matched"] == 500
    assert r["observer_vs_live"]["identical"]
    v = r["vs_truth"]
    assert all(o < d / 10 for o, d in zip(v["velocity_rms_error_observer"], v["velocity_rms_error_drive"]))


def test_bag_cut_in_half(lockstep_runs, tmp_path, capfd):
    from lipschitz_ctl import cli

    src = bags.mcap_file(lockstep_runs["runs"][0]["bag"])
    cut = tmp_path / "cut"
    cut.mkdir()
    data = src.read_bytes()
    (cut / "cut.mcap").write_bytes(data[: len(data) // 2])
    assert cli.main(["replay", str(cut), "--json"]) == 2
    assert "truncated or corrupted" in capfd.readouterr().err
    from lipschitz_ctl.replay import replay_offline

    r = replay_offline(cut, cfg=lockstep_runs["cfg"], recover=True)
    assert not r["complete"] and "truncated" in r["recovery_error"]
    assert 0 < r["samples"] < 500
    assert r["estimate_vs_live"]["identical"]  # what survived is reproduced exactly


def test_flexible_link_lockstep_equals_sampled_offline_loop(tmp_path):
    from lipschitz_ctl.scenarios.flexible_link import build_design, make_controller, simulate_loop

    cfg = load_scenario_config("flexible-link")
    with run_loop("flexible-link", cfg, tmp_path, "fl", seconds=0.3, record=False) as loop:
        loop.run()
        tr = trajectory_from_logs(run_logs(loop))
        # plant, observer and controller share one runtime setup: the Sec. 2.5 design ran once
        assert {name: node.setup is loop.setup for name, node in loop.nodes.items()} == {
            "plant": True, "observer": True, "controller": True}
        assert loop.setup.design_computations == 1
    d = build_design(cfg)
    sc = cfg["sim"]
    off = simulate_loop(d.model, make_controller(d, np.asarray(sc["xhat0"], float)), x0=np.asarray(sc["x0"], float),
                        t_final=0.3, dt=sc["dt"], plant_substeps=sc["plant_substeps"], closed_loop=True, sampled=True)
    n = tr.t.size
    assert n == 300
    assert np.array_equal(tr.x, off.x[:n]) and np.array_equal(tr.x_hat, off.x_hat[:n])
    assert np.array_equal(tr.u, off.u[:n])


def test_realtime_loop_closes_at_500_hz(tmp_path):
    cfg = mt_cfg(2.0)
    with run_loop("megatorque", cfg, tmp_path, "rt", mode="realtime", seconds=2.0) as loop:
        loop.run()
        m = timing_metrics(loop)
        tr = trace_from_logs(run_logs(loop), cfg)
        pol = loop.nodes["plant"].policy
        published = loop.nodes["controller"].published
    # What holds however loaded the machine is (rates and jitter are speed targets: benchmarks/ros_loop.py):
    assert m["ticks"] + m["skipped_periods"] == 1000  # the physics covers the 2 s, period by period
    assert loop.wall_s >= 2.0 * 0.98 and m["rate_hz"] <= 500.0 * 1.001  # paced by the wall clock, never faster
    assert np.all(np.abs(tr.tau_cmd) <= [240.0, 40.0])  # nothing beyond the drive's limits, ever
    assert 0 < pol.fresh + pol.late <= published  # the loop closed; the plant applied only what was sent
    assert m["latency_commands"] >= pol.fresh + pol.late  # latency counts every command, late ones included
    # ... and when it kept up (< 5 % of the periods without their command), it tracks: the thesis bound
    if m["missed_ticks"] < 0.05 * 1000:
        after = tr.t >= 1.0
        assert np.max(np.abs(tr.e1[after])) < 0.04


def test_malformed_input_is_dropped_counted_and_never_forwarded(tmp_path):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from lipschitz_ctl.scenarios.megatorque import run_closed_loop
    from msg_utils.conversions import make_array, make_joint_state

    cfg = mt_cfg(0.4)
    # the injector is a second publisher on /joint_commands: accept commands anyway (this test is about
    # malformed input; refusing a second publisher is tested on its own)
    over = {"plant": {"refuse_multiple_publishers": False}}
    with run_loop("megatorque", cfg, tmp_path, "bad", seconds=0.4, record=False, node_overrides=over) as loop:
        from rclpy.node import Node

        bad = Node("injector", context=loop.context)
        loop.executor.add_node(bad)
        rel = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        p_js = bad.create_publisher(JointState, "/joint_states", rel)
        p_cmd = bad.create_publisher(Float64MultiArray, "/joint_commands", rel)
        loop.spin_until(lambda: p_js.get_subscription_count() >= 3 and p_cmd.get_subscription_count() >= 1,
                        15.0, "injector discovery")
        loop.wait_matched()
        p_js.publish(make_joint_state(["base", "wrist"], [0, 0], [0, 0], [0, 0], 0.0))  # wrong names
        p_js.publish(make_joint_state(["base", "elbow"], [float("nan"), 0], [0, 0], [0, 0], 0.0))  # NaN
        nan_cmd = make_array(["base", "elbow"], [0.0, 0.0], 0.0)
        nan_cmd.data = [float("nan"), 0.0, 0.0]
        p_cmd.publish(nan_cmd)
        p_cmd.publish(make_array(["base"], [1.0], 0.0))  # wrong size / labels
        consumers = [loop.nodes[n] for n in ("observer", "estimator", "controller")]
        loop.spin_until(lambda: all(c.drops.counts.get("malformed", 0) == 2 for c in consumers)
                        and loop.nodes["plant"].drops.counts.get("malformed", 0) == 2, 10.0, "the drops")
        loop.run()
        tr = trace_from_logs(run_logs(loop), cfg)
        bad.destroy_node()
    off = run_closed_loop(cfg, "adaptive")
    assert np.array_equal(tr.tau_cmd, off.tau_cmd) and np.array_equal(tr.q, off.q)  # nothing leaked through


def test_controller_stopped_mid_run_hold_ramp_zero_and_soft_restart(tmp_path):
    cfg = mt_cfg(1.0)
    # a short lockstep timeout makes the outage quick; on a loaded machine it can also expire once in a
    # while with the controller there (a held period before the outage): the pattern is judged from
    # the moment the controller is gone
    over = {"plant": {"lockstep_timeout_s": 0.01}}
    with run_loop("megatorque", cfg, tmp_path, "wd", record=False, node_overrides=over) as loop:
        plant, ctl = loop.nodes["plant"], loop.nodes["controller"]
        loop.wait_matched()
        plant.start()
        loop.spin_until(lambda: plant.ticks >= 200, 30.0, "200 ticks")
        delivery = loop.delivery
        loop.executor.remove_node(ctl)
        removed = plant.ticks
        handed, over_dds = delivery.delivered["/estimator/estimate"], delivery.sent_over_dds["/estimator/estimate"]
        loop.spin_until(lambda: plant.ticks >= removed + 100, 30.0, "100 ticks without the controller")
        assert plant.watchdog_active
        # a node out of the executor gets nothing in-process: its estimates queue in its DDS reader
        assert delivery.delivered["/estimator/estimate"] == handed
        assert delivery.sent_over_dds["/estimator/estimate"] - over_dds >= 99
        back = plant.ticks
        loop.executor.add_node(ctl)
        loop.spin_until(lambda: plant.finished, 60.0, "the end of the run")
        kind = plant.log.kind
        cmd = plant.log.commanded
        pol = plant.policy
        judge = loop.nodes["estimator"].judge
    # the outage: after the last command applied before `back`, hold 20 ms, ramp 50 ms, zero
    i0 = next(i for i in range(removed - 12, back) if kind[i:i + 10] == ["hold"] * 10)
    assert np.all(cmd[i0 : i0 + 10] == cmd[i0 - 1])  # held
    ramp = [i for i in range(i0, back) if kind[i] == "ramp"]
    assert ramp[0] == i0 + 10 and len(ramp) == 24  # then ramped to zero over 50 ms ...
    assert np.all(np.abs(cmd[ramp, 0]) <= np.abs(cmd[i0 - 1, 0]))
    zero = [i for i in range(i0, back) if kind[i] == "zero"]
    assert zero[0] == i0 + 34 and np.all(cmd[zero] == 0.0)  # ... and held at zero
    i1 = next(i for i in range(zero[0], len(kind)) if kind[i] in ("fresh", "slew", "late"))  # commands return
    assert i1 >= back - 1 and not plant.watchdog_active
    # soft restart from zero: the j-th of its 50 periods applies j/50 of the command (|effort| <= j/50 * 240)
    n_soft = 0
    while kind[i1 + n_soft] == "slew":
        n_soft += 1
    assert n_soft == 49 and kind[i1 + 49] in ("fresh", "late")
    j = np.arange(1, 50)
    assert np.all(np.abs(cmd[i1 : i1 + 49, 0]) <= j / 50 * 240.0 + 1e-9)
    assert kind[-1] == "fresh" and np.max(np.abs(cmd)) <= 240.0 and pol.trips >= 1
    # the estimator, from the commands and the applied efforts alone, found every period the plant
    # did not apply the controller's command (held, ramped, zero, blended in): (5.93) paused on them.
    # (A held 240 N m when the missed command was 240 N m too is the law's effort all the same:
    # closed for the judge, a hold for the plant; lockstep timeouts with the controller there do that.)
    assert judge is not None and judge.unjudged == 0
    not_applied = sum(k not in ("fresh", "late") for k in kind[:-1])
    saturated_holds = sum(k == "hold" and abs(c) == 240.0 for k, c in zip(kind[:-1], cmd[:-1, 0]))
    assert not_applied > 100, not_applied
    assert not_applied - saturated_holds <= judge.open_samples <= not_applied, (
        judge.open_samples, not_applied, saturated_holds)


def test_velocity_trip_latches_in_the_loop_and_resets_by_parameter(tmp_path):
    from rclpy.parameter import Parameter

    cfg = mt_cfg(0.8)
    cfg["elbow"]["torques"] = [40.0, 40.0]  # full elbow torque: past 3 rev/s within the run
    over = {"plant": {"velocity_trip_rev_s": 3.0, "overspeed_guard": 0.0}}  # the guard would prevent the trip
    with run_loop("megatorque", cfg, tmp_path, "trip", seconds=0.8, record=False, node_overrides=over) as loop:
        plant = loop.nodes["plant"]
        res = plant.set_parameters([Parameter("reset_drive", value=True)])[0]
        assert not res.successful and "not in error" in res.reason
        loop.run()
        state = plant.driver.state
        effort = np.array(plant.log.effort)
        vel = np.array(plant.log.velocity)
        level, text = plant.health_level()
        diag = plant.health.message()
        res = plant.set_parameters([Parameter("reset_drive", value=True)])[0]
        after = plant.driver.state
    assert state is DriverState.ERROR and level == 2 and "3 rev/s" in text
    assert diag.status[0].level == b"\x02"
    k = int(np.argmax(np.abs(vel[:, 1]) > 6 * np.pi))  # first sample over the limit
    assert k > 0 and np.all(effort[k + 1 :] == 0.0)  # zero torque from the next period on, latched
    assert res.successful and after is DriverState.ACTIVE


def test_parameters_are_validated_with_reasons(ros_context):
    from rclpy.parameter import Parameter

    from lipschitz_ctl.nodes.plant import PlantNode

    cfg = mt_cfg()
    with pytest.raises(ConfigError, match=r"parameter command_hold_s must be a finite number in \[0, 10\], got -1\."):
        PlantNode(context=ros_context, cfg=cfg, parameter_overrides=[Parameter("command_hold_s", value=-1.0)])
    with pytest.raises(ConfigError, match="parameter start_nodes must be a list of non-empty strings"):
        PlantNode(context=ros_context, cfg=cfg, parameter_overrides=[Parameter("start_nodes", value=[1, 2])])
    node = PlantNode(context=ros_context, cfg=cfg, parameter_overrides=[Parameter("autostart", value=False)])
    try:
        res = node.set_parameters([Parameter("lockstep_timeout_s", value=-1.0)])[0]
        assert not res.successful and "lockstep_timeout_s must be a finite number in (0, 3600]" in res.reason
        assert node.get_parameter("lockstep_timeout_s").value == 0.5
    finally:
        node.destroy_node()


def test_cli_run_prints_the_offline_keys_plus_timing(tmp_path, capfd):
    import json

    from lipschitz_ctl import cli

    rc = cli.main(["run", "megatorque", "--mode", "lockstep", "--seconds", "0.4", "--json",
                   "--bag", str(tmp_path / "bags"), "--out", str(tmp_path / "out")])
    assert rc == 0
    m = json.loads(capfd.readouterr().out)
    for key in ("adaptive", "rate_hz", "tick_interval_p99_ms", "latency_p50_ms", "latency_p99_ms",
                "latency_max_ms", "missed_ticks", "bag"):
        assert key in m, key
    assert set(m["adaptive"]) >= {"peak_abs_e1", "rms_e1", "peak_abs_e1_per_second"}
    assert Path(m["bag"]).is_dir() and (Path(m["bag"]) / "metadata.yaml").is_file()
    shutil.rmtree(tmp_path / "bags")
    assert copy.deepcopy(m) == m
    # every message over DDS: the same run, number for number
    rc = cli.main(["run", "megatorque", "--mode", "lockstep", "--seconds", "0.4", "--json", "--transport", "dds",
                   "--recorder", "off", "--out", str(tmp_path / "out-dds")])
    assert rc == 0
    m_dds = json.loads(capfd.readouterr().out)
    assert m_dds["adaptive"] == m["adaptive"] and m_dds["bag"] is None


def test_publish_mode_plays_the_bag_at_its_rate_with_a_clock(lockstep_runs):
    import threading

    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from lipschitz_ctl.harness.ros_env import ros_context
    from lipschitz_ctl.replay import publish_bag
    from msg_utils.qos import topic_qos

    got = {"js": 0, "clock": 0, "last_clock": -1, "last_js": -1, "out_of_order": 0}
    ready, stop = threading.Event(), threading.Event()

    def listen() -> None:
        with ros_context() as ctx:
            node = Node("listener", context=ctx)
            for topic in ("/plant/ground_truth", "/joint_commands", "/observer/state", "/estimator/estimate"):
                node.create_subscription(Float64MultiArray, topic, lambda m: None,
                                         topic_qos(topic, "lockstep", depth=1000))

            def on_js(m: JointState) -> None:
                got["js"] += 1
                t = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                got["out_of_order"] += int(t <= got["last_js"])
                got["last_js"] = t

            node.create_subscription(JointState, "/joint_states", on_js,
                                     topic_qos("/joint_states", "lockstep", depth=1000))

            def on_clock(m: Clock) -> None:
                got["clock"] += 1
                got["last_clock"] = m.clock.sec * 10**9 + m.clock.nanosec

            node.create_subscription(Clock, "/clock", on_clock, topic_qos("/clock", "lockstep", depth=1000))
            ex = EventsExecutor(context=ctx)
            ex.add_node(node)
            ready.set()
            while not stop.is_set():
                ex.spin_once(timeout_sec=0.05)
            ex.shutdown(timeout_sec=1.0)
            node.destroy_node()

    th = threading.Thread(target=listen, daemon=True)
    th.start()
    assert ready.wait(10)
    import time

    r = publish_bag(lockstep_runs["runs"][0]["bag"], rate=1.0, wait_subscribers=1)
    end = time.monotonic() + 5
    while got["js"] < 500 and time.monotonic() < end:
        time.sleep(0.05)
    stop.set()
    th.join(10)
    assert r["messages"] == sum(n for t, n in lockstep_runs["runs"][0]["published"].items() if t != "/clock")
    # paced by the bag's own time, never faster (how close to it a loaded machine gets is a speed figure)
    assert r["wall_s"] >= 0.98 * r["bag_span_s"] and r["published_rate_hz"] <= 1.02 * r["bag_message_rate_hz"]
    assert got["js"] == 500 and got["out_of_order"] == 0  # reliable + keep all: every message, in order
    assert got["clock"] >= 500
    assert got["last_clock"] >= 998_000_000  # sim time of the last recorded message (t = 0.998 s)


def test_ideal_controller_over_ros_equals_offline(tmp_path):
    from lipschitz_ctl.scenarios.megatorque import run_closed_loop

    cfg = mt_cfg(0.5)
    over = {"controller": {"law": "ideal"}}
    with run_loop("megatorque", cfg, tmp_path, "ideal", seconds=0.5, record=False, node_overrides=over) as loop:
        assert loop.controller_inputs == ("joint_states",)
        loop.run()
        tr = trace_from_logs(run_logs(loop), cfg)
    off = run_closed_loop(cfg, "ideal")
    assert np.array_equal(tr.q, off.q) and np.array_equal(tr.tau_cmd, off.tau_cmd)
