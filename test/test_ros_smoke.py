"""Real ROS 2 works here: a JointState round trip over DDS, and the colcon layout `ros2 run` uses."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest


def test_jointstate_round_trip_events_executor(ros_context) -> None:
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    talker = Node("smoke_talker", context=ros_context)
    listener = Node("smoke_listener", context=ros_context)
    got: list[JointState] = []
    pub = talker.create_publisher(JointState, "/smoke/joint_states", qos)
    listener.create_subscription(JointState, "/smoke/joint_states", got.append, qos)
    ex = EventsExecutor(context=ros_context)
    ex.add_node(talker)
    ex.add_node(listener)
    try:
        deadline = time.monotonic() + 10.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert pub.get_subscription_count() == 1, "subscription not discovered within 10 s"
        msg = JointState()
        msg.header.stamp = talker.get_clock().now().to_msg()
        msg.name = ["base", "elbow"]
        msg.position = [0.25, -1.5]
        msg.velocity = [3.0, 0.125]
        msg.effort = [12.0, -4.0]
        while not got and time.monotonic() < deadline:
            pub.publish(msg)
            ex.spin_once(timeout_sec=0.05)
        assert got, "no message received within 10 s"
        rx = got[0]
        assert list(rx.name) == ["base", "elbow"]
        assert list(rx.position) == [0.25, -1.5]
        assert list(rx.velocity) == [3.0, 0.125]
        assert list(rx.effort) == [12.0, -4.0]
        assert rx.header.stamp == msg.header.stamp
    finally:
        ex.shutdown(timeout_sec=1.0)
        talker.destroy_node()
        listener.destroy_node()


def _install_prefix() -> Path:
    from lipschitz_ctl.harness.processes import INSTALL as prefix

    if not (prefix / "share" / "ament_index").is_dir():
        pytest.fail("colcon install layout missing: run `bash scripts/setup.sh` (make setup)")
    return prefix


def test_colcon_layout_found_through_ament_index(monkeypatch: pytest.MonkeyPatch) -> None:
    prefix = _install_prefix()
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    assert Path(get_package_prefix("lipschitz_ctl")) == prefix
    share = Path(get_package_share_directory("lipschitz_ctl"))
    assert (share / "package.xml").is_file()
    assert (share / "config" / "flexible-link.yaml").is_file()


def test_ros2_run_equivalent_executes_installed_script() -> None:
    """`ros2 run lipschitz_ctl lipschitz-ctl list` == run <prefix>/lib/lipschitz_ctl/lipschitz-ctl."""
    exe = _install_prefix() / "lib" / "lipschitz_ctl" / "lipschitz-ctl"
    assert os.access(exe, os.X_OK)
    env = dict(os.environ, AMENT_PREFIX_PATH=str(exe.parents[2]))
    out = subprocess.run([str(exe), "list", "--json"], capture_output=True, text=True, timeout=60, env=env,
                         cwd="/")
    assert out.returncode == 0, out.stderr
    assert '"flexible-link"' in out.stdout
