"""Issue 10: the loop across two hosts — the plant in one network namespace, the other nodes in another.

Two network namespaces joined by a veth pair stand for two machines on one subnet (each with its
own interfaces; DDS discovers across the link by multicast, ``ROS_AUTOMATIC_DISCOVERY_RANGE=
SUBNET``). In lockstep the recorded run equals the offline simulation bit for bit, so the loop
closed over the link exactly as in one process. Needs root (``ip netns``); README: "Across
machines".
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import uuid
from collections.abc import Iterator

import numpy as np
import pytest


def ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=20)


@pytest.fixture
def two_hosts() -> Iterator[tuple[str, str]]:
    """Namespaces (host_a, host_b) on 10.231.x.0/24, joined by a veth pair; removed afterwards."""
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("network namespaces need root and iproute2's `ip` (run as root to test two hosts)")
    tag = uuid.uuid4().hex[:6]
    a, b = f"lc{tag}a", f"lc{tag}b"
    net = 1 + int(tag[:2], 16) % 250
    try:
        ip("netns", "add", a)
        ip("netns", "add", b)
        ip("link", "add", f"v{tag}a", "type", "veth", "peer", "name", f"v{tag}b")
        for ns, side, host in ((a, "a", 1), (b, "b", 2)):
            dev = f"v{tag}{side}"
            ip("link", "set", dev, "netns", ns)
            ip("-n", ns, "addr", "add", f"10.231.{net}.{host}/24", "dev", dev)
            ip("-n", ns, "link", "set", dev, "up", "multicast", "on")
            ip("-n", ns, "link", "set", "lo", "up")
            ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)  # DDS discovery multicast
        yield a, b
    finally:
        for ns in (a, b):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=20)


def test_lockstep_loop_across_two_hosts_equals_the_offline_simulation(launch, two_hosts):
    from lipschitz_ctl.config import load_scenario_config
    from lipschitz_ctl.scenarios.megatorque import run_closed_loop
    from msg_utils import bags
    from msg_utils.batch_decode import decode_arrays, decode_joint_states

    host_a, host_b = two_hosts
    g = launch("lockstep")
    subnet = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    on_b = ["ip", "netns", "exec", host_b]
    procs = {"recorder": g.start("recorder", env=subnet, prefix=on_b, bag_dir=str(g.workdir), bag_name="two")}
    procs |= {n: g.start(n, env=subnet, prefix=on_b) for n in ("observer", "estimator", "controller")}
    procs["plant"] = g.start("plant", env=subnet, prefix=["ip", "netns", "exec", host_a], duration_s=0.6,
                             shutdown_when_done=True, start_nodes=["observer", "estimator", "controller", "recorder"],
                             start_delay_s=1.0, startup_timeout_s=60.0)
    assert procs["plant"].wait(120) == 0, procs["plant"].tail()
    for n in ("recorder", "observer", "estimator", "controller"):
        procs[n].send(signal.SIGINT)
    rcs = {n: procs[n].wait(20) for n in ("recorder", "observer", "estimator", "controller")}
    assert set(rcs.values()) == {0}, rcs
    assert "watchdog" not in procs["plant"].output() and "starting after" not in procs["plant"].output()
    msgs = list(bags.iter_raw(g.workdir / "two"))
    counts = bags.topic_counts(msgs)
    assert counts["/joint_states"] == 300 and counts["/joint_commands"] == 300 and counts["/estimator/estimate"] == 300
    states = decode_joint_states([m.data for m in msgs if m.topic == "/joint_states"])
    cmds = decode_arrays([m.data for m in msgs if m.topic == "/joint_commands"])
    off = run_closed_loop(load_scenario_config("megatorque", overrides=["sim.t_final=0.6"]), "adaptive")
    assert np.array_equal(states.position, off.q_meas) and np.array_equal(cmds.values, off.tau_cmd)
