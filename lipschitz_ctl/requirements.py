"""What an optional part of the package needs, said in one line when it is missing.

The design library and the offline CLI need only the ``[project]`` dependencies.
Chapter 3's LMI route needs the ``[lmi]`` extra (cvxpy), the bag tooling the
``[ros]`` extra; ROS 2 (rclpy and the message packages) comes from a ROS 2 Jazzy
install or its PyPI wheels (``requirements-ros.txt``).
A command that needs one of them and does not find it ends with one line on
stderr naming what to install, not with a traceback.
"""

from __future__ import annotations

#: Python modules of a ROS 2 Jazzy installation (never pip dependencies of this package).
ROS_MODULES = frozenset({
    "rclpy", "rcl_interfaces", "rosidl_runtime_py", "rosidl_parser", "rpyutils", "ament_index_python",
    "builtin_interfaces", "sensor_msgs", "std_msgs", "diagnostic_msgs", "rosgraph_msgs", "lifecycle_msgs",
    "geometry_msgs", "action_msgs", "unique_identifier_msgs", "service_msgs", "type_description_interfaces",
})

#: Python module → the extra of this package that provides it.
EXTRA_MODULES = {"cvxpy": "lmi", "clarabel": "lmi", "scs": "lmi", "sympy": "lmi", "mpmath": "lmi", "rosbags": "ros",
                 "mcap": "ros", "mcap_ros2": "test"}


def missing_requirement(exc: BaseException) -> str | None:
    """The one-line explanation for a ``ModuleNotFoundError`` of an optional requirement, else ``None``."""
    if not isinstance(exc, ModuleNotFoundError) or not exc.name:
        return None
    root = exc.name.split(".")[0]
    if root in ROS_MODULES:
        return (
            f"this needs ROS 2 Jazzy (no module named {root!r}): source /opt/ros/jazzy/setup.bash, or install "
            "ROS 2 Jazzy's PyPI wheels (requirements-ros.txt in the source tree)"
        )
    if root in EXTRA_MODULES:
        extra = EXTRA_MODULES[root]
        return f"this needs the [{extra}] extra (no module named {root!r}): pip install 'lipschitz_ctl[{extra}]'"
    return None
