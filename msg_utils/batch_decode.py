"""Batch decoding of many ``sensor_msgs/JointState`` CDR messages into numpy arrays.

Why not one ``rclpy.serialization.deserialize_message`` per message: at
~15–20 µs each it alone would cap a 500 Hz replay near 100× real time before
any estimation is done. A recording of one run has the same joint names in
every message, hence the same CDR layout: the float arrays sit at the same
byte offsets. So the layout is parsed once (plain XCDR1, little endian,
alignment relative to the payload after the 4-byte encapsulation header),
**checked against rclpy's own deserialization of that message**, and every
message with the same length and the same header-independent name bytes is
then read with one ``np.frombuffer`` view. Messages that do not fit the
layout are decoded with rclpy one by one, so the result is always what
rclpy would give.

The messages come as a :class:`MessageBlock` (one buffer, offsets and sizes; what
:func:`msg_utils.bags.read_topics` returns, without a Python object per message) or as a
list of ``bytes``; either way the fixed-layout rows are compared and read as one
``(N, size)`` array.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .errors import MalformedMessageError

FloatArray = NDArray[np.float64]
ENCAPSULATION = 4
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class MessageBlock:
    """N serialized messages in one buffer: message ``i`` is ``buffer[offsets[i] : offsets[i] + sizes[i]]``."""

    buffer: bytes
    offsets: IntArray
    sizes: IntArray

    @classmethod
    def of(cls, raws: Sequence[bytes]) -> MessageBlock:
        """The messages ``raws`` concatenated into one block (in order)."""
        sizes = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
        offsets = np.zeros(len(raws), dtype=np.int64)
        if len(raws) > 1:
            np.cumsum(sizes[:-1], out=offsets[1:])
        return cls(b"".join(raws), offsets, sizes)

    def __len__(self) -> int:
        return int(self.sizes.size)

    def __getitem__(self, i: int) -> bytes:
        o = int(self.offsets[i])
        return bytes(self.buffer[o : o + int(self.sizes[i])])

    def tolist(self) -> list[bytes]:
        """Every message as ``bytes`` (one object per message: for small blocks and fallbacks)."""
        mv = memoryview(self.buffer)
        return [bytes(mv[o : o + n]) for o, n in zip(self.offsets.tolist(), self.sizes.tolist())]

    def rows(self, idx: NDArray[np.intp], width: int) -> NDArray[np.uint8]:
        """The first ``width`` bytes of the messages ``idx`` as one C-contiguous ``(len(idx), width)`` array.

        Raises
        ------
        MalformedMessageError
            If one of those messages is shorter than ``width`` bytes.
        """
        if idx.size and int(self.sizes[idx].min()) < width:
            raise MalformedMessageError(f"message shorter than the {width} bytes to read")
        if not idx.size:
            return np.zeros((0, width), dtype=np.uint8)
        from numpy.lib.stride_tricks import sliding_window_view

        # every window of ``width`` bytes of the buffer is a (strided) row of this view; taking the rows
        # that start at the offsets copies them, in C, into one contiguous array
        windows = sliding_window_view(np.frombuffer(self.buffer, dtype=np.uint8), width)
        return windows[self.offsets[idx]]


def as_block(raws: Sequence[bytes] | MessageBlock) -> MessageBlock:
    """``raws`` as a :class:`MessageBlock` (unchanged if it is one)."""
    return raws if isinstance(raws, MessageBlock) else MessageBlock.of(raws)


def _rows_with_prefix(block: MessageBlock, size: int, start: int, prefix: bytes) -> tuple[NDArray[np.intp],
                                                                                        NDArray[np.uint8]]:
    """Indexes and ``(k, size)`` rows of the messages of exactly ``size`` bytes whose bytes from ``start``
    on begin with ``prefix`` (the rows that share the first message's layout)."""
    idx = np.flatnonzero(block.sizes == size)
    rows = block.rows(idx, size)
    if prefix:
        same = (rows[:, start : start + len(prefix)] == np.frombuffer(prefix, dtype=np.uint8)).all(axis=1)
        if not same.all():
            idx, rows = idx[same], rows[same]
    return idx, rows


@dataclass(frozen=True)
class JointStateLayout:
    """Byte offsets of one JointState CDR message (absolute, including the encapsulation header)."""

    size: int
    names: tuple[str, ...]
    names_span: tuple[int, int]
    position: int
    velocity: int
    effort: int
    n_effort: int


def _align(off: int, n: int) -> int:
    rel = off - ENCAPSULATION
    return off + (-rel) % n


def parse_layout(data: bytes) -> JointStateLayout:
    """Parse the layout of one little-endian CDR JointState.

    Raises
    ------
    MalformedMessageError
        Not little-endian CDR, or lengths inconsistent with the buffer.
    """
    if len(data) < ENCAPSULATION + 12 or data[1] != 0x01:
        raise MalformedMessageError("JointState CDR must be little-endian XCDR1 (encapsulation 0x0001)")
    try:
        off = ENCAPSULATION + 8  # stamp.sec int32, stamp.nanosec uint32
        (flen,) = struct.unpack_from("<I", data, off)
        off += 4 + flen
        off = _align(off, 4)
        names_start = off
        (count,) = struct.unpack_from("<I", data, off)
        off += 4
        names = []
        for _ in range(count):
            off = _align(off, 4)
            (slen,) = struct.unpack_from("<I", data, off)
            names.append(data[off + 4 : off + 4 + slen - 1].decode())
            off += 4 + slen
        names_end = off
        offsets = []
        counts = []
        for _ in range(3):
            off = _align(off, 4)
            (n,) = struct.unpack_from("<I", data, off)
            off += 4
            if n:
                off = _align(off, 8)
            offsets.append(off)
            counts.append(n)
            off += 8 * n
    except struct.error as exc:
        raise MalformedMessageError(f"JointState CDR too short ({len(data)} bytes): {exc}") from exc
    if off > len(data) or counts[0] != count or counts[1] != count or counts[2] not in (0, count):
        raise MalformedMessageError(
            f"JointState CDR inconsistent: {count} names, arrays of {counts}, {off} > {len(data)} bytes?"
        )
    return JointStateLayout(len(data), tuple(names), (names_start, names_end), offsets[0], offsets[1], offsets[2],
                            counts[2])


@dataclass
class JointStateBatch:
    """Decoded joint states: stamps [s] and (N, n_joints) arrays, in message order."""

    names: tuple[str, ...]
    stamp: FloatArray
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray
    fallback: int = 0  # messages decoded one by one with rclpy


def decode_joint_states(raws: Sequence[bytes] | MessageBlock) -> JointStateBatch:
    """Decode JointState CDR messages (see the module docstring for how, and why).

    Raises
    ------
    MalformedMessageError
        No messages, or messages with differing joint names.
    """
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    block = as_block(raws)
    if not len(block):
        raise MalformedMessageError("no JointState messages to decode")
    first = block[0]
    lay = parse_layout(first)
    ref = deserialize_message(first, JointState)
    n = len(lay.names)
    view = np.frombuffer(first, dtype=np.uint8)
    got = [np.frombuffer(view[o : o + 8 * n].tobytes(), dtype="<f8") for o in (lay.position, lay.velocity)]
    if tuple(ref.name) != lay.names or not (
        np.array_equal(got[0], np.asarray(ref.position)) and np.array_equal(got[1], np.asarray(ref.velocity))
    ):
        raise MalformedMessageError("JointState layout parse disagrees with rclpy; refusing the fast path")
    a, b = lay.names_span
    idx, block_rows = _rows_with_prefix(block, lay.size, a, first[a:b])
    N = len(block)
    stamp = np.empty(N)
    pos = np.empty((N, n))
    vel = np.empty((N, n))
    eff = np.zeros((N, n))
    if idx.size:

        def col(off: int, dtype: str, width: int) -> NDArray[np.generic]:
            return np.ascontiguousarray(block_rows[:, off : off + width]).view(dtype)

        sec = col(ENCAPSULATION, "<i4", 4)[:, 0].astype(float)
        nsec = col(ENCAPSULATION + 4, "<u4", 4)[:, 0].astype(float)
        stamp[idx] = sec + 1e-9 * nsec
        pos[idx] = col(lay.position, "<f8", 8 * n)
        vel[idx] = col(lay.velocity, "<f8", 8 * n)
        if lay.n_effort:
            eff[idx] = col(lay.effort, "<f8", 8 * n)
    fits = np.zeros(N, dtype=bool)
    fits[idx] = True
    fallback = 0
    for i in np.flatnonzero(~fits):
        m = deserialize_message(block[int(i)], JointState)
        if tuple(m.name) != lay.names:
            raise MalformedMessageError(f"message {i} has joints {list(m.name)}, the first {list(lay.names)}")
        stamp[i] = float(m.header.stamp.sec) + 1e-9 * float(m.header.stamp.nanosec)
        pos[i], vel[i] = m.position, m.velocity
        if len(m.effort):
            eff[i] = m.effort
        fallback += 1
    return JointStateBatch(lay.names, stamp, pos, vel, eff, fallback)


@dataclass
class ArrayBatch:
    """Decoded labelled Float64MultiArrays of one topic: labels (without ``stamp``), stamps, (N, n) values."""

    labels: tuple[str, ...]
    stamp: FloatArray
    values: FloatArray
    fallback: int = 0


def _array_layout(data: bytes) -> tuple[tuple[str, ...], int, int]:
    """(element labels, offset of the first double, number of doubles) of one Float64MultiArray CDR."""
    if len(data) < ENCAPSULATION + 12 or data[1] != 0x01:
        raise MalformedMessageError("Float64MultiArray CDR must be little-endian XCDR1")
    try:
        off = ENCAPSULATION
        (ndim,) = struct.unpack_from("<I", data, off)
        off += 4
        label = ""
        for _ in range(ndim):
            off = _align(off, 4)
            (slen,) = struct.unpack_from("<I", data, off)
            label = data[off + 4 : off + 4 + slen - 1].decode()
            off = _align(off + 4 + slen, 4) + 8  # size, stride
        off = _align(off, 4) + 4  # data_offset
        (count,) = struct.unpack_from("<I", data, off)
        off += 4
        if count:
            off = _align(off, 8)
    except struct.error as exc:
        raise MalformedMessageError(f"Float64MultiArray CDR too short: {exc}") from exc
    if ndim != 1 or off + 8 * count != len(data):
        raise MalformedMessageError(f"Float64MultiArray CDR has {ndim} dims / {count} doubles for {len(data)} bytes")
    return tuple(label.split(",")), off, count


def decode_arrays(raws: Sequence[bytes] | MessageBlock) -> ArrayBatch:
    """Decode labelled Float64MultiArrays (same approach and checks as :func:`decode_joint_states`).

    Raises
    ------
    MalformedMessageError
        No messages, labels without a trailing ``stamp``, or labels changing between messages.
    """
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from .conversions import STAMP_LABEL

    block = as_block(raws)
    if not len(block):
        raise MalformedMessageError("no Float64MultiArray messages to decode")
    first = block[0]
    labels, off, count = _array_layout(first)
    if labels[-1] != STAMP_LABEL or len(labels) != count:
        raise MalformedMessageError(f"labels {list(labels)} must match {count} values and end with 'stamp'")
    ref = deserialize_message(first, Float64MultiArray)
    if not np.array_equal(np.frombuffer(first[off:], dtype="<f8"), np.asarray(ref.data)):
        raise MalformedMessageError("Float64MultiArray layout parse disagrees with rclpy; refusing the fast path")
    idx, rows = _rows_with_prefix(block, len(first), 0, first[:off])
    vals = np.empty((len(block), count))
    if idx.size:
        vals[idx] = np.ascontiguousarray(rows[:, off:]).view("<f8")
    fits = np.zeros(len(block), dtype=bool)
    fits[idx] = True
    fallback = 0
    for i in np.flatnonzero(~fits):
        m = deserialize_message(block[int(i)], Float64MultiArray)
        if len(m.layout.dim) != 1 or tuple(m.layout.dim[0].label.split(",")) != labels:
            raise MalformedMessageError(f"message {i} has other labels than the first ({list(labels)})")
        vals[i] = m.data
        fallback += 1
    return ArrayBatch(labels[:-1], vals[:, -1].copy(), vals[:, :-1].copy(), fallback)
