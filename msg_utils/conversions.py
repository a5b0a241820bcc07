"""Conversions between ROS messages and numpy arrays.

Layout convention for ``std_msgs/Float64MultiArray`` (a decision, see the
report): one ``MultiArrayDimension`` whose ``label`` is the comma-joined list
of element labels, ``size`` = number of elements, ``stride`` = size, and
``data_offset`` = 0. Every array this package publishes ends with an element
labelled ``stamp``: the sampling time [s] of the joint state the values refer
to, so that commands and estimates can be matched to the plant's tick and
stale or out-of-order messages rejected (Float64MultiArray has no header).

Per-tick fast path (issue 13): the nodes publish and receive these two
message types as CDR bytes (``Publisher.publish(bytes)``, ``raw=True``
subscriptions) through :func:`joint_state_cdr`, :func:`array_cdr`,
:func:`read_joint_state_cdr` and :func:`read_array_cdr`. The bytes are the
ones ``rclpy.serialization.serialize_message`` gives for the message the
builders below make (tested byte for byte), and the readers apply the same
validation as :func:`read_joint_state` / :func:`read_array`, so no number
changes; what goes is rclpy's Python message objects on the hot path (their
generated setters run per-element checks, and converting them to and from C
costs a message construction per hop: measured 75 µs of the 151 µs a
subscriber spends per JointState, ~30 µs of a publish, on a loaded 2-core
machine). A message that is not little-endian XCDR1 is read through rclpy.
:func:`make_joint_state` / :func:`make_array` build the message objects
(``check_fields=False`` on values they have validated, ``array.array('d')``
fields) for everything else.
"""

from __future__ import annotations

import array
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from .errors import MalformedMessageError

FloatArray = NDArray[np.float64]

STAMP_LABEL = "stamp"


def stamp_to_sec(stamp: object) -> float:
    """``builtin_interfaces/Time`` (``sec``, ``nanosec``) as float seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)  # type: ignore[attr-defined]


def sec_to_stamp_fields(t: float) -> tuple[int, int]:
    """Float seconds as ``(sec, nanosec)`` with ``0 <= nanosec < 1e9`` (rounded to the ns)."""
    total = round(t * 1e9)
    return int(total // 1_000_000_000), int(total % 1_000_000_000)


@dataclass(frozen=True)
class JointSample:
    """A validated joint state: names, arrays and the sampling time [s]."""

    names: tuple[str, ...]
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray
    stamp: float


def make_joint_state(
    names: Sequence[str],
    position: Sequence[float] | FloatArray,
    velocity: Sequence[float] | FloatArray,
    effort: Sequence[float] | FloatArray,
    stamp: float,
    *,
    frame_id: str = "",
) -> object:
    """Build a ``sensor_msgs/JointState`` (``stamp`` in seconds of the node clock; ``effort`` may be empty).

    The fields are set with ``check_fields=False`` from values converted here (names as ``str``,
    arrays as ``array.array('d')``): the same message as the checked construction, without the
    generated setters' per-element checks.
    """
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    n = len(names)
    for label, arr in (("position", position), ("velocity", velocity), ("effort", effort)):
        if len(arr) != n and not (label == "effort" and len(arr) == 0):
            raise MalformedMessageError(f"JointState {label} has length {len(arr)}, expected {n} (names {list(names)})")
    sec, nanosec = sec_to_stamp_fields(stamp)
    header = Header(check_fields=False)
    header.stamp.sec, header.stamp.nanosec = sec, nanosec
    header.frame_id = str(frame_id)
    msg = JointState(check_fields=False)
    msg.header = header
    msg.name = [str(v) for v in names]
    msg.position = _doubles(position)
    msg.velocity = _doubles(velocity)
    msg.effort = _doubles(effort)
    return msg


def _doubles(values: Sequence[float] | FloatArray) -> array.array[float]:
    """``array.array('d')`` of ``values`` (every element converted with ``float``, as the checked setter requires)."""
    if isinstance(values, np.ndarray) and values.dtype == np.float64 and values.ndim == 1:
        return array.array("d", values.tobytes())
    return array.array("d", [float(v) for v in values])


def read_joint_state(msg: object, expected_names: Sequence[str]) -> JointSample:
    """Validate a ``sensor_msgs/JointState`` and return it as arrays in ``expected_names`` order.

    Raises
    ------
    MalformedMessageError
        Wrong or missing joint names, position/velocity of the wrong length,
        NaN/Inf anywhere, or a non-finite stamp. An empty ``effort`` is allowed
        (read as zeros); any other length must match.
    """
    return _joint_sample(
        tuple(msg.name), msg.position, msg.velocity, msg.effort,  # type: ignore[attr-defined]
        stamp_to_sec(msg.header.stamp), tuple(expected_names),  # type: ignore[attr-defined]
    )


def _joint_sample(names: tuple[str, ...], position: object, velocity: object, effort: object, stamp: float,
                  expected: tuple[str, ...]) -> JointSample:
    """The checks of :func:`read_joint_state` on decoded fields (shared by the CDR reader)."""
    if names != expected and (set(names) != set(expected) or len(names) != len(expected)):
        raise MalformedMessageError(f"JointState names {list(names)} do not match the expected joints {list(expected)}")
    n = len(names)
    arrays = []
    for label, values in (("position", position), ("velocity", velocity), ("effort", effort)):
        raw = _as_float_array(values)
        if label == "effort" and raw.size == 0:
            raw = np.zeros(n)
        if raw.shape != (n,):
            raise MalformedMessageError(f"JointState {label} has length {raw.size}, expected {n}")
        if not math.isfinite(float(raw.sum())) and not np.all(np.isfinite(raw)):
            raise MalformedMessageError(f"JointState {label} holds NaN/Inf: {raw.tolist()}")
        arrays.append(raw)
    if names != expected:
        order = [names.index(nm) for nm in expected]
        arrays = [a[order] for a in arrays]
    return JointSample(expected, arrays[0], arrays[1], arrays[2], stamp)


def _as_float_array(values: object) -> FloatArray:
    """A float64 copy of a message field (``array.array('d')`` from rclpy: via the buffer, fast)."""
    if isinstance(values, array.array) and values.typecode == "d":
        return np.frombuffer(values, dtype=np.float64).copy()
    return np.asarray(values, dtype=float)


@lru_cache(maxsize=256)
def _checked_labels(labels: tuple[str, ...]) -> str:
    """The layout label of ``labels`` (comma-joined, + ``stamp``), once they are checked."""
    if STAMP_LABEL in labels or any("," in lab for lab in labels):
        raise MalformedMessageError(f"labels must not contain ',' or {STAMP_LABEL!r}: {list(labels)}")
    return ",".join([*labels, STAMP_LABEL])


def _array_values(labels: Sequence[str], values: Sequence[float] | FloatArray, stamp: float) -> list[float]:
    """The data of a labelled array: ``values`` as floats and the stamp (checks the count)."""
    if isinstance(values, np.ndarray):
        vals = values.astype(float, copy=False).reshape(-1).tolist()
    else:
        vals = [float(v) for v in values]
    if len(vals) != len(labels):
        raise MalformedMessageError(f"{len(vals)} values for {len(labels)} labels {list(labels)}")
    vals.append(float(stamp))
    return vals


def make_array(labels: Sequence[str], values: Sequence[float] | FloatArray, stamp: float) -> object:
    """Build a labelled ``std_msgs/Float64MultiArray`` with a trailing ``stamp`` element.

    Built with ``check_fields=False`` from values converted here (the same message as the checked
    construction).
    """
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

    vals = _array_values(labels, values, stamp)
    label = _checked_labels(tuple(labels))
    size = len(vals)
    dim = MultiArrayDimension(check_fields=False)
    dim.label, dim.size, dim.stride = label, size, size
    layout = MultiArrayLayout(check_fields=False)
    layout.dim = [dim]
    layout.data_offset = 0
    msg = Float64MultiArray(check_fields=False)
    msg.layout = layout
    msg.data = array.array("d", vals)
    return msg


def array_labels(msg: object) -> tuple[str, ...]:
    """The element labels of a labelled Float64MultiArray (including ``stamp``)."""
    dims = msg.layout.dim  # type: ignore[attr-defined]
    if len(dims) != 1:
        raise MalformedMessageError(f"Float64MultiArray must have exactly 1 labelled dimension, got {len(dims)}")
    return tuple(dims[0].label.split(","))


def read_array(msg: object, expected_labels: Sequence[str]) -> tuple[FloatArray, float]:
    """Validate a labelled Float64MultiArray; return ``(values, stamp)``.

    Raises
    ------
    MalformedMessageError
        Labels differ from ``expected_labels`` (+ ``stamp``), size/stride or
        data length inconsistent, ``data_offset`` non-zero, or NaN/Inf.
    """
    labels = array_labels(msg)
    dim = msg.layout.dim[0]  # type: ignore[attr-defined]
    return _array_sample(labels, int(dim.size), _as_float_array(msg.data),  # type: ignore[attr-defined]
                         int(msg.layout.data_offset), tuple(expected_labels))  # type: ignore[attr-defined]


def _array_sample(labels: tuple[str, ...], size: int, data: FloatArray, data_offset: int,
                  expected: tuple[str, ...]) -> tuple[FloatArray, float]:
    """The checks of :func:`read_array` on decoded fields (shared by the CDR reader)."""
    want = (*expected, STAMP_LABEL)
    if labels != want:
        raise MalformedMessageError(f"Float64MultiArray labels {list(labels)} do not match the expected {list(want)}")
    if size != len(want) or data.size != len(want) or data_offset != 0:
        raise MalformedMessageError(
            f"Float64MultiArray has size {size}, {data.size} data and offset "
            f"{data_offset}; expected {len(want)}, {len(want)} and 0"
        )
    if not math.isfinite(float(data.sum())) and not np.all(np.isfinite(data)):
        raise MalformedMessageError(f"Float64MultiArray holds NaN/Inf: {data.tolist()}")
    return data[:-1].copy(), float(data[-1])


def read_array_any(msg: object) -> tuple[tuple[str, ...], FloatArray, float]:
    """Read a labelled Float64MultiArray whatever its labels: ``(labels, values, stamp)``."""
    labels = array_labels(msg)
    if not labels or labels[-1] != STAMP_LABEL:
        raise MalformedMessageError(f"Float64MultiArray labels {list(labels)} do not end with {STAMP_LABEL!r}")
    values, stamp = read_array(msg, labels[:-1])
    return labels[:-1], values, stamp


# ------------------------------------------------------------------------------------------ CDR
# Plain XCDR1, little endian (what rmw_fastrtps writes on x86/ARM): a 4-byte encapsulation header
# 00 01 00 00, then the fields in order, each primitive aligned to its size relative to the end of
# that header (padding bytes are zero); a string is uint32 length (with the NUL), bytes, NUL; a
# sequence is uint32 count, then its elements (a float64 sequence aligns to 8 only when non-empty).
# rmw_fastrtps sizes the buffer as if every float64 sequence were aligned to 8, so a message with an
# empty one ends in up to 4 more bytes per such sequence (zero here; uninitialized in rclpy's).
CDR_LE_HEADER = b"\x00\x01\x00\x00"
_HDR = len(CDR_LE_HEADER)
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_STAMP_BE = struct.Struct(">iI")


def _pad(n: int, align: int) -> int:
    return (-n) % align


def _cdr_string(out: bytearray, text: str) -> None:
    raw = text.encode()
    out += bytes(_pad(len(out) - _HDR, 4))
    out += _U32.pack(len(raw) + 1)
    out += raw
    out += b"\x00"


def _cdr_doubles(out: bytearray, values: Sequence[float]) -> None:
    out += bytes(_pad(len(out) - _HDR, 4))
    out += _U32.pack(len(values))
    if values:
        out += bytes(_pad(len(out) - _HDR, 8))
        out += struct.pack(f"<{len(values)}d", *values)


def stamp_cdr(sec: int, nanosec: int) -> bytes:
    """The CDR bytes of a message that is one ``builtin_interfaces/Time`` (``rosgraph_msgs/Clock``)."""
    return CDR_LE_HEADER + _STAMP.pack(sec, nanosec)


def read_stamp_cdr(data: bytes) -> int:
    """The time [ns] of a message that is one ``builtin_interfaces/Time`` (``rosgraph_msgs/Clock``), from
    its CDR bytes (either byte order).

    Raises
    ------
    MalformedMessageError
        If ``data`` is not 4 header bytes + 8 stamp bytes.
    """
    if len(data) < _HDR + _STAMP.size:
        raise MalformedMessageError(f"a Time message needs {_HDR + _STAMP.size} CDR bytes, got {len(data)}")
    sec, nanosec = (_STAMP if data[1] == 1 else _STAMP_BE).unpack_from(data, _HDR)
    return int(sec) * 1_000_000_000 + int(nanosec)


@lru_cache(maxsize=64)
def _joint_state_names_cdr(frame_id: str, names: tuple[str, ...]) -> bytes:
    """The CDR of a JointState after the stamp and up to the position field (frame_id, name)."""
    out = bytearray(CDR_LE_HEADER + bytes(_STAMP.size))
    _cdr_string(out, frame_id)
    out += bytes(_pad(len(out) - _HDR, 4))
    out += _U32.pack(len(names))
    for name in names:
        _cdr_string(out, name)
    return bytes(out[_HDR + _STAMP.size:])


def joint_state_cdr(
    names: Sequence[str],
    position: Sequence[float] | FloatArray,
    velocity: Sequence[float] | FloatArray,
    effort: Sequence[float] | FloatArray,
    stamp: float,
    *,
    frame_id: str = "",
) -> bytes:
    """The CDR bytes of :func:`make_joint_state`'s message (what ``serialize_message`` gives for it).

    Raises
    ------
    MalformedMessageError
        As :func:`make_joint_state`: arrays whose length differs from the names' (effort may be empty).
    """
    n = len(names)
    if not frame_id and len(position) == n and len(velocity) == n and len(effort) == n:
        # this package's own layout: one precompiled pack (the general path below gives the same bytes)
        pos = position.tolist() if isinstance(position, np.ndarray) else position
        vel = velocity.tolist() if isinstance(velocity, np.ndarray) else velocity
        eff = effort.tolist() if isinstance(effort, np.ndarray) else effort
        key = names if type(names) is tuple else tuple(names)
        packer, names_cdr = _joint_state_packer(key)
        try:
            return packer.pack(CDR_LE_HEADER, *sec_to_stamp_fields(stamp), names_cdr, n, *pos, n, *vel, n, *eff)
        except struct.error:
            pass  # not floats: the general path says which
    return _joint_state_cdr_general(names, position, velocity, effort, stamp, frame_id)


def _joint_state_cdr_general(names: Sequence[str], position: Sequence[float] | FloatArray,
                             velocity: Sequence[float] | FloatArray, effort: Sequence[float] | FloatArray,
                             stamp: float, frame_id: str) -> bytes:
    n = len(names)
    fields = []
    for label, arr in (("position", position), ("velocity", velocity), ("effort", effort)):
        if len(arr) != n and not (label == "effort" and len(arr) == 0):
            raise MalformedMessageError(f"JointState {label} has length {len(arr)}, expected {n} (names {list(names)})")
        fields.append(arr.tolist() if isinstance(arr, np.ndarray) else [float(v) for v in arr])
    out = bytearray(CDR_LE_HEADER)
    out += _STAMP.pack(*sec_to_stamp_fields(stamp))
    out += _joint_state_names_cdr(str(frame_id), tuple(str(v) for v in names))
    size = len(out) - _HDR  # rmw_fastrtps's serialized size: it aligns to 8 after every count, even of []
    for values in fields:
        _cdr_doubles(out, values)
        size += _pad(size, 4) + 4
        size += _pad(size, 8) + 8 * len(values)
    out += bytes(_HDR + size - len(out))
    return bytes(out)


@lru_cache(maxsize=256)
def _array_layout_cdr(label: str, size: int) -> bytes:
    """The CDR of a labelled array's layout (one dimension, data_offset 0) and the data count."""
    out = bytearray(CDR_LE_HEADER)
    out += _U32.pack(1)
    _cdr_string(out, label)
    out += bytes(_pad(len(out) - _HDR, 4))
    out += _U32.pack(size) + _U32.pack(size) + _U32.pack(0)  # size, stride, data_offset
    out += _U32.pack(size)
    out += bytes(_pad(len(out) - _HDR, 8))
    return bytes(out)


def array_cdr(labels: Sequence[str], values: Sequence[float] | FloatArray, stamp: float) -> bytes:
    """The CDR bytes of :func:`make_array`'s message (what ``serialize_message`` gives for it).

    Raises
    ------
    MalformedMessageError
        As :func:`make_array`.
    """
    key = labels if type(labels) is tuple else tuple(labels)
    if type(values) is list or type(values) is tuple:
        fast: Sequence[float] = values
    elif isinstance(values, np.ndarray) and values.ndim == 1:
        fast = values.tolist()
    else:
        fast = ()
    if len(fast) == len(key) and key:
        head, packer = _array_packer(key)
        try:
            return head + packer.pack(*fast, stamp)  # struct converts as float() does, or raises
        except struct.error:
            pass  # not numbers: the general path below says which
    vals = _array_values(labels, values, stamp)
    head = _array_layout_cdr(_checked_labels(key), len(vals))
    return head + struct.pack(f"<{len(vals)}d", *vals)


@lru_cache(maxsize=256)
def _array_packer(labels: tuple[str, ...]) -> tuple[bytes, struct.Struct]:
    """The layout bytes of a labelled array of ``labels`` and the ``struct`` of its data (values + stamp)."""
    return _array_layout_cdr(_checked_labels(labels), len(labels) + 1), struct.Struct(f"<{len(labels) + 1}d")


class _Reader:
    """A cursor over little-endian XCDR1 bytes (alignment relative to the encapsulation header)."""

    __slots__ = ("data", "off")

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.off = _HDR

    def align(self, n: int) -> None:
        self.off += (-(self.off - _HDR)) % n

    def u32(self) -> int:
        self.align(4)
        (v,) = _U32.unpack_from(self.data, self.off)
        self.off += 4
        return int(v)

    def string(self) -> str:
        n = self.u32()
        end = self.off + n
        if n < 1 or end > len(self.data) or self.data[end - 1] != 0:
            raise MalformedMessageError(f"CDR string of length {n} at byte {self.off} does not fit the message")
        text = bytes(self.data[self.off:end - 1]).decode()
        self.off = end
        return text

    def doubles(self) -> FloatArray:
        n = self.u32()
        if n:
            self.align(8)
        end = self.off + 8 * n
        if end > len(self.data):
            raise MalformedMessageError(f"CDR float64 sequence of {n} at byte {self.off} does not fit the message")
        out = np.frombuffer(self.data, dtype="<f8", count=n, offset=self.off).astype(np.float64)
        self.off = end
        return out


def _little_endian_cdr(data: bytes) -> bool:
    return len(data) >= _HDR and data[0] == 0 and data[1] == 1


@dataclass(frozen=True)
class _JointStateLayout:
    """Where :func:`joint_state_cdr` puts the fields for given names (frame_id "", effort of full length)."""

    size: int
    names_start: int
    names_end: int
    names_cdr: bytes
    count_offsets: tuple[int, ...]
    offsets: tuple[int, ...]
    values: struct.Struct


@lru_cache(maxsize=64)
def _joint_state_fast_layout(names: tuple[str, ...]) -> _JointStateLayout:
    n = len(names)
    names_cdr = _joint_state_names_cdr("", names)
    start = _HDR + _STAMP.size
    r = _Reader(_joint_state_cdr_general(names, [0.0] * n, [0.0] * n, [0.0] * n, 0.0, ""))
    r.off = start + len(names_cdr)
    counts, offsets = [], []
    for _ in range(3):
        r.align(4)
        counts.append(r.off)
        r.off += 4
        if n:
            r.align(8)
        offsets.append(r.off)
        r.off += 8 * n
    return _JointStateLayout(len(r.data), start, start + len(names_cdr), names_cdr, tuple(counts), tuple(offsets),
                             struct.Struct(f"<{n}d"))


#: The last sample :func:`read_joint_state_cdr` decoded, with its bytes and expected names.
_last_joint_state: tuple[bytes, tuple[str, ...], JointSample] | None = None


@lru_cache(maxsize=64)
def _joint_state_packer(names: tuple[str, ...]) -> tuple[struct.Struct, bytes]:
    """One ``struct`` for :func:`joint_state_cdr` with frame_id "" and full-length arrays, and the
    constant bytes it starts with after the stamp (frame_id and names): header, stamp, those bytes,
    then count and values of each array at the offsets of :func:`_joint_state_fast_layout`."""
    lay = _joint_state_fast_layout(tuple(str(v) for v in names))
    n = len(names)
    fmt = [f"<{_HDR}siI{lay.names_end - lay.names_start}s"]
    off = lay.names_end
    for count_at, values_at in zip(lay.count_offsets, lay.offsets):
        fmt.append(f"{count_at - off}xI{values_at - count_at - 4}x{n}d")
        off = values_at + 8 * n
    fmt.append(f"{lay.size - off}x")
    return struct.Struct("".join(fmt)), lay.names_cdr


def read_joint_state_cdr(data: bytes, expected_names: Sequence[str]) -> JointSample:
    """:func:`read_joint_state` of the JointState serialized in ``data`` (a ``raw=True`` subscription's bytes).

    Little-endian XCDR1 is read here; anything else through ``rclpy.serialization``. The sample's
    arrays are read-only: the same bytes decoded again (the next in-process subscriber of one
    publication: the observer, estimator and controller each receive their copy) return the same
    sample, which costs one comparison of the bytes instead of a decode.

    Raises
    ------
    MalformedMessageError
        As :func:`read_joint_state`, and for bytes that are not a complete JointState.
    """
    global _last_joint_state
    expected = tuple(expected_names)
    last = _last_joint_state
    if last is not None and last[0] == data and last[1] == expected:
        return last[2]
    sample = _decode_joint_state_cdr(data, expected)
    for arr in (sample.position, sample.velocity, sample.effort):
        arr.flags.writeable = False
    _last_joint_state = (bytes(data), expected, sample)
    return sample


def _decode_joint_state_cdr(data: bytes, expected: tuple[str, ...]) -> JointSample:
    if not _little_endian_cdr(data):
        return read_joint_state(_deserialize(data, "JointState"), expected)
    fast = _joint_state_fast_layout(expected)
    if len(data) == fast.size and data[fast.names_start:fast.names_end] == fast.names_cdr:
        # this package's own layout (frame_id "", the expected names, zero padding): fixed offsets
        n = len(expected)
        if all(_U32.unpack_from(data, o)[0] == n for o in fast.count_offsets):
            pos, vel, eff = (fast.values.unpack_from(data, o) for o in fast.offsets)
            if math.isfinite(sum(pos) + sum(vel) + sum(eff)):  # else: the checks below say which
                sec, nanosec = _STAMP.unpack_from(data, _HDR)
                return JointSample(expected, np.array(pos), np.array(vel), np.array(eff),
                                   float(sec) + 1e-9 * float(nanosec))
    try:
        r = _Reader(data)
        sec, nanosec = _STAMP.unpack_from(data, r.off)
        r.off += _STAMP.size
        r.string()  # frame_id
        count = r.u32()
        if count > len(data):
            raise MalformedMessageError(f"JointState CDR claims {count} names in {len(data)} bytes")
        names = tuple(r.string() for _ in range(count))
        position, velocity, effort = r.doubles(), r.doubles(), r.doubles()
    except (struct.error, UnicodeDecodeError, ValueError) as exc:
        raise MalformedMessageError(f"JointState CDR of {len(data)} bytes is truncated or corrupt: {exc}") from exc
    stamp = float(sec) + 1e-9 * float(nanosec)  # = stamp_to_sec of the deserialized header
    return _joint_sample(names, position, velocity, effort, stamp, expected)


def read_array_cdr(data: bytes, expected_labels: Sequence[str]) -> tuple[FloatArray, float]:
    """:func:`read_array` of the Float64MultiArray serialized in ``data`` (a ``raw=True`` subscription's bytes).

    Little-endian XCDR1 is read here; anything else through ``rclpy.serialization``.

    Raises
    ------
    MalformedMessageError
        As :func:`read_array`, and for bytes that are not a complete Float64MultiArray.
    """
    if not _little_endian_cdr(data):
        return read_array(_deserialize(data, "Float64MultiArray"), expected_labels)
    expected = tuple(expected_labels)
    head, values_struct = _array_fast_layout(expected)
    if len(data) == len(head) + values_struct.size and data.startswith(head):
        # this package's own layout (the expected labels, zero padding): the data follows the header
        vals = values_struct.unpack_from(data, len(head))
        if math.isfinite(sum(vals)):  # else: the checks below say which
            return np.array(vals[:-1]), vals[-1]
    try:
        r = _Reader(data)
        ndim = r.u32()
        if ndim != 1:
            raise MalformedMessageError(f"Float64MultiArray must have exactly 1 labelled dimension, got {ndim}")
        labels = tuple(r.string().split(","))
        size = r.u32()
        r.u32()  # stride
        data_offset = r.u32()
        values = r.doubles()
    except (struct.error, UnicodeDecodeError, ValueError) as exc:
        raise MalformedMessageError(
            f"Float64MultiArray CDR of {len(data)} bytes is truncated or corrupt: {exc}"
        ) from exc
    return _array_sample(labels, size, values, data_offset, expected)


@lru_cache(maxsize=256)
def _array_fast_layout(labels: tuple[str, ...]) -> tuple[bytes, struct.Struct]:
    """:func:`array_cdr`'s bytes before the data for ``labels``, and the data's struct."""
    try:
        label = _checked_labels(labels)
    except MalformedMessageError:
        label = ""  # such labels are never published: nothing matches the fast path
    size = len(labels) + 1
    return _array_layout_cdr(label, size) if label else b"", struct.Struct(f"<{size}d")


def _deserialize(data: bytes, kind: str) -> object:
    """``data`` deserialized by rclpy as a JointState or Float64MultiArray (the non-little-endian path)."""
    from rclpy.serialization import deserialize_message

    if kind == "JointState":
        from sensor_msgs.msg import JointState

        cls: type = JointState
    else:
        from std_msgs.msg import Float64MultiArray

        cls = Float64MultiArray
    try:
        return deserialize_message(data, cls)
    except Exception as exc:  # rclpy raises RuntimeError/RCLError for bytes that are not the type
        raise MalformedMessageError(f"{kind} of {len(data)} bytes cannot be deserialized: {exc}") from exc


def deserialize_joint_state(data: bytes) -> object:
    """The ``sensor_msgs/JointState`` message object of CDR bytes (a ``raw=True`` subscription's).

    Raises
    ------
    MalformedMessageError
        If rclpy cannot deserialize ``data`` as a JointState.
    """
    return _deserialize(data, "JointState")


def flatten_record(record: object) -> tuple[list[str], list[float]]:
    """Flatten a dataclass / NamedTuple / mapping of floats and 1-D arrays into labels and values.

    Array fields ``x`` of length n become ``x[0] … x[n-1]``; booleans and
    integers become floats; fields holding anything else are skipped.
    """
    import dataclasses

    if dataclasses.is_dataclass(record) and not isinstance(record, type):
        items = [(f.name, getattr(record, f.name)) for f in dataclasses.fields(record)]
    elif hasattr(record, "_asdict"):
        items = list(record._asdict().items())  # type: ignore[attr-defined]
    elif isinstance(record, dict):
        items = list(record.items())
    else:
        raise MalformedMessageError(f"cannot flatten a {type(record).__name__} into a labelled array")
    labels: list[str] = []
    values: list[float] = []
    for name, value in items:
        if isinstance(value, (bool, int, float, np.floating, np.integer)):
            labels.append(str(name))
            values.append(float(value))
        elif isinstance(value, (np.ndarray, list, tuple)):
            arr = np.asarray(value, dtype=float).reshape(-1)
            labels.extend(f"{name}[{i}]" for i in range(arr.size))
            values.extend(arr.tolist())
    return labels, values


def unflatten_record(cls: type, template: object, labels: Sequence[str], values: FloatArray) -> object:
    """Rebuild a record of ``template``'s type from :func:`flatten_record` labels and values.

    Fields that were skipped by :func:`flatten_record` are copied from ``template``.
    """
    import dataclasses

    lookup = dict(zip(labels, values.tolist()))
    if dataclasses.is_dataclass(template) and not isinstance(template, type):
        current = {f.name: getattr(template, f.name) for f in dataclasses.fields(template)}
    elif hasattr(template, "_asdict"):
        current = dict(template._asdict())  # type: ignore[attr-defined]
    elif isinstance(template, dict):
        current = dict(template)
    else:
        raise MalformedMessageError(f"cannot rebuild a {type(template).__name__}")
    out: dict[str, object] = {}
    for name, value in current.items():
        if isinstance(value, bool):
            out[name] = bool(lookup[name])
        elif isinstance(value, (int, np.integer)):
            out[name] = int(lookup[name])
        elif isinstance(value, (float, np.floating)):
            out[name] = float(lookup[name])
        elif isinstance(value, (np.ndarray, list, tuple)):
            arr = np.asarray(value, dtype=float)
            flat = np.array([lookup[f"{name}[{i}]"] for i in range(arr.size)], dtype=float)
            out[name] = flat.reshape(arr.shape)
        else:
            out[name] = value
    if isinstance(template, dict):
        return out
    return cls(**out)


def finite_or_raise(name: str, values: FloatArray) -> FloatArray:
    """Return ``values`` if all finite, else raise :class:`MalformedMessageError`."""
    if not all(math.isfinite(float(v)) for v in values):
        raise MalformedMessageError(f"{name} holds NaN/Inf: {values.tolist()}")
    return values
