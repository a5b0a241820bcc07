"""One ``/clock`` subscription for all sim-time nodes of the in-process loop.

Every rclpy node with ``use_sim_time`` owns a ``TimeSource`` that subscribes to ``/clock`` and
deserializes each message into a ``rosgraph_msgs/Clock`` object: in a lockstep cycle that is one
typed message and one executor take per node (four nodes: 30–100 µs of a ~500-µs cycle,
measured against the same run without sim time). The nodes of one process can share a single
subscription — what their clocks read is the same latest ``/clock`` either way, since all their
clock callbacks run from the same executor queue before the sample that follows the clock message.
:func:`share_sim_time` keeps the first node's ``TimeSource`` subscribed, detaches the others'
subscriptions and attaches those nodes' clocks to the first one's source (rclpy's own
``TimeSource.attach_clock``: one source may drive several clocks). Every node keeps
``use_sim_time`` true and a sim-time clock; only the number of subscriptions changes.

rclpy keeps a node's time source in the private attribute ``Node._time_source`` (rclpy 7, Jazzy);
a node without it is treated as not on sim time (left as it is, with its own subscription).
``test_ros_harness.py`` checks that every node's clock follows ``/clock``.

In lockstep the clock's publisher, the plant, is in the same process too: :func:`drive_sim_time`
goes one step further and removes the ``/clock`` subscriptions altogether — the plant sets every
sim-time clock of the process as it publishes ``/clock`` (``PlantNode.clock_hooks``), which spares a
DDS delivery, an executor take and a typed message per cycle (what rclcpp's intra-process
communication would do). ``/clock`` is still published for other processes and the bag.

rclpy keeps a time source's clocks and its last time in ``TimeSource._associated_clocks`` and
``TimeSource._last_time_set`` (rclpy 7, Jazzy); :func:`drive_sim_time` sets both as
``TimeSource.clock_callback`` does (so a clock attached later starts at the last time), and returns
None — the caller then keeps the subscription — when they are missing.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["drive_sim_time", "share_sim_time"]


def _sim_time_sources(nodes: Sequence[Any]) -> list[tuple[Any, Any]]:
    return [(node, ts) for node in nodes
            if (ts := getattr(node, "_time_source", None)) is not None and ts.ros_time_is_active]


def drive_sim_time(nodes: Sequence[Any]) -> Callable[[int], None] | None:
    """Detach every ``/clock`` subscription of the sim-time nodes among ``nodes`` and return the function
    that sets all their clocks to a time [ns] (for ``PlantNode.clock_hooks``).

    Returns None (nothing changed) if no node is on sim time or this rclpy keeps its time source
    differently than :mod:`this module <lipschitz_ctl.harness.sim_time>` expects.
    """
    from rclpy.clock import ClockType
    from rclpy.time import Time

    timed = _sim_time_sources(nodes)
    if not timed or not all(hasattr(ts, "_associated_clocks") and hasattr(ts, "_last_time_set")
                            for _node, ts in timed):
        return None
    source = timed[0][1]
    for node, own in timed:
        own.detach_node()  # destroys that node's /clock subscription; its clock stays on sim time
        if own is not source:
            source.attach_clock(node.get_clock())
    clocks = tuple(source._associated_clocks)

    def set_time(ns: int) -> None:
        now = Time(nanoseconds=ns, clock_type=ClockType.ROS_TIME)
        source._last_time_set = now
        for clock in clocks:
            clock.set_ros_time_override(now)

    return set_time


def share_sim_time(nodes: Sequence[Any]) -> int:
    """Drive the clocks of the sim-time nodes among ``nodes`` from the first one's ``/clock`` subscription.

    Nodes without sim time (or anything that is not an rclpy node) are left alone.

    Returns
    -------
    int
        The ``/clock`` TimeSource subscriptions the sim-time nodes hold afterwards: 1 when two or more
        share one, else the number of sim-time nodes (0 or 1).
    """
    timed = _sim_time_sources(nodes)
    if len(timed) < 2:
        return len(timed)
    shared = timed[0][1]
    for node, own in timed[1:]:
        own.detach_node()  # destroys that node's /clock subscription; its clock stays on sim time
        shared.attach_clock(node.get_clock())
    return 1
