"""An isolated rclpy context: own DDS domain, localhost-only discovery, guaranteed cleanup."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

#: Domain IDs usable on Linux with Fast DDS's default port mapping.
MAX_DOMAIN_ID = 101


def default_domain_id() -> int:
    """``$ROS_DOMAIN_ID`` if set, else one reserved for this process (:func:`reserve_domain_id`)."""
    env = os.environ.get("ROS_DOMAIN_ID")
    if env:
        return int(env)
    return reserve_domain_id()


_RESERVED: list[Any] = []  # open lock files: a reservation lasts as long as the process


def reserve_domain_id() -> int:
    """A DDS domain id no other process of this machine holds, reserved for this process's lifetime.

    Test runs (and in-process harness runs) beside each other must not share a domain: with
    localhost discovery every participant of a domain sees every other one — a second run's
    controller is then a second publisher on ``/joint_commands``, and the plant rightly refuses
    commands. Each candidate id is claimed with an exclusive ``flock`` on a file in the temp
    directory (released by the kernel when the process ends, even on SIGKILL); the search starts
    at an offset derived from the pid so that concurrent runs rarely contend.

    Raises
    ------
    RuntimeError
        If every id in 1..MAX_DOMAIN_ID is held.
    """
    import fcntl

    if _RESERVED:
        return int(_RESERVED[0][1])
    start = os.getpid() % MAX_DOMAIN_ID
    for i in range(MAX_DOMAIN_ID):
        did = 1 + (start + i) % MAX_DOMAIN_ID
        f = open(os.path.join(tempfile.gettempdir(), f"lipschitz_ctl-ros-domain-{did}.lock"), "a+")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _RESERVED.append((f, did))
        return did
    raise RuntimeError(f"every ROS domain id 1..{MAX_DOMAIN_ID} is reserved by another process")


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
