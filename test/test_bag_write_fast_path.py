"""``BagWriter``'s own Message-record packing writes the same bytes as rosbags' writer.

The recorder packs each MCAP Message record with one ``struct`` call instead of going through
rosbags' ``Writer.write`` (the recorder's largest per-message cost); the bag must not change.
Both writers get the same messages, stamps and chunk closings (a chunk bigger than the byte limit,
one closed by age, one closed by rosbags' own 1 MiB limit, the last one closed at ``close``).
"""

from __future__ import annotations

import functools

import numpy as np
from rclpy.serialization import serialize_message

from msg_utils import bags, conversions, qos, topics

NAMES = ("base", "elbow")


class StepClock:
    """A monotonic clock advanced by the test (chunk ages)."""

    def __init__(self) -> None:
        self.t = 10.0

    def __call__(self) -> float:
        return self.t


def spec() -> dict[str, tuple[str, object]]:
    return {topics.JOINT_STATES: (topics.JOINT_STATE_TYPE, qos.reliable_profile()),
            topics.JOINT_COMMANDS: (topics.ARRAY_TYPE, qos.reliable_profile()),
            topics.ESTIMATE: (topics.ARRAY_TYPE, qos.reliable_profile())}


@functools.lru_cache(maxsize=1)
def messages() -> list[tuple[str, int, bytes]]:
    """The same bytes for both writers (rclpy leaves CDR padding bytes uninitialized: built once)."""
    rng = np.random.default_rng(13)
    out: list[tuple[str, int, bytes]] = []
    for k in range(3000):
        t = 0.002 * k
        q = rng.normal(size=2).tolist()
        out.append((topics.JOINT_STATES, 2_000_000 * k, conversions.joint_state_cdr(NAMES, q, q, q, t)))
        out.append((topics.JOINT_COMMANDS, 2_000_000 * k + 7,
                    serialize_message(conversions.make_array(list(NAMES), rng.normal(size=2).tolist(), t))))
        if k % 3 == 1:  # out of time order across topics: start/end times are min/max, not first/last
            out.append((topics.ESTIMATE, 2_000_000 * k - 5, bytes(rng.integers(0, 255, size=int(rng.integers(1, 4000)),
                                                                               dtype=np.uint8))))
    big = bytes(1_200_000)  # larger than rosbags' 1 MiB chunk limit: rosbags closes that chunk itself
    out.insert(4000, (topics.ESTIMATE, 5_000_000_000, big))
    return out


def write_bag(path, pack: bool) -> bags.BagWriter:
    clock = StepClock()
    w = bags.BagWriter(path, spec(), chunk_bytes=200_000, chunk_age_s=0.1, clock=clock, pack_messages=pack).open()
    assert w._fast if pack else not w._fast  # the path under test is the one taken
    for i, (topic, ts, data) in enumerate(messages()):
        if i % 997 == 0:
            clock.t += 0.25  # the open chunk gets too old: closed by age
        w.write(topic, ts, data)
    w.flush_due()
    w.close()
    return w


def test_packed_messages_give_the_bag_rosbags_writes_byte_for_byte(tmp_path):
    ours = write_bag(tmp_path / "a" / "bag", pack=True)
    ref = write_bag(tmp_path / "b" / "bag", pack=False)
    assert ours.counts == ref.counts and sum(ours.counts.values()) == 3000 * 2 + 1000 + 1
    assert ours.chunks_closed == ref.chunks_closed > 5
    for name in ("bag.mcap", "metadata.yaml"):
        a = (tmp_path / "a" / "bag" / name).read_bytes()
        b = (tmp_path / "b" / "bag" / name).read_bytes()
        assert a == b, f"{name} differs ({len(a)} vs {len(b)} bytes)"
    read = [(m.topic, m.timestamp_ns, m.data) for m in bags.read_raw(tmp_path / "a" / "bag").messages]
    assert sorted(read, key=lambda m: m[1]) == sorted(messages(), key=lambda m: m[1])


def test_unknown_topic_is_refused_on_the_packed_path(tmp_path):
    import pytest

    from lipschitz_ctl.errors import BagError

    w = bags.BagWriter(tmp_path / "bag", spec()).open()
    with pytest.raises(BagError, match=r"topic '/nope' was not registered in bag .*known \['/estimator"):
        w.write("/nope", 1, b"\x00\x01\x00\x00")
    w.write(topics.JOINT_COMMANDS, 1, conversions.array_cdr(NAMES, [1.0, 2.0], 0.0))
    w.close()
    assert w.counts[topics.JOINT_COMMANDS] == 1 and sum(w.counts.values()) == 1
