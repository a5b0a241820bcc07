"""The ``recorder`` node: every topic of a run into a rosbag2 MCAP bag (``bags/<name>/``).

Subscribes raw (the CDR bytes as received; nothing is deserialized) to each
topic of :data:`msg_utils.topics.TOPIC_TYPES` with the QoS its publishers
offer in the run's mode, and writes each message stamped with the node clock
(sim time in lockstep). The bag is closed cleanly (MCAP summary,
``metadata.yaml``) on normal exit and on SIGINT/SIGTERM
(:func:`lipschitz_ctl.nodes.entry.recorder_main`).
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rclpy.node import Node

from msg_utils.bags import BagWriter
from msg_utils.qos import RECORDER_DEPTH, topic_qos
from msg_utils.topics import TOPIC_TYPES, message_class

from .common import ParamSpec, declare_validated, one_of

RECORDER_PARAMS = (
    ParamSpec("bag_dir", "bags", "directory the bag is created in", read_only=True),
    ParamSpec("bag_name", "", "bag directory name ('' = run-<UTC time>)", read_only=True),
    ParamSpec("mode", "realtime", "QoS of the run (realtime or lockstep)", one_of("realtime", "lockstep"),
              read_only=True),
    ParamSpec("topics", list(TOPIC_TYPES), "topics to record", read_only=True),
)


def default_bag_name(prefix: str = "run") -> str:
    return f"{prefix}-{_dt.datetime.now(_dt.timezone.utc).strftime('%Y%m%dT%H%M%S_%fZ')}"


class RecorderNode(Node):
    """Records raw messages of the configured topics into a new bag."""

    def __init__(self, *, node_name: str = "recorder", topics: Sequence[str] | None = None, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.p = declare_validated(self, RECORDER_PARAMS)
        wanted = list(topics) if topics is not None else list(self.p["topics"])
        unknown = [t for t in wanted if t not in TOPIC_TYPES]
        if unknown:
            from ..errors import ConfigError

            raise ConfigError(f"recorder: unknown topics {unknown}; known {list(TOPIC_TYPES)}")
        mode = self.p["mode"]
        name = self.p["bag_name"] or default_bag_name()
        self.path = Path(self.p["bag_dir"]) / name
        qos = {t: topic_qos(t, mode, depth=RECORDER_DEPTH) for t in wanted}
        self.writer = BagWriter(self.path, {t: (TOPIC_TYPES[t], qos[t]) for t in wanted}).open()
        self.subs = [
            self.create_subscription(message_class(TOPIC_TYPES[t]), t, self._writer_for(t), qos[t], raw=True)
            for t in wanted
        ]
        self.get_logger().info(f"recording {len(wanted)} topics to {self.path}")

    def _writer_for(self, topic: str) -> Any:
        clock = self.get_clock()
        write = self.writer.write

        def cb(data: bytes) -> None:
            if self.writer.is_open:
                write(topic, clock.now().nanoseconds, data)

        return cb

    @property
    def counts(self) -> dict[str, int]:
        return dict(self.writer.counts)

    def close(self) -> Path:
        """Close the bag (idempotent) and return its path."""
        if self.writer.is_open:
            self.writer.close()
            self.get_logger().info(f"bag closed: {self.path} ({sum(self.writer.counts.values())} messages)")
        return self.path
