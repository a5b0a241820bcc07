"""msg_utils.bags.read_topics (the indexed reader) against rosbags' reading of the same bags.

Every comparison is with an independent reader: rosbags' ``AnyReader`` (messages, order, bytes,
types, metadata counts) and rclpy's deserialization (decoded values). No DDS here.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from lipschitz_ctl.errors import BagError
from msg_utils import bags, conversions, qos, topics
from msg_utils.batch_decode import MessageBlock, decode_arrays, decode_joint_states

NAMES = ("base", "elbow")
CHATTER = "/chatter"  # a foreign topic: a type this project never records


def _write(path: Path, n: int, rng: np.random.Generator, *, chunk_bytes: int = 4096) -> None:
    """A bag of ``n`` joint states, estimates, ground truths and chatter strings in small chunks; log times
    with ties within a topic (every 7th joint state repeats the previous time) and across topics."""
    spec = {topics.JOINT_STATES: (topics.JOINT_STATE_TYPE, qos.sensor_profile()),
            topics.ESTIMATE: (topics.ARRAY_TYPE, qos.reliable_profile()),
            topics.GROUND_TRUTH: (topics.ARRAY_TYPE, qos.reliable_profile()),
            CHATTER: ("std_msgs/msg/String", qos.reliable_profile())}
    with bags.BagWriter(path, spec, chunk_bytes=chunk_bytes) as w:
        t = 0
        for k in range(n):
            t = t if k % 7 == 6 else k * 2_000_000
            v = rng.normal(size=(3, 2))
            w.write(topics.JOINT_STATES, t, serialize_message(conversions.make_joint_state(NAMES, *v, k * 0.002)))
            w.write(topics.ESTIMATE, t, serialize_message(conversions.make_array(["a", "b"], v[0], k * 0.002)))
            w.write(topics.GROUND_TRUTH, t + 1, serialize_message(conversions.make_array(["q1"], v[1][:1], k * 0.002)))
            if k % 5 == 0:
                w.write(CHATTER, t + 1, serialize_message(String(data="x" * (k % 13))))


def _rosbags(path: Path, wanted: list[str] | None) -> tuple[dict[str, list[tuple[int, bytes, str]]], dict[str, int]]:
    """Messages per topic (log time, bytes, type) in AnyReader's order, and the metadata counts of every topic."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list[tuple[int, bytes, str]]] = {}
    with AnyReader([path], default_typestore=bags.typestore()) as r:  # type: ignore[arg-type]
        counts = {c.topic: int(c.msgcount) for c in r.connections}
        conns = [c for c in r.connections if wanted is None or c.topic in wanted]
        for c, t, data in r.messages(connections=conns):
            out.setdefault(c.topic, []).append((int(t), bytes(data), c.msgtype))
    return out, counts


def _as_lists(got: bags.BagTopics) -> dict[str, list[tuple[int, bytes, str]]]:
    return {t: [(ts, d, m.msgtype) for ts, d in zip(m.log_time_ns.tolist(), m.block.tolist())]
            for t, m in got.topics.items()}


@pytest.mark.parametrize("wanted", [None, [topics.JOINT_STATES, topics.GROUND_TRUTH, "/not_in_bag"], [CHATTER]])
def test_indexed_reader_equals_rosbags_topics_stamps_bytes_and_counts(tmp_path, rng, wanted):
    bag = tmp_path / "b"
    _write(bag, 700, rng)
    ref, counts = _rosbags(bag, wanted)
    got = bags.read_topics(bag, wanted)
    assert got.indexed and got.complete and got.error == ""
    assert _as_lists(got) == ref
    assert got.bag_counts == counts
    # the per-topic counts, in the order the topics first appear in rosbags' time order (as topic_counts)
    rec = bags.read_raw(bag, wanted)
    assert got.counts() == bags.topic_counts(rec.messages)
    assert list(got.counts()) == list(bags.topic_counts(rec.messages))
    assert bags.mcap_file(bag).stat().st_size > 20 * 4096  # many chunks, so ties across chunks occur


def test_indexed_reader_accepts_the_mcap_file_itself(tmp_path, rng):
    bag = tmp_path / "b"
    _write(bag, 50, rng)
    ref, _ = _rosbags(bag, None)
    assert _as_lists(bags.read_topics(bags.mcap_file(bag))) == ref


def test_truncated_bag_same_error_and_same_recovery_as_read_raw(tmp_path, rng):
    bag = tmp_path / "full"
    _write(bag, 700, rng)
    data = bags.mcap_file(bag).read_bytes()
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "cut.mcap").write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError) as fast:
        bags.read_topics(cut, [topics.JOINT_STATES])
    with pytest.raises(BagError) as plain:
        bags.read_raw(cut, [topics.JOINT_STATES])
    assert str(fast.value) == str(plain.value) and "truncated or corrupted" in str(fast.value)
    got = bags.read_topics(cut, [topics.JOINT_STATES], recover=True)
    rec = bags.recover_raw(cut, [topics.JOINT_STATES])
    assert not got.indexed and not got.complete and got.error == rec.error and "truncated" in got.error
    assert got.bag_counts == {}
    n = len(got.topics[topics.JOINT_STATES])
    assert 0 < n < 700 and got.topics[topics.JOINT_STATES].block.tolist() == [m.data for m in rec.messages]


def test_bag_without_metadata_is_refused_like_rosbags(tmp_path, rng):
    bag = tmp_path / "b"
    _write(bag, 20, rng)
    (bag / "metadata.yaml").unlink()
    with pytest.raises(BagError) as fast:
        bags.read_topics(bag)
    with pytest.raises(BagError) as plain:
        bags.read_raw(bag)
    assert str(fast.value) == str(plain.value)
    with pytest.raises(BagError, match="bag not found"):
        bags.read_topics(tmp_path / "missing")


def _chunk_crc_field(data: bytes) -> int:
    """File offset of the first chunk's uncompressed-CRC field (opcode, length, start, end, size, then CRC),
    the chunk located by mcap's own summary."""
    import io

    from mcap.reader import SeekingReader

    summary = SeekingReader(io.BytesIO(data)).get_summary()
    assert summary is not None
    at = min(c.chunk_start_offset for c in summary.chunk_indexes)
    assert data[at] == 0x06
    return at + 1 + 8 + 24


def test_chunk_checksum_is_checked_like_rosbags(tmp_path, rng):
    bag = tmp_path / "b"
    _write(bag, 200, rng)
    f = bags.mcap_file(bag)
    data = bytearray(f.read_bytes())
    at = _chunk_crc_field(bytes(data))
    assert int.from_bytes(data[at : at + 4], "little") == 0  # rosbags writes no checksum
    size = int.from_bytes(data[at - 8 : at], "little")
    records = bytes(data[at + 4 + 4 + 8 : at + 4 + 4 + 8 + size])  # after CRC, empty compression, records length
    # the right checksum: both readers accept it and agree
    data[at : at + 4] = zlib.crc32(records).to_bytes(4, "little")
    f.write_bytes(bytes(data))
    ref, _ = _rosbags(bag, None)
    got = bags.read_topics(bag)
    assert got.indexed and _as_lists(got) == ref
    # a wrong one: the error rosbags reports, word for word
    data[at : at + 4] = (zlib.crc32(records) ^ 1).to_bytes(4, "little")
    f.write_bytes(bytes(data))
    with pytest.raises(BagError) as fast:
        bags.read_topics(bag, [topics.JOINT_STATES])
    with pytest.raises(BagError) as plain:
        bags.read_raw(bag, [topics.JOINT_STATES])
    assert str(fast.value) == str(plain.value) and "checksum" in str(fast.value)


def test_a_damaged_message_record_falls_back_to_rosbags(tmp_path, rng):
    bag = tmp_path / "b"
    _write(bag, 100, rng)
    f = bags.mcap_file(bag)
    data = bytearray(f.read_bytes())
    got = bags.read_topics(bag, [topics.ESTIMATE])
    rec_at = int(got.topics[topics.ESTIMATE].order[3])  # the 4th estimate's message record
    assert data[rec_at] == 0x05
    data[rec_at + 9] ^= 0xFF  # its channel id: the message index now points at a record of no known channel
    f.write_bytes(bytes(data))
    again = bags.read_topics(bag, [topics.ESTIMATE])
    assert not again.indexed
    ref, _ = _rosbags(bag, [topics.ESTIMATE])
    assert _as_lists(again) == ref and len(ref[topics.ESTIMATE]) == 99  # rosbags skips the record


def test_counts_that_disagree_with_the_metadata_fall_back_to_rosbags(tmp_path, rng):
    import yaml

    bag = tmp_path / "b"
    _write(bag, 30, rng)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    entry = meta["rosbag2_bagfile_information"]["topics_with_message_count"][0]
    entry["message_count"] += 1
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    got = bags.read_topics(bag)
    assert not got.indexed
    ref, counts = _rosbags(bag, None)
    assert _as_lists(got) == ref and got.bag_counts == counts


def test_message_block_decoding_equals_rclpy_including_the_fallback_rows(rng):
    msgs = [conversions.make_joint_state(NAMES, *rng.normal(size=(3, 2)), 0.002 * k) for k in range(40)]
    msgs[7] = conversions.make_joint_state(NAMES, *rng.normal(size=(2, 2)), [], 0.014)  # no effort: other layout
    msgs[9].header.frame_id = "arm_link"  # longer header: other offsets
    # the suite's zero-padded bytes for the regular rows (rclpy leaves the padding after strings
    # uninitialized, which would send random rows down the rclpy path too); rclpy's for the two odd ones
    raws = [serialize_message(m) if k in (7, 9) else conversions.joint_state_cdr(
        NAMES, m.position, m.velocity, m.effort, conversions.stamp_to_sec(m.header.stamp)) for k, m in enumerate(msgs)]
    block = MessageBlock.of(raws)
    assert block.tolist() == raws and block[9] == raws[9] and len(block) == 40
    batch = decode_joint_states(block)
    assert batch.fallback == 2 and batch.names == NAMES
    for k, raw in enumerate(raws):
        ref = deserialize_message(raw, JointState)
        assert batch.stamp[k] == ref.header.stamp.sec + 1e-9 * ref.header.stamp.nanosec
        assert np.array_equal(batch.position[k], ref.position) and np.array_equal(batch.velocity[k], ref.velocity)
        assert np.array_equal(batch.effort[k], ref.effort if len(ref.effort) else np.zeros(2))
    from_list = decode_joint_states(raws)
    assert np.array_equal(from_list.position, batch.position) and np.array_equal(from_list.stamp, batch.stamp)
    arrays = [conversions.array_cdr(("a", "b"), rng.normal(size=2).tolist(), 0.5 * k) for k in range(9)]
    odd = conversions.make_array(["a", "b"], [3.0, 4.0], 2.0)
    odd.layout.dim[0].stride = 99  # same labels, other bytes before the data: decoded by rclpy
    arrays[4] = serialize_message(odd)
    dec = decode_arrays(MessageBlock.of(arrays))
    assert dec.fallback == 1 and dec.labels == ("a", "b")
    for k, raw in enumerate(arrays):
        ref = np.asarray(deserialize_message(raw, Float64MultiArray).data)
        assert np.array_equal(dec.values[k], ref[:-1]) and dec.stamp[k] == ref[-1]
    with pytest.raises(Exception, match="shorter than"):
        block.rows(np.array([7]), len(raws[0]) + 1)


def test_replay_comparison_by_stamp_keeps_the_last_row_per_stamp_like_a_dict(rng):
    """``_vs_live`` (vectorized) against the comparison written with dicts keyed by stamp."""
    from lipschitz_ctl.replay import Recorded, _vs_live

    stamps = np.round(rng.uniform(0, 1, size=60), 2)  # repeated stamps on both sides
    mine = rng.normal(size=(60, 3))
    live_stamps = np.concatenate([stamps[::2], np.round(rng.uniform(1, 2, size=10), 2)])  # some never replayed
    live_vals = mine[::2].copy()
    live_vals = np.concatenate([live_vals, rng.normal(size=(10, 3))])
    live_vals[5] += 1e-3
    got = _vs_live(stamps, mine, Recorded(("a", "b", "c"), live_stamps, live_vals))
    by_mine = dict(zip(stamps.tolist(), mine))
    by_live = dict(zip(live_stamps.tolist(), live_vals))
    common = [s for s in by_mine if s in by_live]
    diff = np.array([np.abs(by_mine[s] - by_live[s]) for s in common])
    assert got == {"matched": len(common), "replayed": len(by_mine), "recorded": len(by_live),
                   "max_abs_diff": float(diff.max()), "identical": float(diff.max()) == 0.0}
    assert 0 < got["matched"] < got["replayed"]
    same = _vs_live(stamps, mine, Recorded(("a", "b", "c"), stamps, mine.copy()))
    assert same["identical"] and same["max_abs_diff"] == 0.0 and same["matched"] == len(set(stamps.tolist()))
