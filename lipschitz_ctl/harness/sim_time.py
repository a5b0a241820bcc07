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
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["share_sim_time"]


def share_sim_time(nodes: Sequence[Any]) -> int:
    """Drive the clocks of the sim-time nodes among ``nodes`` from the first one's ``/clock`` subscription.

    Nodes without sim time (or anything that is not an rclpy node) are left alone.

    Returns
    -------
    int
        The ``/clock`` TimeSource subscriptions the sim-time nodes hold afterwards: 1 when two or more
        share one, else the number of sim-time nodes (0 or 1).
    """
    timed = [(node, ts) for node in nodes
             if (ts := getattr(node, "_time_source", None)) is not None and ts.ros_time_is_active]
    if len(timed) < 2:
        return len(timed)
    shared = timed[0][1]
    for node, own in timed[1:]:
        own.detach_node()  # destroys that node's /clock subscription; its clock stays on sim time
        shared.attach_clock(node.get_clock())
    return 1
