"""rosbag2 MCAP bags: writing (rosbags), reading (rosbags AnyReader, or indexed), truncated-bag recovery (mcap).

A bag is a directory with ``metadata.yaml`` (rosbag2 version 9) and one
``.mcap`` file (profile ``ros2``, Jazzy RIHS01 type hashes, offered QoS
profiles per topic). Messages are written as the CDR bytes rclpy received
(``raw=True`` subscriptions) so the recorder never deserializes.

A bag whose writer died (SIGKILL, power loss) has an ``.mcap`` without its
summary and end magic and often no ``metadata.yaml``; rosbags refuses it.
:func:`iter_raw` then raises :class:`BagError` saying so, and
:func:`recover_raw` reads every complete chunk with mcap's
``NonSeekingReader``.

:func:`read_topics` reads the messages of a few topics of an intact bag without a
Python object per message: mcap's reader parses the summary (chunk indexes,
channels), numpy reads the message indexes and the message record headers, and
the payloads stay in the file's bytes (a
:class:`~msg_utils.batch_decode.MessageBlock` per topic). It returns exactly what
:func:`read_raw` returns (same messages, order, bytes and counts); a bag it does
not fully understand (no metadata or summary, compressed chunks, a checksum,
record or count mismatch, ...) is read by :func:`read_raw` instead, so the
errors for a damaged bag are the same too.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lipschitz_ctl.errors import BagError

from .batch_decode import MessageBlock

#: An MCAP Message record's opcode, record length and fixed fields (channel id, sequence, log time,
#: publish time), packed as rosbags' ``McapWriter.write`` writes them field by field.
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
#: Bytes of a Message record's fixed fields after the length (2 + 4 + 8 + 8).
_MESSAGE_FIXED = 22
#: rosbags closes a chunk itself once it is bigger than this (``McapWriter.write``).
_ROSBAGS_CHUNK_LIMIT = 2**20


def typestore() -> object:
    """The rosbags Jazzy typestore (message definitions and RIHS01 hashes)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


@dataclass
class BagWriter:
    """Context manager writing a rosbag2 MCAP bag at ``path`` (a new directory).

    Parameters
    ----------
    path
        Bag directory; must not exist yet.
    topics
        ``topic -> (msgtype, rclpy QoSProfile)`` of every topic to record.
    chunk_bytes
        Close an MCAP chunk once it holds this many bytes (rosbags' own
        threshold is 1 MiB).
    chunk_age_s
        Also close the open chunk once its first message is this old (wall
        time of ``clock``), checked on every :meth:`write` and by
        :meth:`flush_due` (call it from a timer so an idle bag's last chunk
        does not stay open). None: size only.
    clock
        Monotonic time [s] for ``chunk_age_s`` (injectable for tests).

    Notes
    -----
    rosbags' MCAP writer keeps the open chunk in memory (a ``BytesIO``) and
    writes a closed chunk, its message indexes and its chunk-index entry
    through a buffered file object; a process killed without a clean close
    loses the open chunk and whatever sits in that buffer. Every chunk close
    here is therefore followed by a flush of the Python file object, which
    hands the bytes to the kernel (``write(2)``): they survive the death of
    the process (SIGKILL, a crash) because the page cache belongs to the
    kernel. ``fsync`` is not done — it only matters if the kernel or the power
    dies too, and would cost a disk round trip per chunk. So a killed
    recorder loses at most the messages of the last ``chunk_age_s`` (plus the
    time to the next check), whatever their size.

    Memory stays flat in long runs: rosbags keeps every chunk's index entry
    (a ``BytesIO`` of ~160 bytes, ~740 bytes of RSS with its buffer) until the
    MCAP summary is written at close — 0.44 MB per minute at one chunk per
    0.1 s (measured in a soak). The entries are spilled to a file beside the
    ``.mcap`` as chunks close and read back at :meth:`close`.
    """

    path: Path
    topics: Mapping[str, tuple[str, object]]
    counts: dict[str, int] = field(default_factory=dict)
    chunk_bytes: int = 256 * 1024
    chunk_age_s: float | None = None
    clock: Callable[[], float] = time.monotonic
    #: Chunks closed (and flushed to the OS) so far.
    chunks_closed: int = 0
    #: Pack Message records here when rosbags' MCAP storage is used (False: always through rosbags).
    pack_messages: bool = True

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        if self.path.exists():
            raise BagError(f"bag directory {self.path} exists already; rosbag2 bags are never overwritten")
        if not self.chunk_bytes > 0:
            raise BagError(f"chunk_bytes must be > 0, got {self.chunk_bytes}")
        if self.chunk_age_s is not None and not (0.0 < self.chunk_age_s < float("inf")):
            raise BagError(f"chunk_age_s must be a finite number > 0 (or None), got {self.chunk_age_s}")
        self._writer: object | None = None
        self._conns: dict[str, object] = {}
        #: ``clock()`` when the first message of the open chunk was written (None: chunk empty).
        self._chunk_opened: float | None = None
        self._spill: Any = None  # chunk-index entries of closed chunks (see the class notes)
        self._spilled = 0
        #: topic -> MCAP channel id, when the one-struct write path applies (see :meth:`write`)
        self._fast: dict[str, int] = {}

    def open(self) -> BagWriter:
        """Create the bag directory and register every topic."""
        from rosbags.rosbag2 import StoragePlugin, Writer

        from .qos import to_bag_qos

        self.path.parent.mkdir(parents=True, exist_ok=True)
        writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        store = typestore()
        for topic, (msgtype, qos) in self.topics.items():
            self._conns[topic] = writer.add_connection(
                topic, msgtype, typestore=store, offered_qos_profiles=[to_bag_qos(qos)]  # type: ignore[arg-type,list-item]
            )
            self.counts[topic] = 0
        self._writer = writer
        if self.pack_messages and self.fast_path_applies(writer):
            self._fast = {topic: int(conn.id) for topic, conn in self._conns.items()}  # type: ignore[attr-defined]
        return self

    @staticmethod
    def fast_path_applies(writer: Any) -> bool:
        """Whether :meth:`write` may pack messages itself: rosbags' MCAP storage without per-message
        compression (what :meth:`open` creates), whose open chunk, statistics and counts it then updates
        exactly as ``Writer.write`` → ``McapWriter.write`` would (the bytes are identical: tested)."""
        from rosbags.rosbag2.enums import CompressionMode
        from rosbags.rosbag2.writer import Writer

        storage = getattr(writer, "storage", None)
        return (
            type(writer).write is Writer.write
            and type(storage).__name__ == "McapWriter"
            and getattr(writer, "compression_mode", None) == CompressionMode.NONE
            and all(hasattr(writer, a) for a in ("counts", "min_timestamp", "max_timestamp"))
            and all(hasattr(storage, a) for a in ("chunk", "channel_stats", "message_start_time", "message_end_time"))
        )

    @property
    def is_open(self) -> bool:
        return self._writer is not None

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Append one serialized (CDR) message of ``topic`` received at ``timestamp_ns``.

        With rosbags' MCAP storage (always, unless rosbags changes) the Message record is packed here
        with one ``struct`` call instead of rosbags' five field writes through a temporary ``BytesIO``
        (measured 1.4–2.3 vs 3.4–6.6 µs per message, the recorder's largest share of a lockstep cycle); the
        file's bytes are the same (test_bag_write_fast_path.py).
        """
        if self._writer is None:
            raise BagError(f"bag {self.path} is not open")
        cid = self._fast.get(topic)
        if cid is None:
            self._write_via_rosbags(topic, timestamp_ns, data)
        else:
            ts = int(timestamp_ns)
            writer: Any = self._writer
            storage = writer.storage
            if ts < storage.message_start_time:
                storage.message_start_time = ts
            if ts > storage.message_end_time:
                storage.message_end_time = ts
            storage.channel_stats[cid] += 1
            chunk = storage.chunk
            if ts < chunk.message_start_time:
                chunk.message_start_time = ts
            if ts > chunk.message_end_time:
                chunk.message_end_time = ts
            bio = chunk.bio
            chunk.msgs[cid].append((ts, bio.tell()))
            bio.write(_MESSAGE_HEAD.pack(0x05, _MESSAGE_FIXED + len(data), cid, 0, ts, ts))
            bio.write(data)
            writer.counts[cid] += 1
            if ts < writer.min_timestamp:
                writer.min_timestamp = ts
            if ts > writer.max_timestamp:
                writer.max_timestamp = ts
            self.counts[topic] += 1
            if bio.tell() > _ROSBAGS_CHUNK_LIMIT:
                storage.close_chunk()
        self._manage_chunk()

    def _write_via_rosbags(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        conn = self._conns.get(topic)
        if conn is None:
            raise BagError(f"topic {topic!r} was not registered in bag {self.path}; known {sorted(self._conns)}")
        self._writer.write(conn, int(timestamp_ns), data)  # type: ignore[union-attr]
        self.counts[topic] += 1

    def _manage_chunk(self) -> None:
        """After a message: hand a chunk rosbags closed to the OS; close one that is too big or too old."""
        storage = self._writer.storage  # type: ignore[union-attr]
        chunk = getattr(storage, "chunk", None)
        if chunk is None:  # not the MCAP storage: nothing to manage
            return
        if not chunk.msgs:  # rosbags closed the chunk itself (> 1 MiB) after this message: hand it to the OS
            storage.bio.flush()
            self._spill_index(storage)
            self._chunk_opened = None
            self.chunks_closed += 1
            return
        now = self.clock()
        if self._chunk_opened is None:
            self._chunk_opened = now
        if chunk.bio.tell() > self.chunk_bytes or self._too_old(now):
            self._close_chunk(storage)

    def _too_old(self, now: float) -> bool:
        return (
            self.chunk_age_s is not None and self._chunk_opened is not None
            and now - self._chunk_opened >= self.chunk_age_s
        )

    def _close_chunk(self, storage: object) -> None:
        """Close the open chunk and hand it to the OS (see the class notes)."""
        storage.close_chunk()  # type: ignore[attr-defined]
        storage.bio.flush()  # type: ignore[attr-defined]
        self._spill_index(storage)
        self._chunk_opened = None
        self.chunks_closed += 1

    def _spill_index(self, storage: Any) -> None:
        """Move the closed chunks' index entries from rosbags' list to the spill file."""
        entries = storage.chunks
        if not entries:
            return
        if self._spill is None:
            self._spill = (self.path / ".chunk-index.spill").open("w+b")
        for rec in entries:
            data = rec.getvalue()
            self._spill.write(len(data).to_bytes(4, "little"))
            self._spill.write(data)
        self._spilled += len(entries)
        entries.clear()

    def _restore_index(self, storage: Any) -> None:
        """Put the spilled entries back in front of rosbags' list (in order) and remove the spill file."""
        import io

        if self._spill is None:
            return
        self._spill.seek(0)
        restored = []
        for _ in range(self._spilled):
            n = int.from_bytes(self._spill.read(4), "little")
            rec = io.BytesIO()
            rec.write(self._spill.read(n))
            restored.append(rec)
        storage.chunks[:0] = restored
        self._spill.close()
        (self.path / ".chunk-index.spill").unlink()
        self._spill = None

    def flush_due(self) -> bool:
        """Close and flush the open chunk if it is older than ``chunk_age_s``; True if it did."""
        if self._writer is None:
            return False
        storage = self._writer.storage  # type: ignore[attr-defined]
        chunk = getattr(storage, "chunk", None)
        if chunk is None or not chunk.msgs or not self._too_old(self.clock()):
            return False
        self._close_chunk(storage)
        return True

    def close(self) -> None:
        """Write the MCAP summary and ``metadata.yaml`` (idempotent)."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            storage = getattr(writer, "storage", None)
            if storage is not None and hasattr(storage, "chunks"):
                self._restore_index(storage)
            writer.close()  # type: ignore[attr-defined]

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


@dataclass(frozen=True)
class RawMessage:
    """One recorded message: topic, type, receive time [ns], CDR bytes."""

    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes


def mcap_file(path: Path | str) -> Path:
    """The ``.mcap`` file of a bag directory (or ``path`` itself if it is one)."""
    p = Path(path)
    if p.is_file() and p.suffix == ".mcap":
        return p
    if not p.exists():
        raise BagError(f"bag not found: {p}")
    files = sorted(p.glob("*.mcap"))
    if len(files) != 1:
        raise BagError(f"bag {p} must hold exactly one .mcap file, found {[f.name for f in files]}")
    return files[0]


def iter_raw(
    path: Path | str, topics: Sequence[str] | None = None, *, counts: dict[str, int] | None = None
) -> Iterator[RawMessage]:
    """Every message of an intact bag in time order, read with rosbags' ``AnyReader``.

    ``counts``, if given, receives the number of messages of every topic in the
    bag (from its metadata, all topics, not only ``topics``) once it is opened,
    so a topic that is only counted need not be read.

    Raises
    ------
    BagError
        If the bag is missing, truncated or corrupted (the message says how to
        recover what is in its complete chunks: :func:`recover_raw`).
    """
    from rosbags.highlevel import AnyReader

    p = Path(path)
    if not p.exists():
        raise BagError(f"bag not found: {p}")
    bagdir = p.parent if p.is_file() else p
    try:
        reader = AnyReader([bagdir], default_typestore=typestore())  # type: ignore[arg-type]
        reader.open()
    except Exception as exc:
        raise BagError(
            f"bag {bagdir} cannot be read ({type(exc).__name__}: {exc}); it is truncated or corrupted — "
            "`lipschitz-ctl replay --recover` reads every complete chunk"
        ) from exc
    try:
        if counts is not None:
            for c in reader.connections:
                counts[c.topic] = counts.get(c.topic, 0) + int(c.msgcount)
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        try:
            for conn, t_ns, data in reader.messages(connections=conns):
                yield RawMessage(conn.topic, conn.msgtype, int(t_ns), bytes(data))
        except Exception as exc:
            raise BagError(f"bag {bagdir} is corrupted ({type(exc).__name__}: {exc})") from exc
    finally:
        reader.close()


@dataclass
class Recovery:
    """What :func:`recover_raw` salvaged."""

    messages: list[RawMessage]
    complete: bool
    error: str = ""
    #: Messages per topic of the whole bag from its metadata (intact bags read by :func:`read_raw`; else empty).
    bag_counts: dict[str, int] = field(default_factory=dict)


def recover_raw(path: Path | str, topics: Sequence[str] | None = None) -> Recovery:
    """Read every message in the complete chunks of a (possibly truncated) ``.mcap`` file.

    Uses mcap's ``NonSeekingReader`` (reads records front to back, needs no
    summary or footer). ``complete`` is False when the file ended early or a
    record was corrupt; ``error`` then says what was found.

    Raises
    ------
    BagError
        If not even the MCAP header is readable.
    """
    from mcap.reader import NonSeekingReader

    f = mcap_file(path)
    out: list[RawMessage] = []
    error = ""
    with f.open("rb") as stream:
        try:
            reader = NonSeekingReader(stream, validate_crcs=True)
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if topics is not None and channel.topic not in topics:
                    continue
                name = schema.name if schema is not None else ""
                out.append(RawMessage(channel.topic, name, int(message.log_time), bytes(message.data)))
        except Exception as exc:  # mcap raises several types for a cut file
            from mcap.exceptions import EndOfFile

            if isinstance(exc, (EndOfFile, struct.error)):  # a record cut short by the end of the file
                error = f"{f.name} ends inside a record after {len(out)} complete messages (truncated)"
            else:
                error = f"{f.name} is corrupt after {len(out)} complete messages ({type(exc).__name__}: {exc})"
            if not out and "magic" in str(exc).lower() and stream.tell() <= 8:
                raise BagError(f"{f} is not an MCAP file ({error})") from exc
    out.sort(key=lambda m: m.timestamp_ns)
    return Recovery(out, complete=not error, error=error)


def read_raw(path: Path | str, topics: Sequence[str] | None = None, *, recover: bool = False) -> Recovery:
    """All messages of a bag: via rosbags when intact, via :func:`recover_raw` when ``recover`` is set.

    Raises
    ------
    BagError
        If the bag is unreadable and ``recover`` is False.
    """
    try:
        counts: dict[str, int] = {}
        return Recovery(list(iter_raw(path, topics, counts=counts)), complete=True, bag_counts=counts)
    except BagError:
        if not recover:
            raise
    return recover_raw(path, topics)


def topic_counts(messages: Sequence[RawMessage]) -> dict[str, int]:
    """Number of messages per topic."""
    counts: dict[str, int] = {}
    for m in messages:
        counts[m.topic] = counts.get(m.topic, 0) + 1
    return counts


# ------------------------------------------------------------------ indexed reading (no object per message)
@dataclass(frozen=True)
class TopicMessages:
    """The messages of one topic in the order :func:`iter_raw` yields them, as arrays."""

    topic: str
    msgtype: str
    #: Receive (log) time of every message [ns].
    log_time_ns: NDArray[np.int64]
    #: The CDR bytes of every message.
    block: MessageBlock
    #: Where each message sits in the bag's reading order (comparable across the topics of one read).
    order: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.block)

    def raw_messages(self) -> list[RawMessage]:
        """The messages as :class:`RawMessage` objects (one per message)."""
        return [RawMessage(self.topic, self.msgtype, t, d)
                for t, d in zip(self.log_time_ns.tolist(), self.block.tolist())]


@dataclass
class BagTopics:
    """What :func:`read_topics` read: the messages per topic, and whether the bag was complete."""

    topics: dict[str, TopicMessages]
    complete: bool
    error: str = ""
    #: Messages per topic of the whole bag from its metadata (intact bags; else empty), as in :class:`Recovery`.
    bag_counts: dict[str, int] = field(default_factory=dict)
    #: True when read by the indexed reader, False when via :func:`read_raw`.
    indexed: bool = False

    def get(self, topic: str) -> TopicMessages | None:
        """The messages of ``topic`` (None if none were read)."""
        return self.topics.get(topic)

    def counts(self) -> dict[str, int]:
        """Messages read per topic, in the order the topics first appear (as :func:`topic_counts`)."""
        first = sorted((int(m.log_time_ns[0]), int(m.order[0]), t) for t, m in self.topics.items() if len(m))
        return {t: len(self.topics[t]) for _, _, t in first}


def topics_of(messages: Sequence[RawMessage], topics: Sequence[str] | None = None) -> dict[str, TopicMessages]:
    """Group ``messages`` (in their order) into :class:`TopicMessages` per topic."""
    by: dict[str, list[int]] = {}
    for i, m in enumerate(messages):
        if topics is None or m.topic in topics:
            by.setdefault(m.topic, []).append(i)
    out = {}
    for topic, idx in by.items():
        out[topic] = TopicMessages(
            topic, messages[idx[0]].msgtype,
            np.array([messages[i].timestamp_ns for i in idx], dtype=np.int64),
            MessageBlock.of([messages[i].data for i in idx]), np.array(idx, dtype=np.int64),
        )
    return out


def read_topics(path: Path | str, topics: Sequence[str] | None = None, *, recover: bool = False) -> BagTopics:
    """The messages of ``topics`` (None: all) of a bag, per topic, as arrays.

    Same messages, order, bytes, counts and errors as :func:`read_raw` (see the
    module docstring): the indexed reader is used when the bag is intact and
    fully indexed, :func:`read_raw` otherwise.

    Raises
    ------
    BagError
        If the bag is unreadable and ``recover`` is False (the message of :func:`read_raw`).
    """
    try:
        return _read_indexed(Path(path), topics)
    except _NotIndexed:
        pass
    rec = read_raw(path, topics, recover=recover)
    return BagTopics(topics_of(rec.messages), rec.complete, rec.error, rec.bag_counts)


class _NotIndexed(Exception):
    """The indexed reader does not vouch for this bag: read it with :func:`read_raw`."""


_MAGIC = b"\x89MCAP0\r\n"
_OP_CHUNK, _OP_MESSAGE_INDEX, _OP_MESSAGE = 0x06, 0x07, 0x05
#: Message record: opcode u8, length u64, channel u16, sequence u32, log time u64, publish time u64, then data.
_MSG_HEAD = 1 + 8 + 2 + 4 + 8 + 8


def _u64(words: NDArray[np.uint8], at: NDArray[np.int64], skip: int) -> NDArray[np.uint64]:
    """The little-endian uint64 at byte ``at + skip`` of the buffer whose 8-byte windows are ``words``."""
    return words[at + skip].view("<u8")[:, 0]


def _metadata(bagdir: Path) -> tuple[Path, dict[str, int], dict[str, str]]:
    """The one .mcap file, messages per topic and type per topic that ``metadata.yaml`` lists."""
    import yaml

    meta_file = bagdir / "metadata.yaml"
    if not meta_file.is_file():
        raise _NotIndexed("no metadata.yaml")
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    try:
        info = yaml.load(meta_file.read_text(), Loader=loader)["rosbag2_bagfile_information"]
        files = list(info["relative_file_paths"])
        counts: dict[str, int] = {}
        types: dict[str, str] = {}
        for entry in info["topics_with_message_count"]:
            name = entry["topic_metadata"]["name"]
            counts[name] = counts.get(name, 0) + int(entry["message_count"])
            types[name] = str(entry["topic_metadata"]["type"])
        plain = info.get("storage_identifier") == "mcap" and not info.get("compression_format")
    except Exception as exc:  # anything unexpected: rosbags decides
        raise _NotIndexed(f"metadata.yaml: {exc}") from exc
    if len(files) != 1 or not plain or not (bagdir / files[0]).is_file():
        raise _NotIndexed("not one uncompressed .mcap file")
    return bagdir / files[0], counts, types


def _read_indexed(path: Path, topics: Sequence[str] | None) -> BagTopics:
    """:func:`read_topics` for an intact, indexed, uncompressed bag (else :class:`_NotIndexed`).

    Checks what rosbags checks when it reads the same messages (every chunk's size
    and CRC, the record framing) plus what only an index can get wrong (the message
    index entries point at message records of their channel with their log time, and
    the counts per topic equal the metadata's).
    """
    import io
    import zlib

    if not path.exists():
        raise _NotIndexed("missing")
    try:
        from mcap.reader import SeekingReader
    except ImportError as exc:  # rosbags alone still reads the bag (or says what is missing)
        raise _NotIndexed("mcap is not installed") from exc
    bagdir = path.parent if path.is_file() else path
    mcap_path, bag_counts, types = _metadata(bagdir)
    data = mcap_path.read_bytes()
    if len(data) < 2 * len(_MAGIC) or data[: len(_MAGIC)] != _MAGIC or data[-len(_MAGIC):] != _MAGIC:
        raise _NotIndexed("no MCAP magic at both ends")
    try:
        summary = SeekingReader(io.BytesIO(data)).get_summary()
    except Exception as exc:
        raise _NotIndexed(f"summary: {exc}") from exc
    if summary is None or not summary.chunk_indexes:
        raise _NotIndexed("no chunk index")
    channels = {cid: ch for cid, ch in summary.channels.items() if topics is None or ch.topic in topics}
    if any(ch.message_encoding != "cdr" for ch in channels.values()):
        raise _NotIndexed("not CDR")
    from numpy.lib.stride_tricks import sliding_window_view

    buf = np.frombuffer(data, dtype=np.uint8)
    words = sliding_window_view(buf, 8)  # row i: bytes i .. i + 7 (a view; rows taken are copied contiguous)
    parts: dict[str, list[tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]]] = {}
    for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        start = ci.chunk_start_offset
        if ci.compression or start + 9 + 40 > len(data) or data[start] != _OP_CHUNK:
            raise _NotIndexed("compressed chunk or no chunk record at its index")
        head = np.frombuffer(data, dtype="<u8", count=4, offset=start + 1)  # record length, start, end, size
        crc = int.from_bytes(data[start + 33 : start + 37], "little")
        clen = int.from_bytes(data[start + 37 : start + 41], "little")
        rec0 = start + 41 + clen + 8
        size = int(head[3])
        if clen or size != ci.uncompressed_size or int.from_bytes(data[rec0 - 8 : rec0], "little") != size \
                or rec0 + size > start + 9 + int(head[0]) or rec0 + size > len(data):
            raise _NotIndexed("chunk record framing")
        if crc and zlib.crc32(data[rec0 : rec0 + size]) != crc:
            raise _NotIndexed("chunk checksum mismatch")
        for cid, ch in channels.items():
            at = ci.message_index_offsets.get(cid)
            if at is None:
                continue
            if at + 15 > len(data) or data[at] != _OP_MESSAGE_INDEX \
                    or int.from_bytes(data[at + 9 : at + 11], "little") != cid:
                raise _NotIndexed("message index record")
            nbytes = int.from_bytes(data[at + 11 : at + 15], "little")
            if nbytes % 16 or at + 15 + nbytes > len(data):
                raise _NotIndexed("message index length")
            entries = np.frombuffer(data, dtype="<u8", count=nbytes // 8, offset=at + 15).reshape(-1, 2)
            log_time = entries[:, 0].astype(np.int64)
            off = entries[:, 1].astype(np.int64)
            if off.size and (int(entries[:, 1].max()) + _MSG_HEAD > size):
                raise _NotIndexed("message index offset outside its chunk")
            keep = (log_time >= ci.message_start_time) & (log_time <= ci.message_end_time)  # what rosbags yields
            parts.setdefault(ch.topic, []).append((log_time[keep], rec0 + off[keep],
                                                   np.full(int(keep.sum()), rec0 + size, dtype=np.int64)))
    out: dict[str, TopicMessages] = {}
    for topic, pieces in parts.items():
        log_time = np.concatenate([p[0] for p in pieces])
        rec = np.concatenate([p[1] for p in pieces])
        chunk_end = np.concatenate([p[2] for p in pieces])
        order = np.lexsort((rec, log_time))  # rosbags: by log time, then by position in the file
        log_time, rec, chunk_end = log_time[order], rec[order], chunk_end[order]
        cids = np.array([cid for cid, ch in channels.items() if ch.topic == topic], dtype=np.int64)
        length = _u64(words, rec, 1).astype(np.int64)
        chan = buf[rec + 9].astype(np.int64) | (buf[rec + 10].astype(np.int64) << 8)
        ends = rec + 9 + length
        known = chan == cids[0] if cids.size == 1 else np.isin(chan, cids)
        if not (np.all(buf[rec] == _OP_MESSAGE) and np.all(length >= _MSG_HEAD - 9) and np.all(ends <= chunk_end)
                and np.all(known) and np.array_equal(_u64(words, rec, 15).astype(np.int64), log_time)):
            raise _NotIndexed(f"message records of {topic} disagree with the index")
        out[topic] = TopicMessages(topic, types.get(topic, ""), log_time,
                                   MessageBlock(data, rec + _MSG_HEAD, length - (_MSG_HEAD - 9)), rec)
    names = set(topics) if topics is not None else {*bag_counts, *(ch.topic for ch in channels.values())}
    if any((len(out[t]) if t in out else 0) != bag_counts.get(t, 0) for t in names):
        raise _NotIndexed("message counts differ from metadata.yaml")
    return BagTopics(out, complete=True, bag_counts=bag_counts, indexed=True)
