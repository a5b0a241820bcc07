"""Time-based MCAP chunk flush of :class:`msg_utils.bags.BagWriter` (what bounds a killed recorder's loss).

The file is read back through a second file handle while the writer is still open: it sees only
what reached the OS, which is exactly what survives a SIGKILL of the writing process.
"""

from __future__ import annotations

import math

import pytest
from rclpy.serialization import serialize_message

from lipschitz_ctl.errors import BagError
from msg_utils import bags, conversions, qos, topics

NAMES = ("base", "elbow")


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def spec() -> dict[str, tuple[str, object]]:
    return {topics.JOINT_COMMANDS: (topics.ARRAY_TYPE, qos.reliable_profile()),
            topics.ESTIMATE: (topics.ARRAY_TYPE, qos.reliable_profile())}


def cmd(k: int) -> bytes:
    return serialize_message(conversions.make_array(list(NAMES), [float(k), -float(k)], 0.002 * k))


def on_disk(path) -> list[int]:
    """Stamps (ns) of the messages a reader of the file sees now (writer still open)."""
    return [m.timestamp_ns for m in bags.recover_raw(path).messages]


def test_open_chunk_is_closed_and_reaches_the_os_once_it_is_chunk_age_old(tmp_path):
    clock = FakeClock()
    dt = 2.0**-9  # ~500 Hz; binary fractions keep the clock arithmetic exact
    w = bags.BagWriter(tmp_path / "b", spec(), chunk_age_s=0.125, clock=clock).open()
    try:
        for k in range(175):
            clock.t = 100.0 + dt * k
            w.write(topics.JOINT_COMMANDS, 2_000_000 * k, cmd(k))
        # a chunk closes at the first write >= 0.125 s (64 periods) after its first message, that message
        # included: chunks k = 0..64 and 65..129 are closed; 130..174 are in the open chunk, in memory only
        assert w.chunks_closed == 2
        assert on_disk(w.path) == [2_000_000 * k for k in range(130)]
        # an idle bag: the timer's flush_due closes the last chunk once it is old enough, not before
        clock.t = 100.0 + dt * 130 + 0.125 - dt
        assert not w.flush_due()
        clock.t = 100.0 + dt * 130 + 0.125
        assert w.flush_due()
        assert on_disk(w.path) == [2_000_000 * k for k in range(175)]
        assert not w.flush_due()  # nothing open: nothing to do
        # a later message opens a new chunk; its age counts from that message
        clock.t += 10.0
        w.write(topics.ESTIMATE, 1, cmd(0))
        assert w.chunks_closed == 3 and len(on_disk(w.path)) == 175
    finally:
        w.close()
    assert sum(1 for _ in bags.iter_raw(w.path)) == 176  # and the bag still closes cleanly


def test_size_only_policy_keeps_everything_below_chunk_bytes_in_memory(tmp_path):
    clock = FakeClock()
    w = bags.BagWriter(tmp_path / "b", spec(), clock=clock).open()
    try:
        for k in range(1000):  # 2 s at 500 Hz, ~110 KB < 256 KiB
            clock.t = 100.0 + 0.002 * k
            w.write(topics.JOINT_COMMANDS, 2_000_000 * k, cmd(k))
        assert w.chunks_closed == 0 and not w.flush_due()
        assert on_disk(w.path) == []  # a SIGKILL now would lose all of it
    finally:
        w.close()


def test_size_threshold_still_closes_and_flushes(tmp_path):
    clock = FakeClock()  # the clock never advances: only size closes chunks
    w = bags.BagWriter(tmp_path / "b", spec(), chunk_bytes=4096, chunk_age_s=0.1, clock=clock).open()
    try:
        for k in range(200):
            w.write(topics.JOINT_COMMANDS, k, cmd(k))
        size = len(cmd(0))
        assert w.chunks_closed >= 200 * size // 4096 - 1
        assert len(on_disk(w.path)) >= 200 - 4096 // size - 2
    finally:
        w.close()


@pytest.mark.parametrize("age", [0.0, -0.1, math.nan, math.inf])
def test_bad_chunk_age_is_refused(tmp_path, age):
    with pytest.raises(BagError, match=r"chunk_age_s must be a finite number > 0"):
        bags.BagWriter(tmp_path / "b", spec(), chunk_age_s=age)


def test_bad_chunk_bytes_is_refused(tmp_path):
    with pytest.raises(BagError, match=r"chunk_bytes must be > 0, got 0"):
        bags.BagWriter(tmp_path / "b", spec(), chunk_bytes=0)


def test_chunk_index_entries_are_spilled_and_the_summary_still_indexes_every_chunk(tmp_path):
    from mcap.reader import make_reader

    clock = FakeClock()
    w = bags.BagWriter(tmp_path / "bag", spec(), chunk_age_s=0.1, clock=clock).open()
    for k in range(2000):
        clock.t += 0.011  # ~ one chunk per 10 messages
        w.write(topics.JOINT_COMMANDS, k, cmd(k))
        assert len(w._writer.storage.chunks) == 0  # nothing accumulates in memory
    closed = w.chunks_closed
    w.close()
    assert closed > 150 and not (tmp_path / "bag" / ".chunk-index.spill").exists()
    with open(bags.mcap_file(tmp_path / "bag"), "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) == closed + 1  # + the last, closed by close()
    assert [m.timestamp_ns for m in bags.iter_raw(tmp_path / "bag")] == list(range(2000))
