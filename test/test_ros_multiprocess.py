"""The node executables as separate processes (what `ros2 run` starts), found through the ament index.

Lockstep over five processes (plant, observer, estimator, controller, recorder) on an isolated
domain: the loop closes, the recorder's bag closes cleanly on SIGTERM, the other nodes exit on
SIGINT, and the recorded run equals the offline simulation.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from lipschitz_ctl.harness.processes import INSTALL, NODES, node_env
from lipschitz_ctl.nodes.entry import STACK_DUMP_SIGNAL

REPO = Path(__file__).resolve().parents[1]


def colcon_env() -> dict[str, str]:
    """What `source install/setup.bash` would set for this package, on the session's domain."""
    return node_env(int(os.environ["ROS_DOMAIN_ID"]))


@pytest.fixture
def ament(monkeypatch):
    if not (INSTALL / "lib" / "lipschitz_ctl" / "plant").exists():
        pytest.fail("colcon install missing: run `bash scripts/setup.sh` (make setup) first")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(INSTALL))
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    return Path(get_package_prefix("lipschitz_ctl")), Path(get_package_share_directory("lipschitz_ctl"))


def test_every_node_is_found_through_the_ament_index(ament):
    prefix, share = ament
    assert prefix == INSTALL
    for node in NODES:
        exe = prefix / "lib" / "lipschitz_ctl" / node
        assert exe.is_file() and os.access(exe, os.X_OK), exe
    for f in ("ros.yaml", "megatorque_nodes.yaml", "flexible_link_nodes.yaml", "megatorque.yaml"):
        assert (share / "config" / f).is_file(), f


def test_nodes_as_processes_form_the_lockstep_loop(ament, tmp_path):
    from lipschitz_ctl.config import load_scenario_config
    from lipschitz_ctl.scenarios.megatorque import run_closed_loop
    from msg_utils import bags
    from msg_utils.batch_decode import decode_arrays, decode_joint_states

    prefix, share = ament
    env = colcon_env()
    params = ["--params-file", str(share / "config" / "ros.yaml"),
              "--params-file", str(share / "config" / "megatorque_nodes.yaml")]
    # node-qualified (-p node:name:=value): a node's own entry in a params file beats a bare -p
    extra = {
        "plant": ["duration_s:=0.6", "start_nodes:=[observer,estimator,controller,recorder]",
                  "shutdown_when_done:=true"],
        "recorder": [f"bag_dir:={tmp_path}", "bag_name:=mp"],
    }
    procs: dict[str, subprocess.Popen[bytes]] = {}
    logs = {n: (tmp_path / f"{n}.log").open("wb") for n in NODES}
    try:
        for node in ("recorder", "observer", "estimator", "controller", "plant"):
            sets = ["mode:=lockstep", "use_sim_time:=true", *extra.get(node, [])]
            cmd = [str(prefix / "lib" / "lipschitz_ctl" / node), "--ros-args", *params,
                   *[a for kv in sets for a in ("-p", f"{node}:{kv}")]]
            procs[node] = subprocess.Popen(cmd, env=env, stdout=logs[node], stderr=subprocess.STDOUT)
        rc = procs["plant"].wait(timeout=60)
        assert rc == 0, (tmp_path / "plant.log").read_text()
        procs["recorder"].send_signal(signal.SIGTERM)
        for node in ("observer", "estimator", "controller"):
            procs[node].send_signal(signal.SIGINT)
        for node, p in procs.items():
            try:
                rc = p.wait(timeout=20)
            except subprocess.TimeoutExpired:  # say what the process was doing (its stacks), not only that it hung
                p.send_signal(STACK_DUMP_SIGNAL)
                time.sleep(1.0)
                tail = (tmp_path / f"{node}.log").read_text()[-2000:]
                pytest.fail(f"{node} still running 20 s after its signal: {tail}")
            assert rc == 0, f"{node}: {(tmp_path / f'{node}.log').read_text()[-2000:]}"
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait(timeout=10)
        for f in logs.values():
            f.close()
    bag = tmp_path / "mp"
    assert (bag / "metadata.yaml").is_file()  # closed cleanly on SIGTERM
    msgs = list(bags.iter_raw(bag))
    counts = bags.topic_counts(msgs)
    assert counts["/joint_states"] == 300 and counts["/joint_commands"] == 300
    assert counts["/estimator/estimate"] == 300 and counts["/observer/state"] == 300
    states = decode_joint_states([m.data for m in msgs if m.topic == "/joint_states"])
    cmds = decode_arrays([m.data for m in msgs if m.topic == "/joint_commands"])
    cfg = load_scenario_config("megatorque", overrides=["sim.t_final=0.6"])
    off = run_closed_loop(cfg, "adaptive")
    assert np.array_equal(states.position, off.q_meas) and np.array_equal(cmds.values, off.tau_cmd)
    assert "watchdog" not in (tmp_path / "plant.log").read_text()
    time.sleep(0)
