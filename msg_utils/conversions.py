"""Conversions between ROS messages and numpy arrays.

Layout convention for ``std_msgs/Float64MultiArray`` (a decision, see the
report): one ``MultiArrayDimension`` whose ``label`` is the comma-joined list
of element labels, ``size`` = number of elements, ``stride`` = size, and
``data_offset`` = 0. Every array this package publishes ends with an element
labelled ``stamp``: the sampling time [s] of the joint state the values refer
to, so that commands and estimates can be matched to the plant's tick and
stale or out-of-order messages rejected (Float64MultiArray has no header).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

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
    """Build a ``sensor_msgs/JointState`` (``stamp`` in seconds of the node clock; ``effort`` may be empty)."""
    from sensor_msgs.msg import JointState

    n = len(names)
    for label, arr in (("position", position), ("velocity", velocity), ("effort", effort)):
        if len(arr) != n and not (label == "effort" and len(arr) == 0):
            raise MalformedMessageError(f"JointState {label} has length {len(arr)}, expected {n} (names {list(names)})")
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec_to_stamp_fields(stamp)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    msg.effort = [float(v) for v in effort]
    return msg


def read_joint_state(msg: object, expected_names: Sequence[str]) -> JointSample:
    """Validate a ``sensor_msgs/JointState`` and return it as arrays in ``expected_names`` order.

    Raises
    ------
    MalformedMessageError
        Wrong or missing joint names, position/velocity of the wrong length,
        NaN/Inf anywhere, or a non-finite stamp. An empty ``effort`` is allowed
        (read as zeros); any other length must match.
    """
    names = tuple(msg.name)  # type: ignore[attr-defined]
    expected = tuple(expected_names)
    if names != expected and (set(names) != set(expected) or len(names) != len(expected)):
        raise MalformedMessageError(f"JointState names {list(names)} do not match the expected joints {list(expected)}")
    n = len(names)
    arrays = []
    for label in ("position", "velocity", "effort"):
        raw = _as_float_array(getattr(msg, label))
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
    stamp = stamp_to_sec(msg.header.stamp)  # type: ignore[attr-defined]
    return JointSample(expected, arrays[0], arrays[1], arrays[2], stamp)


def _as_float_array(values: object) -> FloatArray:
    """A float64 copy of a message field (``array.array('d')`` from rclpy: via the buffer, fast)."""
    import array

    if isinstance(values, array.array) and values.typecode == "d":
        return np.frombuffer(values, dtype=np.float64).copy()
    return np.asarray(values, dtype=float)


def make_array(labels: Sequence[str], values: Sequence[float] | FloatArray, stamp: float) -> object:
    """Build a labelled ``std_msgs/Float64MultiArray`` with a trailing ``stamp`` element."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    vals = np.asarray(values, dtype=float).reshape(-1)
    if vals.size != len(labels):
        raise MalformedMessageError(f"{vals.size} values for {len(labels)} labels {list(labels)}")
    if STAMP_LABEL in labels or any("," in lab for lab in labels):
        raise MalformedMessageError(f"labels must not contain ',' or {STAMP_LABEL!r}: {list(labels)}")
    msg = Float64MultiArray()
    size = len(labels) + 1
    msg.layout.dim = [MultiArrayDimension(label=",".join([*labels, STAMP_LABEL]), size=size, stride=size)]
    msg.layout.data_offset = 0
    msg.data = [*vals.tolist(), float(stamp)]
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
    want = (*expected_labels, STAMP_LABEL)
    if labels != want:
        raise MalformedMessageError(f"Float64MultiArray labels {list(labels)} do not match the expected {list(want)}")
    dim = msg.layout.dim[0]  # type: ignore[attr-defined]
    data = _as_float_array(msg.data)  # type: ignore[attr-defined]
    if dim.size != len(want) or data.size != len(want) or msg.layout.data_offset != 0:  # type: ignore[attr-defined]
        raise MalformedMessageError(
            f"Float64MultiArray has size {dim.size}, {data.size} data and offset "
            f"{msg.layout.data_offset}; expected {len(want)}, {len(want)} and 0"  # type: ignore[attr-defined]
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
