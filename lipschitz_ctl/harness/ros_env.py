"""An isolated rclpy context: own DDS domain, localhost-only discovery, guaranteed cleanup."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from ..nodes.dds_transport import isolate_discovery

__all__ = ["default_domain_id", "domain_busy", "domain_lease", "isolate_discovery", "reserve_domain_id",
           "ros_context"]

#: Domain IDs usable on Linux with Fast DDS's default port mapping.
MAX_DOMAIN_ID = 101


def default_domain_id() -> int:
    """``$ROS_DOMAIN_ID`` if set, else one reserved for this process (:func:`reserve_domain_id`)."""
    env = os.environ.get("ROS_DOMAIN_ID")
    if env:
        return int(env)
    return reserve_domain_id()


#: Where the per-domain lock files live (one namespace for every reservation on this machine).
LOCK_DIR = os.path.join(tempfile.gettempdir(), "lipschitz_ctl-ros-domains")
_RESERVED: list[tuple[Any, int]] = []  # (open lock file, id): a reservation lasts as long as the process
_LEASES = [0]  # leases handed out by this process (successive leases rotate through the ids)


def domain_busy(domain_id: int, participants: int = 4) -> bool:
    """True if a DDS participant of another program already uses ``domain_id`` on this machine.

    Checks the RTPS metatraffic unicast ports of the first ``participants`` participant ids
    (7400 + 250 d + 10 + 2 i), which every Fast DDS participant binds without address reuse.
    """
    import socket

    for i in range(participants):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            try:
                sock.bind(("0.0.0.0", 7400 + 250 * domain_id + 10 + 2 * i))
            except OSError:
                return True
    return False


def _claim(domain_id: int) -> Any | None:
    """The open, exclusively ``flock``-ed lock file of ``domain_id``, or None if it is taken or busy."""
    import fcntl

    os.makedirs(LOCK_DIR, exist_ok=True)
    f = open(os.path.join(LOCK_DIR, f"{domain_id}.lock"), "a")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        return None
    if domain_busy(domain_id):
        f.close()
        return None
    return f


def _candidates(rotation: int = 0) -> list[int]:
    # 7 is coprime to MAX_DOMAIN_ID (101): successive leases start 7 ids apart
    start = (os.getpid() + 7 * rotation) % MAX_DOMAIN_ID
    return [1 + (start + i) % MAX_DOMAIN_ID for i in range(MAX_DOMAIN_ID)]


def reserve_domain_id() -> int:
    """A DDS domain id no other process of this machine holds, reserved for this process's lifetime.

    Test runs (and in-process harness runs) beside each other must not share a domain: with
    localhost discovery every participant of a domain sees every other one — a second run's
    controller is then a second publisher on ``/joint_commands``, and the plant rightly refuses
    commands. Each candidate id is claimed with an exclusive ``flock`` on a file in
    :data:`LOCK_DIR` (released by the kernel when the process ends, even on SIGKILL) and skipped
    if another program's participants already use it (:func:`domain_busy`); the search starts at
    an offset derived from the pid so that concurrent runs rarely contend. :func:`domain_lease`
    claims from the same namespace for a shorter scope.

    Raises
    ------
    RuntimeError
        If every id in 1..MAX_DOMAIN_ID is taken.
    """
    if _RESERVED:
        return _RESERVED[0][1]
    for did in _candidates():
        f = _claim(did)
        if f is not None:
            _RESERVED.append((f, did))
            return did
    raise RuntimeError(f"every ROS domain id 1..{MAX_DOMAIN_ID} is reserved by another process")


@contextmanager
def domain_lease() -> Iterator[int]:
    """A domain id held exclusively until the block ends (e.g. one fault test's process graph).

    Successive leases of one process never start at the id just released: DDS peers of the last
    run may still be in its discovery data (their lease has not expired).

    Raises
    ------
    RuntimeError
        If every id in 1..MAX_DOMAIN_ID is taken.
    """
    _LEASES[0] += 1
    for did in _candidates(_LEASES[0]):
        f = _claim(did)
        if f is None:
            continue
        try:
            yield did
        finally:
            f.close()  # releases the lock
        return
    raise RuntimeError(f"every ROS domain id 1..{MAX_DOMAIN_ID} is reserved by another process")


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
