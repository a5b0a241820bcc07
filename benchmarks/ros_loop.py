"""Benchmark of the ROS 2 node suite: real time, lockstep, replay.

    .venv/bin/python benchmarks/ros_loop.py [--seconds 30] [--skip-baseline]

Prints one table:

* **real time** — the four Megatorque nodes (+ recorder) at 500 Hz in one process on an
  EventsExecutor, next to a *baseline* of four trivial nodes with the same topology (plant
  timer → observer, estimator → controller → plant; no numerics) in the same process:
  achieved rate, tick-interval p99, command latency p50/p99/max, missed ticks, CPU.
* **lockstep** — cycles per wall second of the deterministic loop.
* both target runs (lockstep + recorder, real time without it) once more with every message over DDS
  (``LoopOptions.intra_process`` off: no in-process delivery of estimate and command).
* **replay** — `replay_offline` over the lockstep bag (× real time, estimator + observer),
  next to plain rosbags reading (AnyReader + deserialize of every message) of the same bag.

Targets (issue 6): ≥ 499.5 Hz, no tick later than one period, replay ≥ 50× real time.
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def ours(mode: str, seconds: float, bag_dir: Path, *, record: bool = True,
         recorder: str = "inprocess", intra_process: bool = True) -> tuple[dict[str, Any], Path | None]:
    from lipschitz_ctl.config import load_scenario_config
    from lipschitz_ctl.harness import Loop, LoopOptions
    from lipschitz_ctl.harness.results import timing_metrics

    cfg = load_scenario_config("megatorque")
    opts = LoopOptions(mode=mode, seconds=seconds, bag_dir=bag_dir, record=record, recorder=recorder,
                       intra_process=intra_process, bag_name=f"bench-{mode}-{recorder}-{time.time_ns()}")
    with Loop("megatorque", cfg, opts) as loop:
        c0 = cpu_s()
        loop.run()
        cpu = cpu_s() - c0
        m = timing_metrics(loop)
        m["cpu_percent"] = 100.0 * cpu / loop.wall_s
        return m, loop.bag


def baseline(seconds: float, *, lockstep: bool = False, full_topology: bool = False) -> dict[str, Any]:
    """Four trivial nodes, same topology and QoS, same executor type, in one process.

    ``lockstep``: no timer; the trivial plant publishes sample k + 1 as soon as the
    command for sample k arrives (what the real plant does in lockstep, minus numerics),
    with the lockstep QoS, and the result is cycles per wall second.

    ``full_topology``: the per-tick traffic our Megatorque graph has beyond the five deliveries of the
    issue-7 baseline (joint states to the three consumers, the estimate to the controller, the command
    to the plant): the command to the estimator too (its adaptation freeze) and, in lockstep, ``/clock``
    published every tick (to no subscriber in the process: the harness's plant sets its nodes' clocks
    itself, ``harness/sim_time.py``). Six deliveries and five publications per lockstep tick instead
    of five and four. Like ours, the observer's output has no subscriber (the adaptive law (5.79)
    takes the joint states and the estimate); ground truth, published only to a recorder, is left out
    as the runs without the recorder have none.
    """
    from rclpy.clock import Clock, ClockType
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.task import Future
    from rosgraph_msgs.msg import Clock as ClockMsg
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from lipschitz_ctl.harness.ros_env import ros_context
    from msg_utils.qos import topic_qos

    period = 0.002
    n_ticks = int(seconds / period)
    with ros_context() as ctx:
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        plant, obs, est, ctl = (Node(n, context=ctx) for n in ("b_plant", "b_observer", "b_estimator", "b_controller"))
        q = {t: topic_qos(t, "lockstep" if lockstep else "realtime")
             for t in ("/joint_states", "/observer/state", "/estimator/estimate", "/joint_commands", "/clock")}
        pub_clock = plant.create_publisher(ClockMsg, "/b/clock", q["/clock"]) if full_topology and lockstep else None
        pub_js = plant.create_publisher(JointState, "/b/joint_states", q["/joint_states"])
        pub_obs = obs.create_publisher(Float64MultiArray, "/b/observer", q["/observer/state"])
        pub_est = est.create_publisher(Float64MultiArray, "/b/estimate", q["/estimator/estimate"])
        pub_cmd = ctl.create_publisher(Float64MultiArray, "/b/commands", q["/joint_commands"])
        state: dict[str, Any] = {"k": 0, "sent": 0.0, "lat": [], "ticks": [], "pending": {}, "fresh": 0}
        done = Future()

        def tick() -> None:
            now = time.perf_counter()
            state["ticks"].append(now)
            m = JointState()
            m.name = ["base", "elbow"]
            m.position = [0.0, 0.0]
            m.velocity = [0.0, 0.0]
            m.effort = [0.0, 0.0]
            m.header.stamp.nanosec = state["k"]
            state["sent"] = now
            state["k"] += 1
            if pub_clock is not None:
                c = ClockMsg()
                c.clock.nanosec = state["k"]
                pub_clock.publish(c)
            pub_js.publish(m)
            if state["k"] >= n_ticks:
                done.set_result(True)

        def relay(pub: Any) -> Any:
            def cb(m: Any) -> None:
                out = Float64MultiArray()
                out.data = [float(m.header.stamp.nanosec)]
                pub.publish(out)
            return cb

        def on_js(m: Any) -> None:
            state["pending"].setdefault(m.header.stamp.nanosec, set()).add("js")
            join(m.header.stamp.nanosec)

        def on_est(m: Any) -> None:
            k = int(m.data[0])
            state["pending"].setdefault(k, set()).add("est")
            join(k)

        def join(k: int) -> None:
            if state["pending"].get(k) == {"js", "est"}:
                del state["pending"][k]
                out = Float64MultiArray()
                out.data = [float(k), 0.0, 0.0]
                pub_cmd.publish(out)

        def on_cmd(m: Any) -> None:
            if int(m.data[0]) == state["k"] - 1:
                state["lat"].append(time.perf_counter() - state["sent"])
                state["fresh"] += 1
                if lockstep and not done.done():
                    tick()

        obs.create_subscription(JointState, "/b/joint_states", relay(pub_obs), q["/joint_states"])
        est.create_subscription(JointState, "/b/joint_states", relay(pub_est), q["/joint_states"])
        ctl.create_subscription(JointState, "/b/joint_states", on_js, q["/joint_states"])
        ctl.create_subscription(Float64MultiArray, "/b/estimate", on_est, q["/estimator/estimate"])
        plant.create_subscription(Float64MultiArray, "/b/commands", on_cmd, q["/joint_commands"])
        if full_topology:  # the estimator takes every command (its adaptation freeze), here to do nothing
            est.create_subscription(Float64MultiArray, "/b/commands", lambda _m: None, q["/joint_commands"])
        ex = EventsExecutor(context=ctx)
        for n in (plant, obs, est, ctl):
            ex.add_node(n)
        end = time.monotonic() + 10
        matched = [(pub_js, 3), (pub_est, 1), (pub_cmd, 2 if full_topology else 1)]
        while any(p.get_subscription_count() < n for p, n in matched) and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        c0, w0 = cpu_s(), time.perf_counter()
        if lockstep:
            tick()
        else:
            plant.create_timer(period, tick, clock=steady)
        ex.spin_until_future_complete(done, timeout_sec=seconds * 3 + 10)
        wall = time.perf_counter() - w0
        cpu = cpu_s() - c0
        ex.shutdown(timeout_sec=1.0)
        for n in (plant, obs, est, ctl):
            n.destroy_node()
    ticks = np.asarray(state["ticks"])
    iv = np.diff(ticks)
    skipped = int(np.maximum(np.rint(iv / period) - 1, 0).sum()) if iv.size else 0
    lat = np.asarray(state["lat"]) * 1e3
    if lockstep:
        return {"lockstep_cycles_per_s": len(ticks) / wall, "cpu_percent": 100.0 * cpu / wall}
    return {
        "rate_hz": (len(ticks) - 1) / (ticks[-1] - ticks[0]),
        "tick_interval_p99_ms": float(np.percentile(iv, 99) * 1e3),
        "tick_interval_max_ms": float(iv.max() * 1e3),
        "latency_p50_ms": float(np.percentile(lat, 50)),
        "latency_p99_ms": float(np.percentile(lat, 99)),
        "latency_max_ms": float(lat.max()),
        # as the plant counts them: samples without their command before the next tick, plus the periods
        # the timer fell behind by (rclpy skips them; the plant integrates them without a new sample)
        "missed_ticks": int(len(ticks) - state["fresh"]) + skipped,
        "skipped_periods": skipped,
        "cpu_percent": 100.0 * cpu / wall,
    }


def numerics_alone(seconds: float) -> dict[str, float]:
    """µs per tick of the four nodes' numerics without ROS: the closed loop of the same library calls.

    Driver write + read (the plant), the observer's and the estimator's ``update`` and the control
    law's ``update`` (the scenario runtime's, as the nodes call them), on ``seconds`` of the Megatorque run;
    wall and CPU time of this single thread (the "limit" of the targets adds them to the trivial
    nodes' figures).
    """
    from lipschitz_ctl.config import load_scenario_config
    from lipschitz_ctl.runtime.registry import get_runtime
    from lipschitz_ctl.runtime.ticks import ControlInputs
    from msg_utils.conversions import JointSample

    cfg = load_scenario_config("megatorque")
    dt = float(cfg["drive"]["control_period"])
    names = ("base", "elbow")
    setup = get_runtime("megatorque").setup(cfg)
    drv = setup.driver()
    drv.configure()
    drv.activate()
    obs = setup.observer()
    est = setup.estimator()
    law = setup.law()
    n = int(seconds / dt)
    parts = {"plant": 0.0, "observer": 0.0, "estimator": 0.0, "controller": 0.0}
    clock = time.perf_counter
    w0, c0 = clock(), time.thread_time()
    r = drv.read()
    for k in range(n):
        t = k * dt
        t1 = clock()
        sample = JointSample(names, r.position, r.velocity, r.effort, t)
        obs.update(t, dt, sample)
        t2 = clock()
        values = est.update(t, dt, sample)
        t3 = clock()
        effort = law.update(t, dt, ControlInputs(joint_states=sample, estimate=values))
        t4 = clock()
        drv.write(effort.tolist())  # the plant loop hands the driver a list (the command policy's)
        r = drv.read()
        t5 = clock()
        parts["observer"] += t2 - t1
        parts["estimator"] += t3 - t2
        parts["controller"] += t4 - t3
        parts["plant"] += t5 - t4
    wall, cpu = clock() - w0, time.thread_time() - c0
    out = {f"{k}_us": 1e6 * v / n for k, v in parts.items()}
    out["per_tick_us"] = 1e6 * wall / n
    out["per_tick_cpu_us"] = 1e6 * cpu / n
    return out


def replay_numbers(bag: Path) -> dict[str, Any]:
    from rosbags.highlevel import AnyReader

    from lipschitz_ctl.replay import replay_offline
    from msg_utils.bags import typestore

    r = replay_offline(bag)
    t0 = time.perf_counter()
    n = 0
    with AnyReader([bag], default_typestore=typestore()) as rd:  # type: ignore[arg-type]
        for conn, _t, data in rd.messages():
            rd.deserialize(data, conn.msgtype)
            n += 1
    plain = time.perf_counter() - t0
    return {
        "samples": r["samples"], "duration_s": r["duration_s"], "replay_s": r["replay_s"],
        "speed_x_realtime": r["speed_x_realtime"], "complete_replay_s": r["complete_replay_s"],
        "speed_x_realtime_including_io": r["speed_x_realtime_including_io"],
        "identical_to_live": r["estimate_vs_live"]["identical"] and r["observer_vs_live"]["identical"],
        "rosbags_messages": n, "rosbags_read_deserialize_s": plain,
        "rosbags_x_realtime": r["duration_s"] / plain,
    }


#: Interleaved rounds of the real-time and lockstep runs (medians reported).
ROUNDS = 3


def _medians(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Key by key median of the runs' numbers (the first run's value for anything else)."""
    out: dict[str, Any] = {}
    for k, v in runs[0].items():
        vals = [r.get(k) for r in runs]
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals):
            out[k] = float(np.median(vals))
        else:
            out[k] = v
    return out


def _round_ratios(runs: dict[str, list[dict[str, Any]]]) -> dict[str, list[float | None]]:
    """The target ratios of every round, each from that round's own runs (seconds apart, not minutes)."""
    out: dict[str, list[float | None]] = {k: [] for k in (
        "lockstep_ratio_to_limit", "lockstep_ratio_to_trivial", "cpu_ratio_to_limit",
        "cpu_ratio_to_limit_with_recorder", "cpu_ratio_to_trivial", "latency_ratio_to_trivial",
        "missed_ticks_ratio_to_trivial", "lockstep_ratio_to_limit_full_topology",
        "cpu_ratio_to_limit_full_topology", "cpu_ratio_to_limit_with_recorder_full_topology",
        "lockstep_ratio_to_limit_all_dds", "cpu_ratio_to_limit_all_dds")}
    for i in range(len(runs["num"])):
        num, b_rt, rt, rt_rec, b_ls, ls_rec = (runs[k][i] for k in ("num", "b_rt", "rt", "rt_rec", "b_ls", "ls_rec"))
        limit_cps = _limit_cps(b_ls, num)
        limit_cpu = _limit_cpu(b_rt, num)
        if runs.get("ls_rec_dds"):
            out["lockstep_ratio_to_limit_all_dds"].append(runs["ls_rec_dds"][i]["lockstep_cycles_per_s"] / limit_cps)
            out["cpu_ratio_to_limit_all_dds"].append(_ratio(runs["rt_dds"][i].get("cpu_percent"), limit_cpu))
        if runs.get("b_ls_full"):
            full_cps, full_cpu = _limit_cps(runs["b_ls_full"][i], num), _limit_cpu(runs["b_rt_full"][i], num)
            out["lockstep_ratio_to_limit_full_topology"].append(ls_rec["lockstep_cycles_per_s"] / full_cps)
            out["cpu_ratio_to_limit_full_topology"].append(_ratio(rt.get("cpu_percent"), full_cpu))
            out["cpu_ratio_to_limit_with_recorder_full_topology"].append(_ratio(rt_rec.get("cpu_percent"), full_cpu))
        out["lockstep_ratio_to_limit"].append(ls_rec["lockstep_cycles_per_s"] / limit_cps)
        out["lockstep_ratio_to_trivial"].append(ls_rec["lockstep_cycles_per_s"] / b_ls["lockstep_cycles_per_s"])
        out["cpu_ratio_to_limit"].append(_ratio(rt.get("cpu_percent"), limit_cpu))
        out["cpu_ratio_to_limit_with_recorder"].append(_ratio(rt_rec.get("cpu_percent"), limit_cpu))
        out["cpu_ratio_to_trivial"].append(_ratio(rt.get("cpu_percent"), b_rt.get("cpu_percent")))
        out["latency_ratio_to_trivial"].append(_ratio(rt_rec.get("latency_p99_ms"), b_rt.get("latency_p99_ms")))
        out["missed_ticks_ratio_to_trivial"].append(_ratio(rt_rec.get("missed_ticks"), b_rt.get("missed_ticks")))
    return out


def _limit_cps(b_ls: dict[str, Any], num: dict[str, float]) -> float:
    """The lockstep limit [cycles/s]: a trivial-node cycle plus the numerics measured alone."""
    return 1.0 / (1.0 / b_ls["lockstep_cycles_per_s"] + 1e-6 * num["per_tick_us"])


def _limit_cpu(b_rt: dict[str, Any], num: dict[str, float]) -> float:
    """The real-time CPU limit [% of a core]: the trivial nodes' CPU plus the numerics' CPU at 500 Hz."""
    return float(b_rt["cpu_percent"]) + 100.0 * 1e-6 * num["per_tick_cpu_us"] * 500.0


def _median_of(values: list[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return float(np.median(vals)) if vals else None


def _ratio(a: Any, b: Any) -> float | None:
    return float(a) / float(b) if isinstance(a, (int, float)) and isinstance(b, (int, float)) and b else None


def run(quick: bool = False) -> Any:
    """``lipschitz-ctl bench`` entry: real time and lockstep next to the trivial-node baselines, and replay."""
    import os

    from lipschitz_ctl.bench import BenchResult

    seconds = 5.0 if quick else 10.0
    rounds = 1 if quick else ROUNDS
    load0 = os.getloadavg()
    # The baseline is four trivial nodes, so the like-for-like rows are our four nodes without the
    # recorder; the recorded run (what `lipschitz-ctl run` does) is reported beside them. The runs are
    # interleaved in `rounds` rounds and every figure is the median over the rounds: this machine's speed
    # moves 1.5x between minutes (trivial lockstep 5,072 / 8,109 / 6,210 / 5,596 cycles/s in four 30-s runs
    # of one evening), so a ratio of two runs minutes apart measured the machine as much as the code.
    with tempfile.TemporaryDirectory() as tmp:
        runs: dict[str, list[dict[str, Any]]] = {
            k: [] for k in ("num", "b_rt", "b_rt_full", "rt", "rt_rec", "b_ls", "b_ls_full", "ls", "ls_rec",
                            "rt_dds", "ls_rec_dds")}
        bag = None
        for _ in range(rounds):
            runs["num"].append(numerics_alone(min(seconds, 10.0)))
            runs["b_rt"].append(baseline(seconds))
            runs["b_rt_full"].append(baseline(seconds, full_topology=True))
            runs["rt"].append(ours("realtime", seconds, Path(tmp), record=False)[0])
            runs["rt_rec"].append(ours("realtime", seconds, Path(tmp))[0])
            runs["b_ls"].append(baseline(seconds, lockstep=True))
            runs["b_ls_full"].append(baseline(seconds, lockstep=True, full_topology=True))
            runs["ls"].append(ours("lockstep", seconds, Path(tmp), record=False)[0])
            m, bag = ours("lockstep", seconds, Path(tmp))
            runs["ls_rec"].append(m)
            # the same two target runs with every message over DDS (no in-process delivery)
            runs["ls_rec_dds"].append(ours("lockstep", seconds, Path(tmp), intra_process=False)[0])
            runs["rt_dds"].append(ours("realtime", seconds, Path(tmp), record=False, intra_process=False)[0])
        num, b_rt, b_rt_full, rt, rt_rec, b_ls, b_ls_full, ls, ls_rec, rt_dds, ls_rec_dds = (
            _medians(runs[k]) for k in runs)
        per_round = _round_ratios(runs)
        from lipschitz_ctl.harness import HarnessError

        ls_dds, _ = ours("lockstep", seconds, Path(tmp), recorder="dds")
        try:
            ls_proc, _ = ours("lockstep", seconds, Path(tmp), recorder="process")
        except HarnessError as exc:  # e.g. the process fell behind and a reliable keep-last writer overwrote
            ls_proc = {"lockstep_cycles_per_s": None, "error": str(exc)[-400:]}
        rp = replay_numbers(bag) if bag is not None else {}
    load1 = os.getloadavg()
    # the physical limit: the trivial topology's cycle plus the numerics measured alone, same run
    limit_cps, limit_cpu = _limit_cps(b_ls, num), _limit_cpu(b_rt, num)
    full_cps, full_cpu = _limit_cps(b_ls_full, num), _limit_cpu(b_rt_full, num)
    rows: list[list[Any]] = []
    for k in ("rate_hz", "tick_interval_p50_ms", "tick_interval_p99_ms", "tick_interval_max_ms", "latency_p50_ms",
              "latency_p99_ms", "latency_max_ms", "missed_ticks", "cpu_percent"):
        ours_v, base_v = rt.get(k), b_rt.get(k)
        ratio = _ratio(ours_v, base_v)
        rows.append([f"real time: {k}", ours_v, "-" if base_v is None else base_v, "-" if ratio is None else ratio])
    rows.append(["real time: ticks late by > 1 period", rt.get("ticks_late_by_more_than_one_period"), "-", "-"])
    for k in ("rate_hz", "tick_interval_p99_ms", "tick_interval_max_ms", "latency_p99_ms", "missed_ticks",
              "cpu_percent"):
        ratio = _ratio(rt_rec.get(k), b_rt.get(k))
        rows.append([f"real time + recorder: {k}", rt_rec.get(k), b_rt.get(k, "-"), "-" if ratio is None else ratio])
    rows.append(["real time: CPU vs limit (trivial + numerics CPU; ratio: median of the rounds' own)",
                 rt.get("cpu_percent"), limit_cpu, _median_of(per_round["cpu_ratio_to_limit"])])
    rows.append(["real time + recorder: CPU vs limit", rt_rec.get("cpu_percent"), limit_cpu,
                 _median_of(per_round["cpu_ratio_to_limit_with_recorder"])])
    rows.append(["lockstep: cycles per wall second", ls["lockstep_cycles_per_s"], b_ls["lockstep_cycles_per_s"],
                 ls["lockstep_cycles_per_s"] / b_ls["lockstep_cycles_per_s"]])
    rows.append(["lockstep + recorder (intra-process, the default): cycles per wall second",
                 ls_rec["lockstep_cycles_per_s"], b_ls["lockstep_cycles_per_s"],
                 ls_rec["lockstep_cycles_per_s"] / b_ls["lockstep_cycles_per_s"]])
    rows.append(["lockstep + recorder over DDS (in-process, subscribing): cycles per wall second",
                 ls_dds["lockstep_cycles_per_s"], b_ls["lockstep_cycles_per_s"],
                 ls_dds["lockstep_cycles_per_s"] / b_ls["lockstep_cycles_per_s"]])
    rows.append(["lockstep + recorder process: cycles per wall second",
                 ls_proc["lockstep_cycles_per_s"] or ls_proc.get("error"), b_ls["lockstep_cycles_per_s"],
                 _ratio(ls_proc["lockstep_cycles_per_s"], b_ls["lockstep_cycles_per_s"]) or "-"])
    rows.append(["lockstep + recorder vs limit (trivial cycle + numerics; ratio: median of the rounds' own)",
                 ls_rec["lockstep_cycles_per_s"], limit_cps, _median_of(per_round["lockstep_ratio_to_limit"])])
    rows.append(["every message over DDS (intra_process off): lockstep + recorder cycles/s vs limit",
                 ls_rec_dds["lockstep_cycles_per_s"], limit_cps,
                 _median_of(per_round["lockstep_ratio_to_limit_all_dds"])])
    rows.append(["every message over DDS: real-time CPU vs limit", rt_dds.get("cpu_percent"), limit_cpu,
                 _median_of(per_round["cpu_ratio_to_limit_all_dds"])])
    rows.append(["trivial nodes, our full topology (+ command to the estimator, + /clock): lockstep cycles/s, "
                 "real-time CPU %",
                 b_ls_full["lockstep_cycles_per_s"], b_rt_full["cpu_percent"], "-"])
    rows.append(["lockstep + recorder vs the full topology's limit", ls_rec["lockstep_cycles_per_s"], full_cps,
                 _median_of(per_round["lockstep_ratio_to_limit_full_topology"])])
    rows.append(["real time: CPU vs the full topology's limit", rt.get("cpu_percent"), full_cpu,
                 _median_of(per_round["cpu_ratio_to_limit_full_topology"])])
    rows.append(["real time + recorder: CPU vs the full topology's limit", rt_rec.get("cpu_percent"), full_cpu,
                 _median_of(per_round["cpu_ratio_to_limit_with_recorder_full_topology"])])
    for k in ("plant", "observer", "estimator", "controller"):
        rows.append([f"numerics alone: {k} [µs per tick]", num[f"{k}_us"], "-", "-"])
    rows.append(["numerics alone: all [µs per tick]", num["per_tick_us"], "-", "-"])
    rows.append(["replay: × real time (estimator + observer)", rp.get("speed_x_realtime"), "-", "-"])
    rows.append(["replay: × real time incl. bag reading", rp.get("speed_x_realtime_including_io"),
                 rp.get("rosbags_x_realtime"), _ratio(rp.get("speed_x_realtime_including_io"),
                                                      rp.get("rosbags_x_realtime")) or "-"])
    rows.append(["replay: identical to live estimates", rp.get("identical_to_live"), "-", "-"])
    summary = {
        "realtime": {
            "rate_hz": rt.get("rate_hz"),
            "tick_interval_p99_ms": rt.get("tick_interval_p99_ms"),
            "latency_p99_ms": rt.get("latency_p99_ms"),
            "missed_ticks": rt.get("missed_ticks"),
            "ticks_late_by_more_than_one_period": rt.get("ticks_late_by_more_than_one_period"),
            "cpu_percent": rt.get("cpu_percent"),
            "baseline_cpu_percent": b_rt.get("cpu_percent"),
            "baseline_rate_hz": b_rt.get("rate_hz"),
            "baseline_latency_p99_ms": b_rt.get("latency_p99_ms"),
        },
        "realtime_with_recorder": {k: rt_rec.get(k) for k in ("rate_hz", "tick_interval_p99_ms", "latency_p99_ms",
                                                              "missed_ticks", "cpu_percent", "tick_interval_max_ms")},
        "lockstep_cycles_per_s": ls["lockstep_cycles_per_s"],
        "lockstep_with_recorder_cycles_per_s": ls_rec["lockstep_cycles_per_s"],
        "lockstep_with_recorder_process_cycles_per_s": ls_proc["lockstep_cycles_per_s"],
        "lockstep_with_recorder_dds_cycles_per_s": ls_dds["lockstep_cycles_per_s"],
        "lockstep_with_recorder_process_error": ls_proc.get("error"),
        "baseline_lockstep_cycles_per_s": b_ls["lockstep_cycles_per_s"],
        "replay_speed_x_realtime": rp.get("speed_x_realtime"),
        "replay_speed_x_realtime_including_io": rp.get("speed_x_realtime_including_io"),
        "rosbags_read_x_realtime": rp.get("rosbags_x_realtime"),
        # issue 13's ratios, all from this run (see the notes for which run each one uses)
        "lockstep_ratio_to_trivial": _median_of(per_round["lockstep_ratio_to_trivial"]),
        "lockstep_ratio_to_limit": _median_of(per_round["lockstep_ratio_to_limit"]),
        "lockstep_limit_cycles_per_s": limit_cps,
        "cpu_ratio_to_trivial": _median_of(per_round["cpu_ratio_to_trivial"]),
        "cpu_ratio_to_limit": _median_of(per_round["cpu_ratio_to_limit"]),
        "cpu_ratio_to_limit_with_recorder": _median_of(per_round["cpu_ratio_to_limit_with_recorder"]),
        "cpu_limit_percent": limit_cpu,
        # the target runs with every message over DDS (LoopOptions.intra_process False), same limits
        "lockstep_with_recorder_all_dds_cycles_per_s": ls_rec_dds["lockstep_cycles_per_s"],
        "realtime_all_dds_cpu_percent": rt_dds.get("cpu_percent"),
        "lockstep_ratio_to_limit_all_dds": _median_of(per_round["lockstep_ratio_to_limit_all_dds"]),
        "cpu_ratio_to_limit_all_dds": _median_of(per_round["cpu_ratio_to_limit_all_dds"]),
        # the same limits with the trivial nodes on every edge our graph has (baseline(full_topology=True))
        "baseline_full_topology_lockstep_cycles_per_s": b_ls_full["lockstep_cycles_per_s"],
        "baseline_full_topology_cpu_percent": b_rt_full["cpu_percent"],
        "lockstep_limit_full_topology_cycles_per_s": full_cps,
        "lockstep_ratio_to_limit_full_topology": _median_of(per_round["lockstep_ratio_to_limit_full_topology"]),
        "cpu_ratio_to_limit_full_topology": _median_of(per_round["cpu_ratio_to_limit_full_topology"]),
        "cpu_ratio_to_limit_with_recorder_full_topology": _median_of(
            per_round["cpu_ratio_to_limit_with_recorder_full_topology"]),
        "latency_ratio_to_trivial": _median_of(per_round["latency_ratio_to_trivial"]),
        "missed_ticks_ratio_to_trivial": _median_of(per_round["missed_ticks_ratio_to_trivial"]),
        "per_round_ratios": per_round,
        "missed_ticks_trivial": b_rt.get("missed_ticks"),
        "tick_interval_max_ms_trivial": b_rt.get("tick_interval_max_ms"),
        "numerics_alone_us": num,
        "rounds": rounds,
        "seconds_per_run": seconds,
        "per_round": {k: [r.get("lockstep_cycles_per_s", r.get("cpu_percent", r.get("per_tick_us"))) for r in v]
                      for k, v in runs.items()},
        "load_average": [load0[0], load1[0]],
    }
    return BenchResult(
        title=f"ROS 2 loop: Megatorque nodes vs four trivial nodes, same topology, same process "
              f"(medians of {rounds} interleaved rounds of {seconds:g}-s runs)",
        columns=["quantity", "our four nodes", "baseline: four trivial nodes / limit / plain rosbags", "ratio"],
        rows=rows,
        summary=summary,
        notes=["targets (issue 13): lockstep + recorder >= 0.8x limit; real-time CPU <= 1.25x limit without "
               "the recorder, <= 1.5x with it; latency p99 <= 1 ms and <= 1.5x trivial; missed ticks <= 2x "
               "trivial's and no tick interval above 3x trivial's maximum, recorder on; replay incl. reading "
               ">= 50x and >= plain rosbags",
               "limit = trivial nodes' lockstep cycle + the numerics measured alone (this run); CPU limit = trivial "
               "nodes' real-time CPU + numerics CPU at 500 Hz; lockstep ratios and latency/missed-tick ratios use "
               "the recorded runs, cpu_ratio_to_trivial / cpu_ratio_to_limit the run without the recorder",
               f"load average (1 min) {load0[0]:.2f} at the start, {load1[0]:.2f} at the end (shared machine)"],
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--skip-baseline", action="store_true")
    args = ap.parse_args()
    from rich.console import Console
    from rich.table import Table

    rows: list[tuple[str, str, str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        if not args.skip_baseline:
            b = baseline(args.seconds)
        rt, _ = ours("realtime", args.seconds, Path(tmp))
        ls, bag = ours("lockstep", args.seconds, Path(tmp))
        rp = replay_numbers(bag) if bag is not None else {}
    keys = ("rate_hz", "tick_interval_p99_ms", "tick_interval_max_ms", "latency_p50_ms", "latency_p99_ms",
            "latency_max_ms", "missed_ticks", "cpu_percent")
    for k in keys:
        rows.append((f"real time: {k}", f"{rt.get(k, float('nan')):.4g}",
                     "-" if args.skip_baseline else f"{b.get(k, float('nan')):.4g}"))
    rows.append(("real time: ticks late by > 1 period", str(rt.get("ticks_late_by_more_than_one_period")), "-"))
    rows.append(("real time: skipped periods", str(rt.get("skipped_periods")), "-"))
    rows.append(("lockstep: cycles per wall second", f"{ls['lockstep_cycles_per_s']:.4g}", "-"))
    rows.append(("lockstep: missed ticks / timeouts", f"{ls['missed_ticks']} / {ls['lockstep_timeouts']}", "-"))
    for k, v in rp.items():
        rows.append((f"replay: {k}", f"{v:.4g}" if isinstance(v, float) else str(v), "-"))
    table = Table(title=f"ROS 2 loop benchmark ({args.seconds:g} s, Megatorque, 500 Hz)")
    for c in ("quantity", "our four nodes (+ recorder)", "baseline: four trivial nodes"):
        table.add_column(c)
    for r in rows:
        table.add_row(*r)
    Console(width=140).print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
