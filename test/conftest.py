"""Shared fixtures: repository paths and seeded random generators."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


# --- DDS isolation for every ROS test in this run (read by rmw when a Context is initialised).
import os  # noqa: E402

from lipschitz_ctl.harness.ros_env import reserve_domain_id  # noqa: E402

# a domain no other run on this machine holds (flock-reserved for this pytest process; child
# processes started by the tests inherit it through the environment)
os.environ["ROS_DOMAIN_ID"] = str(reserve_domain_id())
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


@pytest.fixture
def ros_context():
    """A fresh, initialised rclpy Context, shut down even when the test fails."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)
