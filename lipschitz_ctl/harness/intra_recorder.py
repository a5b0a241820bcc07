"""Intra-process recording: the nodes of one process hand what they publish to its recorder.

rclpy has no intra-process delivery; every message a node publishes to the in-process recorder
goes through DDS (delivery into the recorder's reader, an executor take, a Python callback: ~20 µs
per message, six per lockstep cycle — measured as 110–130 µs of a ~550-µs cycle). rclcpp's answer
is intra-process communication, which rosbag2's composable recorder uses; this is the same for
the in-process harness: :class:`IntraProcessTap` wraps each publisher of the attached nodes whose
topic the recorder records, so that after ``publish(msg)`` has sent ``msg`` over DDS as before,
the same CDR bytes (or the message object, serialized by the recorder) are queued for the bag
(:meth:`lipschitz_ctl.nodes.recorder.RecorderNode.record`) and written when the plant has handled the
tick's command (``PlantNode.idle_hooks``: the loop is idle until the next tick) or by the
recorder's flush timer. Publishers created later (the plant
creates its publishers again when it is configured again) are wrapped too; a node's publishers are
unwrapped by :meth:`IntraProcessTap.detach`. A wrapped publisher counts the recorder among its
subscribers (``get_subscription_count() + 1``): the nodes' lazy publishers (which skip a volatile
topic nobody is matched on) keep publishing what the bag records. What other processes publish is not recorded: the
recorder warns about such publishers (``RecorderNode.check_external_publishers``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..errors import ConfigError

__all__ = ["IntraProcessTap"]


class IntraProcessTap:
    """Connects the publishers of in-process nodes to an intra-process :class:`RecorderNode`.

    Parameters
    ----------
    recorder
        A ``RecorderNode(intra_process=True)``; its ``local_publishers`` is set to count the
        wrapped publishers of each topic.
    """

    def __init__(self, recorder: Any) -> None:
        if not getattr(recorder, "intra_process", False):
            raise ConfigError("IntraProcessTap needs a RecorderNode(intra_process=True) (it subscribes to nothing)")
        self.recorder = recorder
        self._topics = frozenset(recorder.topics)
        self._nodes: list[Any] = []
        self._wrapped: list[Any] = []
        self._before: dict[int, dict[str, Any]] = {}  # id(publisher) -> its own attributes before the wrap
        recorder.local_publishers = self.local_publishers

    def attach(self, node: Any) -> None:
        """Record what ``node`` publishes on the recorder's topics, now and from publishers it creates later."""
        for pub in list(node.publishers):
            self._wrap(pub)
        create = node.create_publisher

        def create_publisher(*args: Any, **kwargs: Any) -> Any:
            pub = create(*args, **kwargs)
            self._wrap(pub)
            return pub

        node.create_publisher = create_publisher
        self._nodes.append(node)

    def detach(self) -> None:
        """Unwrap every publisher and ``create_publisher`` (idempotent): what they were before (another
        wrapper, e.g. :class:`~lipschitz_ctl.harness.intra_delivery.IntraProcessDelivery`'s, or rclpy's)."""
        for pub in self._wrapped:
            for name, before in self._before.pop(id(pub), {}).items():
                if before is None:
                    pub.__dict__.pop(name, None)
                else:
                    pub.__dict__[name] = before
        for node in self._nodes:
            node.__dict__.pop("create_publisher", None)
        self._wrapped.clear()
        self._nodes.clear()

    def local_publishers(self, topic: str) -> int:
        """Publishers of ``topic`` alive in the attached nodes."""
        return sum(1 for node in self._nodes for pub in node.publishers if pub.topic_name == topic)

    def _wrap(self, pub: Any) -> None:
        topic = pub.topic_name
        if topic not in self._topics or id(pub) in self._before:
            return
        self._before[id(pub)] = {name: pub.__dict__.get(name) for name in ("publish", "get_subscription_count")}
        send: Callable[[Any], None] = pub.publish
        record = self.recorder.record

        def publish(msg: Any) -> None:
            send(msg)
            record(topic, msg)

        count: Callable[[], int] = pub.get_subscription_count

        def get_subscription_count() -> int:  # the recorder is a subscriber (lazy publishers keep publishing)
            return count() + 1

        pub.publish = publish
        pub.get_subscription_count = get_subscription_count
        self._wrapped.append(pub)
