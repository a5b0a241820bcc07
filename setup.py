"""setuptools/colcon part of the build (ament_python); the metadata is in pyproject.toml [project].

What stays here is what [project] cannot say: the packages, the ``data_files``
that make this an ament package under colcon (the ament index marker,
package.xml, ``config/*.yaml`` and the Fast DDS profiles ``config/*.xml`` under ``share/``),
and license and python_requires (see
pyproject.toml). ``colcon build`` installs the console scripts of
[project.scripts] into ``lib/lipschitz_ctl`` (setup.cfg) so that
``ros2 run lipschitz_ctl <exe>`` finds them; ``pip install`` puts them in
``bin/``. ROS packages (rclpy, message packages) are deliberately not
dependencies: on a ROS machine they come from /opt/ros/jazzy, here from the
wheels in requirements-ros.txt.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "lipschitz_ctl"

setup(
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*", "msg_utils", "msg_utils.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml") + glob("config/*.xml"))),
        (f"share/{PACKAGE}/config/systems", sorted(glob("config/systems/*.yaml"))),
    ],
    license="Apache-2.0",
    python_requires=">=3.10",
    zip_safe=False,
)
