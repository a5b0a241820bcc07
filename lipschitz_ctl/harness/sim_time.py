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
if it is missing the nodes are left as they are (each with its own subscription) and the function
says so by returning False. ``test_ros_harness.py`` checks that every node's clock follows ``/clock``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["share_sim_time"]


def share_sim_time(nodes: Sequence[Any]) -> bool:
    """Drive the clocks of all ``nodes`` (sim time on) from the first one's ``/clock`` subscription.

    Returns
    -------
    bool
        True if the clocks now share one subscription; False if nothing was changed (fewer than two
        nodes, a node without sim time, or an rclpy without ``Node._time_source``).
    """
    sources = [getattr(node, "_time_source", None) for node in nodes]
    if len(nodes) < 2 or any(ts is None or not ts.ros_time_is_active for ts in sources):
        return False
    shared: Any = sources[0]
    ts: Any
    for node, ts in zip(nodes[1:], sources[1:]):
        ts.detach_node()  # destroys that node's /clock subscription; its clock stays on sim time
        shared.attach_clock(node.get_clock())
    return True
