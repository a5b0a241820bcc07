"""The ``recorder`` node: every topic of a run into a rosbag2 MCAP bag (``bags/<name>/``).

Subscribes raw (the CDR bytes as received; nothing is deserialized) to each
topic of :data:`msg_utils.topics.TOPIC_TYPES` with the QoS its publishers
offer in the run's mode, and writes each message stamped with the node clock
(sim time in lockstep). The bag is closed cleanly (MCAP summary,
``metadata.yaml``) on normal exit and on SIGINT/SIGTERM
(:func:`lipschitz_ctl.nodes.entry.recorder_main`). The counts of written messages are published
(when they changed, at most every :data:`COUNTS_PERIOD_S`) on :data:`COUNTS_TOPIC`, so a run whose
recorder is its own process knows when the bag is complete.

Intra-process recording (``intra_process=True``, what the in-process harness uses): the recorder
subscribes to nothing; the nodes of its process hand it what they publish, the same CDR bytes
(:class:`lipschitz_ctl.harness.intra_recorder.IntraProcessTap`, the analogue of rclcpp's
intra-process delivery to rosbag2's composable recorder). A message then costs the publisher a
queue append; the queue is written when the loop is idle (the harness hooks :meth:`RecorderNode.flush_pending`
to the plant's handled command) and by the flush timer (every ``chunk_flush_s`` / 2) — instead of a DDS
delivery, an executor take and a Python callback per message (~20 µs each, six per tick,
measured). A killed process (the nodes die with it) loses what is queued too: at most
``2 chunk_flush_s`` of the run. Log times are the node clock at publication — in lockstep (``sim_time=True``) the stamp
of the latest ``/clock`` published (0 before the first), as the subscribing recorder's sim-time clock
gives. Publishers in *other* processes on a recorded topic are not recorded: the recorder compares
the graph's publisher count with its process's own every :data:`EXTERNAL_CHECK_S`, logs a warning
and counts them (:attr:`RecorderNode.unrecorded_publishers`); ``--recorder dds`` or ``process``
records them. A write that fails (disk full) is counted and logged once; it never reaches the
publishing node.

A recorder that is killed (SIGKILL, OOM killer, crash) cannot close the bag;
what it had handed to the OS survives and ``lipschitz-ctl replay --recover``
reads it. The open MCAP chunk is closed and flushed once it is
``chunk_flush_s`` old (wall time; checked on every message and by a timer at
half that period, so an idle topic's chunk does not stay open) or
``chunk_bytes`` big, so a kill loses at most the last ``1.5 chunk_flush_s``
of messages (see :class:`msg_utils.bags.BagWriter`).
"""

from __future__ import annotations

import datetime as _dt
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import serialize_message

from msg_utils.bags import BagWriter
from msg_utils.conversions import read_stamp_cdr
from msg_utils.qos import RECORDER_DEPTH, topic_qos
from msg_utils.topics import CLOCK, TOPIC_TYPES, message_class

from .common import ParamSpec, declare_validated, in_range, nanoseconds_reader, one_of
from .readiness import MatchReporter

#: Where the recorder reports how many messages of each topic it has written (not recorded itself):
#: a run that starts the recorder as its own process waits on it before stopping it.
COUNTS_TOPIC = "/lipschitz_ctl/recorder_counts"
#: Shortest interval between two count reports [s] (a report costs ~0.5 ms; 10 µs per 2-ms tick at 20 Hz).
COUNTS_PERIOD_S = 0.25

#: Intra-process recording: how often publishers of recorded topics in other processes are looked for [s].
EXTERNAL_CHECK_S = 1.0

#: Longest chunk_flush_s accepted [s] (a longer one would make a killed recorder lose minutes).
MAX_CHUNK_FLUSH_S = 60.0


def flush_age(v: Any) -> str | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < v <= MAX_CHUNK_FLUSH_S:
        return f"must be a number in (0, {MAX_CHUNK_FLUSH_S:g}] s, got {v!r}"
    return None


RECORDER_PARAMS = (
    ParamSpec("bag_dir", "bags", "directory the bag is created in", read_only=True),
    ParamSpec("bag_name", "", "bag directory name ('' = run-<UTC time>)", read_only=True),
    ParamSpec("mode", "realtime", "QoS of the run (realtime or lockstep)", one_of("realtime", "lockstep"),
              read_only=True),
    ParamSpec("topics", list(TOPIC_TYPES), "topics to record", read_only=True),
    ParamSpec("chunk_flush_s", 0.1, "close and flush the open MCAP chunk once it is this old [s, wall time]",
              flush_age, read_only=True),
    ParamSpec("chunk_bytes", 256 * 1024, "close and flush the open MCAP chunk once it holds this many bytes",
              in_range(1024, 1 << 30, integer=True), read_only=True),
)


def default_bag_name(prefix: str = "run") -> str:
    return f"{prefix}-{_dt.datetime.now(_dt.timezone.utc).strftime('%Y%m%dT%H%M%S_%fZ')}"


class RecorderNode(Node):
    """Records raw messages of the configured topics into a new bag."""

    def __init__(self, *, node_name: str = "recorder", topics: Sequence[str] | None = None,
                 topic_types: Mapping[str, str] | None = None, intra_process: bool = False,
                 sim_time: bool = False, **kwargs: Any) -> None:
        """``topic_types`` (topic -> message type) replaces the suite's table (e.g. a decentralized run's
        per-subsystem topics); ``topics`` selects among it (default: the ``topics`` parameter, or every
        topic of ``topic_types`` when given). ``intra_process``: no subscriptions, :meth:`record` is fed
        by the process's publishers (module docstring); ``sim_time``: its log times are then the latest
        recorded ``/clock``."""
        super().__init__(node_name, **kwargs)
        self.p = declare_validated(self, RECORDER_PARAMS)
        types = dict(topic_types) if topic_types is not None else TOPIC_TYPES
        if topics is not None:
            wanted = list(topics)
        else:
            wanted = list(types) if topic_types is not None else list(self.p["topics"])
        unknown = [t for t in wanted if t not in types]
        if unknown:
            from ..errors import ConfigError

            raise ConfigError(f"recorder: unknown topics {unknown}; known {list(types)}")
        mode = self.p["mode"]
        name = self.p["bag_name"] or default_bag_name()
        self.path = Path(self.p["bag_dir"]) / name
        qos = {t: topic_qos(t, mode, depth=RECORDER_DEPTH) for t in wanted}
        age = float(self.p["chunk_flush_s"])
        self.writer = BagWriter(
            self.path, {t: (types[t], qos[t]) for t in wanted},
            chunk_bytes=int(self.p["chunk_bytes"]), chunk_age_s=age,
        ).open()
        self.topics = tuple(wanted)
        self.intra_process = bool(intra_process)
        self._now_ns = nanoseconds_reader(self.get_clock())
        self._sim_ns: int | None = 0 if (intra_process and sim_time) else None
        #: Intra-process: number of this process's publishers of a topic (set by the tap).
        self.local_publishers: Callable[[str], int] = lambda topic: 0
        #: Intra-process: publishers of a recorded topic outside this process, as last counted.
        self.unrecorded_publishers: dict[str, int] = {}
        self.write_errors = 0
        self._pending: list[tuple[str, int, bytes]] = []
        self._external_checked_at = -1e9
        self.subs = [] if intra_process else [
            self.create_subscription(message_class(types[t]), t, self._writer_for(t), qos[t], raw=True)
            for t in wanted
        ]
        self._written_at_check = 0
        self.matches = MatchReporter(self, running=self._recording)  # the plant's start-up waits for this
        from diagnostic_msgs.msg import DiagnosticStatus

        from msg_utils.qos import latched_profile

        self.pub_counts = self.create_publisher(DiagnosticStatus, COUNTS_TOPIC, latched_profile())
        self._counts_sent: dict[str, int] | None = None
        self._counts_sent_at = -1e9
        # Wall-clock timer (steady, also under sim time): the last chunk of an idle bag gets flushed too.
        self.flush_timer = self.create_timer(age / 2, self._flush_due, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"recording {len(wanted)} topics to {self.path}")

    def _writer_for(self, topic: str) -> Any:
        now_ns = self._now_ns
        write = self.writer.write

        def cb(data: bytes) -> None:
            if self.writer.is_open:
                write(topic, now_ns(), data)

        return cb

    def _recording(self) -> bool:
        """Messages were written since the previous handshake check (a run is being recorded)."""
        total = sum(self.writer.counts.values())
        busy = total != self._written_at_check
        self._written_at_check = total
        return busy

    def record(self, topic: str, msg: Any) -> None:
        """Intra-process: take what a node of this process just published on ``topic`` (CDR bytes, or a
        message object, serialized here), stamped now; never raises into the publisher (failures are
        counted). It is queued and written by :meth:`flush_pending` — when the plant has handled the
        tick's command, or from the flush timer: off the path from a sample to its command (writing
        inline cost ~14 µs per message in the real-time loop, measured)."""
        if not self.writer.is_open:
            return
        try:
            data: bytes = msg if type(msg) is bytes else (
                bytes(msg) if isinstance(msg, (bytearray, memoryview)) else serialize_message(msg))
            if self._sim_ns is not None and topic == CLOCK:
                self._sim_ns = read_stamp_cdr(data)
            self._pending.append((topic, self._sim_ns if self._sim_ns is not None else self._now_ns(), data))
        except Exception as exc:  # the publishing node must not see the recorder's failure
            self._failed(topic, exc)

    @property
    def queued(self) -> int:
        """Intra-process records not written yet."""
        return len(self._pending)

    def flush_pending(self) -> None:
        """Write the queued intra-process records to the bag, in the order they were published."""
        pending, self._pending = self._pending, []
        write = self.writer.write
        for topic, stamp, data in pending:
            try:
                write(topic, stamp, data)
            except Exception as exc:  # a full disk must not stop the loop: counted, logged once
                self._failed(topic, exc)

    def _failed(self, topic: str, exc: Exception) -> None:
        self.write_errors += 1
        if self.write_errors == 1:
            self.get_logger().error(f"recording {topic} failed ({type(exc).__name__}: {exc}); "
                                    "further failures are only counted (write_errors)")

    def check_external_publishers(self) -> dict[str, int]:
        """Intra-process: publishers of recorded topics that are not in this process (warned once per change)."""
        out: dict[str, int] = {}
        for topic in self.topics:
            extra = self.count_publishers(topic) - self.local_publishers(topic)
            if extra > 0:
                out[topic] = extra
        for topic, n in out.items():
            if self.unrecorded_publishers.get(topic) != n:
                self.get_logger().warning(
                    f"{n} publisher(s) of {topic} outside this process: their messages are not in the bag "
                    "(intra-process recording records this process's publishers; --recorder dds or process "
                    "records every publisher)")
        self.unrecorded_publishers = out
        return out

    def _flush_due(self) -> None:
        if self.writer.is_open:
            if self._pending:
                self.flush_pending()
            self.writer.flush_due()
            if not self.intra_process:  # its counts are read directly: no report (~0.5 ms each)
                self.report_counts()
            else:
                now = time.monotonic()
                if now - self._external_checked_at >= EXTERNAL_CHECK_S:
                    self._external_checked_at = now
                    self.check_external_publishers()

    def report_counts(self) -> None:
        """Publish the written-message counts on :data:`COUNTS_TOPIC` if they changed (at most every
        :data:`COUNTS_PERIOD_S`, steady clock)."""
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

        counts = self.writer.counts
        now = time.monotonic()
        if counts == self._counts_sent or now - self._counts_sent_at < COUNTS_PERIOD_S:
            return
        self._counts_sent = dict(counts)
        self._counts_sent_at = now
        msg = DiagnosticStatus(name=self.get_name(), hardware_id="recorder_counts", message=str(self.path))
        msg.values = [KeyValue(key=t, value=str(n)) for t, n in counts.items()]
        self.pub_counts.publish(msg)

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic (queued intra-process records are written first)."""
        if self._pending and self.writer.is_open:
            self.flush_pending()
        return dict(self.writer.counts)

    def close(self) -> Path:
        """Close the bag (idempotent) and return its path."""
        if self.writer.is_open:
            self.flush_pending()
            self.writer.close()
            self.get_logger().info(f"bag closed: {self.path} ({sum(self.writer.counts.values())} messages)")
        return self.path
