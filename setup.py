"""ament_python build script for lipschitz_ctl.

``colcon build`` installs console scripts into ``lib/lipschitz_ctl`` (see
setup.cfg) so that ``ros2 run lipschitz_ctl <exe>`` finds them; package.xml,
the ament index marker and ``config/*.yaml`` go under ``share/``.
ROS packages (rclpy, message packages) are deliberately *not* in
``install_requires``: on a ROS machine they come from /opt/ros/jazzy, here from
the wheels in requirements-ros.txt.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "lipschitz_ctl"

NODES = ["plant", "observer", "controller", "estimator", "recorder"]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*", "msg_utils", "msg_utils.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml"))),
    ],
    install_requires=["numpy", "scipy", "PyYAML", "pydantic>=2.6"],
    zip_safe=False,
    maintainer="lipschitz_ctl developers",
    maintainer_email="dev@lipschitz-ctl.invalid",
    description="Adaptive output feedback control of nonlinear systems on ROS 2",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "lipschitz-ctl = lipschitz_ctl.cli:main",
            *[f"{node} = lipschitz_ctl.nodes.entry:{node}_main" for node in NODES],
        ],
    },
)
