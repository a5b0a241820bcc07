"""The per-tick message fast path (issue 13): unchecked builders and CDR bytes vs rclpy's checked messages.

The reference is always rclpy: messages constructed field by field with the generated setters'
checks on (``check_fields=True``) and serialized with ``rclpy.serialization.serialize_message``;
and rclpy's ``deserialize_message`` + :func:`read_joint_state` / :func:`read_array` for reading.
Fast CDR leaves alignment padding uninitialized (and rmw_fastrtps sizes a JointState with an empty
array up to 4 bytes longer than its content, uninitialized too), so the byte comparison skips the
padding bytes (located by walking the CDR rules independently of the code under test) and requires
the same length and every other byte — lengths, counts, strings, every float64 — to be identical.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from lipschitz_ctl.pipelines.megatorque import ARM_ESTIMATE
from msg_utils import conversions as cv
from msg_utils.errors import MalformedMessageError

NAMES = ("base", "elbow")


class _Walk:
    """Positions of the alignment padding of a little-endian XCDR1 buffer (test-side CDR walker)."""

    def __init__(self, data: bytes) -> None:
        assert data[:4] == b"\x00\x01\x00\x00"
        self.data, self.off, self.padding = data, 4, set()

    def align(self, n: int) -> None:
        pad = (-(self.off - 4)) % n
        self.padding.update(range(self.off, self.off + pad))
        self.off += pad

    def u32(self) -> int:
        self.align(4)
        (v,) = struct.unpack_from("<I", self.data, self.off)
        self.off += 4
        return int(v)

    def string(self) -> None:
        n = self.u32()
        self.off += n

    def doubles(self) -> None:
        n = self.u32()
        if n:
            self.align(8)
        self.off += 8 * n


def joint_state_padding(data: bytes) -> set[int]:
    w = _Walk(data)
    w.off += 8  # stamp
    w.string()
    for _ in range(w.u32()):
        w.string()
    for _ in range(3):
        w.doubles()
    # rmw_fastrtps's buffer is sized as if each float64 sequence were aligned to 8 (even an empty one)
    return w.padding | set(range(w.off, len(data)))


def array_padding(data: bytes) -> set[int]:
    w = _Walk(data)
    for _ in range(w.u32()):
        w.string()
        w.u32()
        w.u32()
    w.u32()
    w.doubles()
    assert w.off == len(data)
    return w.padding


def same_but_padding(ours: bytes, ref: bytes, padding: set[int]) -> bool:
    return len(ours) == len(ref) and all(a == b for i, (a, b) in enumerate(zip(ours, ref)) if i not in padding)


def checked_joint_state(names, position, velocity, effort, stamp, frame_id="") -> JointState:
    msg = JointState(check_fields=True)
    sec, nsec = cv.sec_to_stamp_fields(stamp)
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    msg.effort = [float(v) for v in effort]
    return msg


def checked_array(labels, values, stamp) -> Float64MultiArray:
    msg = Float64MultiArray(check_fields=True)
    size = len(labels) + 1
    msg.layout.dim = [MultiArrayDimension(label=",".join([*labels, "stamp"]), size=size, stride=size,
                                          check_fields=True)]
    msg.layout.data_offset = 0
    msg.data = [*[float(v) for v in values], float(stamp)]
    return msg


JOINT_CASES = [
    (NAMES, "", True),
    (NAMES, "", False),  # empty effort
    (("motor",), "", True),
    (("a", "bb", "ccc"), "x", True),
    (NAMES, "ab", True),
    (NAMES, "abc", False),
    (("shoulder_joint", "e"), "base_link", True),
]


@pytest.mark.parametrize(("names", "frame_id", "with_effort"), JOINT_CASES)
def test_joint_state_builders_equal_the_checked_message_byte_for_byte(rng, names, frame_id, with_effort):
    n = len(names)
    for _ in range(20):
        pos, vel, eff = rng.normal(scale=10.0, size=(3, n))
        effort = eff if with_effort else []
        stamp = float(rng.uniform(0, 1e5))
        ref = checked_joint_state(names, pos, vel, effort, stamp, frame_id)
        ref_bytes = serialize_message(ref)
        built = cv.make_joint_state(names, pos, vel, effort, stamp, frame_id=frame_id)
        assert built == ref
        ours = cv.joint_state_cdr(names, pos, vel, effort, stamp, frame_id=frame_id)
        assert same_but_padding(ours, ref_bytes, joint_state_padding(ref_bytes))
        assert same_but_padding(serialize_message(built), ref_bytes, joint_state_padding(ref_bytes))
        assert deserialize_message(ours, JointState) == ref
        # list input and float64-array input give the same bytes
        assert cv.joint_state_cdr(list(names), pos.tolist(), vel.tolist(), list(effort), stamp,
                                  frame_id=frame_id) == ours


ARRAY_CASES = [("tau1", "tau2"), ARM_ESTIMATE.labels, ("q_hat[0]", "q_hat[1]", "qd_hat[0]", "qd_hat[1]"), ("x",),
               tuple(f"q{i}" for i in range(7))]


@pytest.mark.parametrize("labels", ARRAY_CASES)
def test_array_builders_equal_the_checked_message_byte_for_byte(rng, labels):
    for _ in range(20):
        values = rng.normal(scale=100.0, size=len(labels))
        stamp = float(rng.uniform(0, 1e5))
        ref = checked_array(labels, values, stamp)
        ref_bytes = serialize_message(ref)
        built = cv.make_array(labels, values, stamp)
        assert built == ref
        ours = cv.array_cdr(labels, values, stamp)
        assert same_but_padding(ours, ref_bytes, array_padding(ref_bytes))
        assert deserialize_message(ours, Float64MultiArray) == ref
        assert cv.array_cdr(list(labels), values.tolist(), stamp) == ours


def test_clock_bytes_equal_rclpy(rng):
    from rosgraph_msgs.msg import Clock

    for t in [0.0, 0.002, 1797712620.427071, *rng.uniform(0, 1e6, size=20)]:
        sec, nsec = cv.sec_to_stamp_fields(float(t))
        msg = Clock(check_fields=True)
        msg.clock.sec, msg.clock.nanosec = sec, nsec
        assert cv.stamp_cdr(sec, nsec) == serialize_message(msg)


def test_special_floats_and_ints_survive_bit_for_bit():
    vals = [0.0, -0.0, 5e-324, 1.7976931348623157e308, float("inf"), float("nan"), 3]
    labels = tuple(f"v{i}" for i in range(len(vals)))
    back = deserialize_message(cv.array_cdr(labels, vals, 0.002), Float64MultiArray)
    got = np.asarray(back.data)
    want = np.asarray([*vals, 0.002], dtype=float)
    assert got.tobytes() == want.tobytes()


def test_cdr_readers_equal_rclpy_reading_on_our_bytes_and_on_rclpy_bytes(rng):
    for names, frame_id, with_effort in JOINT_CASES:
        n = len(names)
        pos, vel, eff = rng.normal(size=(3, n))
        effort = eff if with_effort else []
        ref_msg = checked_joint_state(names, pos, vel, effort, 12.345678901, frame_id)
        want = cv.read_joint_state(deserialize_message(serialize_message(ref_msg), JointState), names)
        for data in (cv.joint_state_cdr(names, pos, vel, effort, 12.345678901, frame_id=frame_id),
                     serialize_message(ref_msg)):
            got = cv.read_joint_state_cdr(data, names)
            assert got.names == want.names and got.stamp == want.stamp
            for f in ("position", "velocity", "effort"):
                assert getattr(got, f).dtype == np.float64
                assert getattr(got, f).tobytes() == getattr(want, f).tobytes()
        # reordered names are read in the expected order, as read_joint_state does
        rev = tuple(reversed(names))
        assert np.array_equal(cv.read_joint_state_cdr(serialize_message(ref_msg), rev).position,
                              cv.read_joint_state(ref_msg, rev).position)
    for labels in ARRAY_CASES:
        values = rng.normal(size=len(labels))
        ref_msg = checked_array(labels, values, 0.5)
        want_v, want_s = cv.read_array(ref_msg, labels)
        for data in (cv.array_cdr(labels, values, 0.5), serialize_message(ref_msg)):
            v, s = cv.read_array_cdr(data, labels)
            assert v.tobytes() == want_v.tobytes() and s == want_s


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda m: setattr(m, "name", ["base", "wrist"]), "do not match the expected joints"),
        (lambda m: setattr(m, "position", [1.0]), "position has length 1, expected 2"),
        (lambda m: setattr(m, "velocity", [0.0, float("nan")]), "velocity holds NaN/Inf"),
        (lambda m: setattr(m, "effort", [0.0, float("inf")]), "effort holds NaN/Inf"),
        (lambda m: setattr(m, "effort", [1.0, 2.0, 3.0]), "effort has length 3, expected 2"),
    ],
)
def test_cdr_reader_refuses_what_read_joint_state_refuses_with_the_same_message(mutate, match):
    msg = checked_joint_state(NAMES, [1.0, 2.0], [3.0, 4.0], [5.0, 6.0], 1.0)
    mutate(msg)
    with pytest.raises(MalformedMessageError, match=match) as ref:
        cv.read_joint_state(msg, NAMES)
    with pytest.raises(MalformedMessageError, match=match) as got:
        cv.read_joint_state_cdr(serialize_message(msg), NAMES)
    assert str(got.value) == str(ref.value)


def test_cdr_reader_checks_nan_on_our_own_layout_too():
    data = cv.joint_state_cdr(NAMES, [1.0, float("nan")], [0.0, 0.0], [0.0, 0.0], 1.0)
    with pytest.raises(MalformedMessageError, match=r"position holds NaN/Inf: \[1.0, nan\]"):
        cv.read_joint_state_cdr(data, NAMES)
    data = cv.array_cdr(["a", "b"], [float("-inf"), 2.0], 1.0)
    with pytest.raises(MalformedMessageError, match="NaN/Inf"):
        cv.read_array_cdr(data, ["a", "b"])


def test_array_cdr_reader_refuses_wrong_labels_and_sizes():
    with pytest.raises(MalformedMessageError, match=r"labels \['a', 'b', 'stamp'\] do not match the expected"):
        cv.read_array_cdr(cv.array_cdr(["a", "b"], [1.0, 2.0], 0.0), ["a", "c"])
    msg = checked_array(["a", "b"], [1.0, 2.0], 0.0)
    msg.data = [1.0, 2.0]
    with pytest.raises(MalformedMessageError, match="has size 3, 2 data"):
        cv.read_array_cdr(serialize_message(msg), ["a", "b"])
    msg = checked_array(["a", "b"], [1.0, 2.0], 0.0)
    msg.layout.dim = []
    with pytest.raises(MalformedMessageError, match="exactly 1 labelled dimension, got 0"):
        cv.read_array_cdr(serialize_message(msg), ["a", "b"])


@pytest.mark.parametrize("cut", [0, 3, 10, 30, 60, 115])
def test_truncated_cdr_is_a_malformed_message(cut):
    data = cv.joint_state_cdr(NAMES, [1.0, 2.0], [3.0, 4.0], [5.0, 6.0], 1.0)
    assert len(data) == 116
    with pytest.raises(MalformedMessageError):
        cv.read_joint_state_cdr(data[:cut], NAMES)
    arr = cv.array_cdr(["a", "b"], [1.0, 2.0], 0.0)
    with pytest.raises(MalformedMessageError):
        cv.read_array_cdr(arr[: min(cut, len(arr) - 1)], ["a", "b"])


def _labelled(labels, data, offset=0) -> Float64MultiArray:
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=",".join(labels), size=len(labels), stride=len(labels))]
    msg.layout.data_offset = offset
    msg.data = [float(v) for v in data]
    return msg


def test_layout_encode_cdr_is_layout_encode_on_the_wire(rng):
    """The nodes publish Layout.encode_cdr (issue 13 over issue 11's codec): the same message as Layout.encode."""
    values = rng.normal(size=len(ARM_ESTIMATE))
    ours = ARM_ESTIMATE.encode_cdr(values, 12.25)
    ref = serialize_message(ARM_ESTIMATE.encode(values, 12.25))
    assert same_but_padding(ours, ref, array_padding(ref))
    back = deserialize_message(ours, Float64MultiArray)
    assert back.layout.dim[0].label == ",".join((*ARM_ESTIMATE.labels, "stamp"))
    assert list(back.data) == [*values.tolist(), 12.25]
    got, stamp = ARM_ESTIMATE.decode_cdr(ours)
    assert got.tolist() == values.tolist() and stamp == 12.25


def test_layout_decode_cdr_reads_by_name_and_refuses_as_decode(rng):
    """Other label orders, missing/unknown labels and NaN: decode_cdr returns or raises exactly what decode does."""
    from msg_utils.codec import Layout

    lay = Layout("test array", ("a", "b", "c"))
    cases = [
        _labelled(("c", "a", "b", "stamp"), [3.0, 1.0, 2.0, 0.5]),  # other order: by name
        _labelled(("stamp", "b", "a", "c"), [0.5, 2.0, 1.0, 3.0]),  # stamp not last
        _labelled(("a", "b", "stamp"), [1.0, 2.0, 0.5]),  # missing c
        _labelled(("a", "b", "c", "d", "stamp"), [1.0, 2.0, 3.0, 4.0, 0.5]),  # unknown d
        _labelled(("a", "b", "c", "stamp"), [1.0, float("nan"), 3.0, 0.5]),  # NaN
        _labelled(("a", "b", "c", "stamp"), [1.0, 2.0, 3.0, 0.5], offset=1),  # data_offset
    ]
    outcomes = []
    for msg in cases:
        try:
            want: object = lay.decode(msg)
        except MalformedMessageError as exc:
            with pytest.raises(MalformedMessageError) as got_exc:
                lay.decode_cdr(serialize_message(msg))
            assert str(got_exc.value) == str(exc)
            outcomes.append("raised")
            continue
        values, stamp = lay.decode_cdr(serialize_message(msg))
        assert values.tolist() == want[0].tolist() == [1.0, 2.0, 3.0] and stamp == want[1] == 0.5  # type: ignore[index]
        outcomes.append("read")
    assert outcomes == ["read", "read", "raised", "raised", "raised", "raised"]
    with pytest.raises(MalformedMessageError, match="cannot be deserialized"):
        lay.decode_cdr(b"\x00\x01\x00\x00\x05")


def test_the_same_joint_state_bytes_decode_once_for_every_in_process_subscriber(rng):
    """Three subscribers of one publication get equal bytes: the second and third read reuse the first
    sample (read-only arrays, so no subscriber can change another's); other bytes or other expected
    names are decoded afresh, and a refused message is refused every time."""
    pos, vel, eff = rng.normal(size=(3, 2))
    data = cv.joint_state_cdr(NAMES, pos, vel, eff, 1.25)
    first = cv.read_joint_state_cdr(data, NAMES)
    again = cv.read_joint_state_cdr(bytes(bytearray(data)), NAMES)  # an equal, distinct bytes object
    assert again is first
    for arr in (first.position, first.velocity, first.effort):
        assert not arr.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0.0
    swapped = cv.read_joint_state_cdr(data, NAMES[::-1])
    assert swapped is not first and swapped.names == NAMES[::-1]
    np.testing.assert_array_equal(swapped.position, pos[::-1])
    other = cv.read_joint_state_cdr(cv.joint_state_cdr(NAMES, pos, vel, eff, 1.252), NAMES)
    assert other is not first and other.stamp != first.stamp
    np.testing.assert_array_equal(other.position, pos)
    bad = cv.joint_state_cdr(NAMES, [np.nan, 0.0], vel, eff, 1.254)
    for _ in range(2):
        with pytest.raises(MalformedMessageError, match="NaN"):
            cv.read_joint_state_cdr(bad, NAMES)
