"""An isolated rclpy context: own DDS domain, localhost-only discovery, guaranteed cleanup."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

#: Domain IDs usable on Linux with Fast DDS's default port mapping.
MAX_DOMAIN_ID = 101


def default_domain_id() -> int:
    """``$ROS_DOMAIN_ID`` if set, else one derived from the process id (1..101)."""
    env = os.environ.get("ROS_DOMAIN_ID")
    if env:
        return int(env)
    return 1 + os.getpid() % MAX_DOMAIN_ID


def isolate_discovery() -> None:
    """Keep DDS discovery on this machine (unless the caller chose otherwise)."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@contextmanager
def ros_context(domain_id: int | None = None) -> Iterator[Any]:
    """A fresh, initialized ``rclpy.context.Context`` on ``domain_id``; shut down on exit."""
    import rclpy
    from rclpy.context import Context

    isolate_discovery()
    ctx = Context()
    did = default_domain_id() if domain_id is None else int(domain_id)
    if not 0 <= did <= MAX_DOMAIN_ID:
        raise ValueError(f"ROS domain id must be in 0..{MAX_DOMAIN_ID}, got {did}")
    rclpy.init(context=ctx, domain_id=did)
    try:
        yield ctx
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)
