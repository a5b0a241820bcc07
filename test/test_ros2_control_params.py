"""The ros2_control parameters of the nodes (issue 12): joint names, command format and order, origin.

In-process, real rclpy nodes (no messages exchanged: what each parameter does to the node's
reading and its published command), and the `--out` replay of a bag in this project's own layout
with its recorded ground truth (errors vs truth against an independent computation).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.parameter import Parameter

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.errors import ConfigError

ROBOT = ["base_joint", "elbow_joint"]


@pytest.fixture(scope="module")
def cfg():
    return load_scenario_config("megatorque")


def test_ros2_control_command_is_bare_data_in_the_controllers_order(ros_context, cfg):
    from lipschitz_ctl.nodes.controller import ControllerNode
    from msg_utils.conversions import read_joint_state

    node = ControllerNode(context=ros_context, cfg=cfg, parameter_overrides=[
        Parameter("joint_names", value=ROBOT), Parameter("command_format", value="ros2_control"),
        Parameter("command_joints", value=["elbow_joint", "base_joint"])])
    try:
        msg = node.command_message([10.0, 3.0], 1.25)  # (base, elbow)
        assert list(msg.data) == [3.0, 10.0] and list(msg.layout.dim) == []  # elbow first, no stamp
        assert node.state_names == ("base_joint", "elbow_joint") and node.names == ("base", "elbow")
        from msg_utils.conversions import make_joint_state

        js = make_joint_state(["elbow_joint", "base_joint"], [0.2, 0.1], [2.0, 1.0], [4.0, 9.0], 0.5)
        s = read_joint_state(js, node.state_names)  # what the node reads: scenario order
        assert s.position.tolist() == [0.1, 0.2] and s.effort.tolist() == [9.0, 4.0]
    finally:
        node.destroy_node()
    labelled = ControllerNode(context=ros_context, cfg=cfg)
    try:
        m = labelled.command_message([10.0, 3.0], 1.25)
        assert m.layout.dim[0].label == "base,elbow,stamp" and list(m.data) == [10.0, 3.0, 1.25]  # unchanged
    finally:
        labelled.destroy_node()


def test_a_robots_other_joints_are_ignored_with_joint_names():
    from lipschitz_ctl.nodes.sample_consumer import select_joints
    from msg_utils.conversions import make_joint_state
    from msg_utils.errors import MalformedMessageError

    js = make_joint_state(["gripper", "elbow_joint", "base_joint"], [9.0, 0.2, 0.1], [9.0, 2.0, 1.0],
                          [float("nan"), 4.0, 9.0], 0.5)
    s = select_joints(js, ("base_joint", "elbow_joint"))
    assert s.position.tolist() == [0.1, 0.2] and s.velocity.tolist() == [1.0, 2.0] and s.effort.tolist() == [9.0, 4.0]
    assert s.stamp == 0.5  # the gripper's NaN effort is not ours
    with pytest.raises(MalformedMessageError, match=r"lack the joints \['wrist'\]"):
        select_joints(js, ("base_joint", "wrist"))
    js.effort = [1.0, float("nan"), 2.0]
    with pytest.raises(MalformedMessageError, match=r"effort holds NaN/Inf for \['base_joint', 'elbow_joint'\]"):
        select_joints(js, ("base_joint", "elbow_joint"))


@pytest.mark.parametrize(("params", "match"), [
    ({"joint_names": ["base_joint"]}, r"joint_names has 1 entries \['base_joint'\], the scenario has 2 joints"),
    ({"joint_names": ROBOT, "command_format": "ros2_control", "command_joints": ["base_joint", "wrist"]},
     r"command_joints \['base_joint', 'wrist'\] must order exactly the joints \['base_joint', 'elbow_joint'\]"),
    ({"command_format": "json"}, r"command_format must be one of \['labelled', 'ros2_control'\]"),
    ({"origin": "robot"}, r"origin must be one of \['plant', 'first_sample'\]"),
])
def test_bad_ros2_control_parameters_are_one_line_config_errors(ros_context, cfg, params, match):
    from lipschitz_ctl.nodes.controller import ControllerNode

    with pytest.raises(ConfigError, match=match):
        ControllerNode(context=ros_context, cfg=cfg,
                       parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


def test_out_on_a_project_bag_compares_with_its_recorded_truth(tmp_path):
    """A bag in the suite's own layout (labelled /plant/ground_truth): --out figures and errors use the truth."""
    from rclpy.serialization import serialize_message

    from lipschitz_ctl.bag_input import joint_map
    from lipschitz_ctl.harness.foreign_bag import ForeignBagSpec, write_foreign_bag
    from lipschitz_ctl.replay_mapped import replay_mapped
    from msg_utils.bags import BagWriter
    from msg_utils.conversions import make_array, make_joint_state
    from msg_utils.qos import topic_qos

    truth = write_foreign_bag(tmp_path / "src", ForeignBagSpec(seconds=4.0))
    bag = tmp_path / "suite_bag"
    types = {"/joint_states": "sensor_msgs/msg/JointState", "/plant/ground_truth": "std_msgs/msg/Float64MultiArray"}
    topics = {t: (ty, topic_qos(t, "lockstep")) for t, ty in types.items()}
    with BagWriter(bag, topics) as w:
        for k, t in enumerate(truth.t.tolist()):
            ns = round(t * 1e9)
            w.write("/joint_states", ns, serialize_message(make_joint_state(
                ["base", "elbow"], truth.q_meas[k], truth.qd_meas[k], truth.tau[k], t)))
            w.write("/plant/ground_truth", ns, serialize_message(make_array(["I", "d"], [truth.I[k], truth.d[k]], t)))
    res = replay_mapped(bag, joint_map(("base", "elbow")), method="gradient", out=tmp_path / "o")
    err = res["vs_truth"]["d_hat"]
    data = np.genfromtxt(tmp_path / "o" / "estimates.csv", delimiter=",", names=True)
    m = data["t_s"] >= 2.0
    e = data["d_hat_N_m"][m] - truth.d[m]
    assert err["samples"] == int(m.sum()) == 1000
    assert err["rms_error"] == pytest.approx(math.sqrt(float(np.mean(e**2))), rel=1e-9)
    assert err["correlation"] == pytest.approx(float(np.corrcoef(data["d_hat_N_m"][m], truth.d[m])[0, 1]), rel=1e-9)
    assert np.array_equal(data["d_true_N_m"], truth.d) and np.array_equal(data["I_true_kg_m2"], truth.I)
    assert res["vs_truth"]["I_hat"]["samples"] == 1000 and (tmp_path / "o" / "estimates.png").stat().st_size > 10_000
