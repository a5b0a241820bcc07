"""Console scripts of the ROS 2 node executables (``ros2 run lipschitz_ctl <node>``).

Each forwards to ``lipschitz_ctl.nodes.entry.<node>_main``. Without ROS 2 (a
plain ``pip install``) the node's import of rclpy fails: that ends with one
line naming what to install (:mod:`lipschitz_ctl.requirements`), exit status 2.
"""

from __future__ import annotations

import importlib
import sys

from .requirements import missing_requirement

NODES = ("plant", "observer", "controller", "estimator", "recorder", "ros2_control_contract")


def launch(node: str) -> int:
    """Run node executable ``node`` (one of :data:`NODES`); returns the exit status."""
    try:
        entry = importlib.import_module(".nodes.entry", __package__)
        return int(getattr(entry, f"{node}_main")())
    except ModuleNotFoundError as exc:
        hint = missing_requirement(exc)
        if hint is None:
            raise
        print(f"{node}: error: {hint}", file=sys.stderr)
        return 2


def plant() -> int:
    """``plant``: see :func:`lipschitz_ctl.nodes.entry.plant_main`."""
    return launch("plant")


def observer() -> int:
    """``observer``: see :func:`lipschitz_ctl.nodes.entry.observer_main`."""
    return launch("observer")


def controller() -> int:
    """``controller``: see :func:`lipschitz_ctl.nodes.entry.controller_main`."""
    return launch("controller")


def estimator() -> int:
    """``estimator``: see :func:`lipschitz_ctl.nodes.entry.estimator_main`."""
    return launch("estimator")


def recorder() -> int:
    """``recorder``: see :func:`lipschitz_ctl.nodes.entry.recorder_main`."""
    return launch("recorder")


def ros2_control_contract() -> int:
    """``ros2_control_contract``: see :func:`lipschitz_ctl.nodes.entry.ros2_control_contract_main`."""
    return launch("ros2_control_contract")
