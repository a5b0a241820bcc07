"""The suite's nodes drive a ros2_control robot by parameters and remaps only (issue 12).

The robot is ``ros2_control_contract`` (its own process): the simulated arm behind exactly
joint_state_broadcaster's ``/joint_states`` (joints named ``base_joint`` / ``elbow_joint``, published
in the order elbow, base) and an effort forward_command_controller's
``/effort_controller/commands`` (``Float64MultiArray``, data only, the controller's joint order).
The estimator and controller are the installed executables (what ``ros2 run`` starts), each its own
process, configured with ``joint_names``, the controller with ``origin:=first_sample``,
``command_format:=ros2_control``, ``command_joints`` and the remap
``-r /joint_commands:=/effort_controller/commands`` — the README recipe.

Acceptance: the adaptive loop (5.79) tracks q_d1 = 0.5 sin(pi t): peak |e1| after the first cycle
(t >= 2 s) < 0.04 rad (the thesis's bound, Sec. 5.2.3). Nothing else is timed.
"""

from __future__ import annotations

import math

from lipschitz_ctl.harness.processes import Graph, domain_lease, stop_and_collect

ROBOT_JOINTS = ["base_joint", "elbow_joint"]
REMAP = ["-r", "/joint_commands:=/effort_controller/commands"]
SECONDS = 5.0


def run_loop(g: Graph) -> dict:
    """Robot + estimator + controller on ``g``; the probe's records of one SECONDS-long run."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, Header

    from msg_utils.qos import latched_profile

    probe = g.probe()
    reliable = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
    states = probe.subscribe("/joint_states", JointState, reliable)
    commands = probe.subscribe("/effort_controller/commands", Float64MultiArray, reliable)
    origin = probe.subscribe("/plant/origin", Header, latched_profile())
    # the robot starts once the probe, the estimator and the controller read its states and a command
    # publisher is matched (a real robot runs anyway; the nodes then start from the first sample they see)
    # lockstep_timeout_s 10: a timeout means a node died, not a loaded machine (lockstep only)
    robot = g.start("ros2_control_contract", start_subscribers=3, start_delay_s=1.5, duration_s=SECONDS,
                    lockstep_timeout_s=10.0, joints=ROBOT_JOINTS, state_joints=["elbow_joint", "base_joint"],
                    arm_joints=ROBOT_JOINTS)
    est = g.start("estimator", joint_names=ROBOT_JOINTS)
    ctl = g.start("controller", joint_names=ROBOT_JOINTS, origin="first_sample", command_format="ros2_control",
                  command_joints=ROBOT_JOINTS, ros_args=REMAP)
    n = round(SECONDS * 500)
    probe.spin_until(lambda: len(states) >= n or not robot.alive, 180, f"{n} joint states")
    probe.spin_for(0.5)
    rcs = stop_and_collect([est, ctl], timeout=30)
    assert robot.wait(30) == 0, robot.tail()
    assert rcs == {"estimator": 0, "controller": 0}, (est.tail(), ctl.tail())
    assert len(states) == n, robot.tail()
    assert "rejected" not in robot.output()  # every command had the contract's shape
    assert commands and all(len(m.data) == 2 and m.layout.dim == [] for _, m in commands)  # data only
    assert all(list(m.name) == ["elbow_joint", "base_joint"] for _, m in states)
    return {"states": [m for _, m in states], "origin": [m for _, m in origin], "robot": robot.output(),
            "controller": ctl.output()}


def peak_e1(states: list, t0: float) -> float:
    """Peak of q1 - 0.5 sin(pi t) over t >= 2 s (q1 = base_joint, the second element of /joint_states)."""
    worst = 0.0
    for m in states:
        t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec - t0
        if t >= 2.0:
            worst = max(worst, abs(m.position[1] - 0.5 * math.sin(math.pi * t)))
    return worst


def test_adaptive_loop_closes_and_tracks_through_the_ros2_control_contract(tmp_path):
    """Lockstep (the contract node's test mode: /clock, one period per answered sample): whatever the load."""
    with domain_lease() as did, Graph(tmp_path, did, mode="lockstep") as g:
        r = run_loop(g)
    assert "(0 lockstep timeouts)" in r["robot"]  # every sample was answered by a command
    assert r["origin"] == []  # lockstep: sim time from 0 (origin first_sample applies in real time)
    assert peak_e1(r["states"], 0.0) < 0.04  # Sec. 5.2.3's bound; measured 0.0043 rad


def test_realtime_loop_closes_through_the_ros2_control_contract_with_the_controllers_origin(tmp_path):
    """Real time, as on a robot: the controller fixes t0 at its first sample and publishes it; tracking is
    judged only when the robot's timer kept up (in real time it depends on the machine's load)."""
    import re

    with domain_lease() as did, Graph(tmp_path, did, mode="realtime") as g:
        r = run_loop(g)
    assert len(r["origin"]) >= 1 and r["origin"][0].frame_id.startswith("megatorque/controller/")
    assert "experiment origin fixed at the first joint state" in r["controller"]
    t0 = r["origin"][0].stamp.sec + 1e-9 * r["origin"][0].stamp.nanosec
    late = int(re.search(r"\((\d+) periods caught up late\)", r["robot"]).group(1))
    stale = r["controller"].count("dropped input")
    if late == 0 and stale == 0:
        assert peak_e1(r["states"], t0) < 0.04
