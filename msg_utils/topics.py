"""The topics of the node suite: names and message types (one table, used by nodes and bags)."""

from __future__ import annotations

JOINT_STATES = "/joint_states"
JOINT_COMMANDS = "/joint_commands"
GROUND_TRUTH = "/plant/ground_truth"
OBSERVER_STATE = "/observer/state"
ESTIMATE = "/estimator/estimate"
DIAGNOSTICS = "/diagnostics"
CLOCK = "/clock"
#: The experiment's time origin and epoch (std_msgs/Header: stamp = t0, frame_id = epoch id), latched.
ORIGIN = "/plant/origin"
#: Start-up handshake: each node's matched publishers per input topic (diagnostic_msgs/DiagnosticStatus,
#: name = node, values = topic -> count), latched. Not part of a run's data (not recorded).
MATCHES = "/lipschitz_ctl/matches"

JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
ARRAY_TYPE = "std_msgs/msg/Float64MultiArray"
DIAGNOSTIC_TYPE = "diagnostic_msgs/msg/DiagnosticArray"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
HEADER_TYPE = "std_msgs/msg/Header"

#: topic -> ROS 2 message type name of every topic of a run.
TOPIC_TYPES: dict[str, str] = {
    JOINT_STATES: JOINT_STATE_TYPE,
    JOINT_COMMANDS: ARRAY_TYPE,
    GROUND_TRUTH: ARRAY_TYPE,
    OBSERVER_STATE: ARRAY_TYPE,
    ESTIMATE: ARRAY_TYPE,
    DIAGNOSTICS: DIAGNOSTIC_TYPE,
    CLOCK: CLOCK_TYPE,
    ORIGIN: HEADER_TYPE,
}


def message_class(msgtype: str) -> type:
    """The rclpy message class of ``"pkg/msg/Name"``."""
    import importlib

    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)  # type: ignore[no-any-return]


def subsystem_output(i: int) -> str:
    """``/subsystem_<i>/y``: the output yᵢ of subsystem i (1-based) of a large-scale plant (Chapter 3)."""
    return f"/subsystem_{int(i)}/y"


def subsystem_input(i: int) -> str:
    """``/subsystem_<i>/u``: the input uᵢ its local controller computes from yᵢ alone (3.43)."""
    return f"/subsystem_{int(i)}/u"


def large_scale_topic_types(n_subsystems: int) -> dict[str, str]:
    """Topic -> type of a decentralized run with ``n_subsystems`` subsystems (what its bag holds)."""
    out = {CLOCK: CLOCK_TYPE, ORIGIN: HEADER_TYPE, GROUND_TRUTH: ARRAY_TYPE, DIAGNOSTICS: DIAGNOSTIC_TYPE}
    for i in range(1, int(n_subsystems) + 1):
        out[subsystem_output(i)] = ARRAY_TYPE
        out[subsystem_input(i)] = ARRAY_TYPE
    return out
