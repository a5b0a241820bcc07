"""msg_utils: message <-> numpy conversions, batch decoding, QoS metadata, MCAP bags, truncated-bag recovery.

No DDS here: messages are built and (de)serialized with rclpy's own type support.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from lipschitz_ctl.errors import BagError
from msg_utils import bags, conversions, qos, topics
from msg_utils.batch_decode import decode_arrays, decode_joint_states
from msg_utils.errors import MalformedMessageError

NAMES = ("base", "elbow")


def js(k: int, rng: np.random.Generator | None = None, names=NAMES) -> JointState:
    vals = rng.normal(size=(3, len(names))) if rng is not None else np.full((3, len(names)), float(k))
    return conversions.make_joint_state(names, vals[0], vals[1], vals[2], k * 0.002)


def test_joint_state_round_trip_reorders_by_expected_names(rng):
    msg = conversions.make_joint_state(("elbow", "base"), [2.0, 1.0], [20.0, 10.0], [-2.0, -1.0], 1.234)
    s = conversions.read_joint_state(deserialize_message(serialize_message(msg), JointState), NAMES)
    assert s.position.tolist() == [1.0, 2.0] and s.velocity.tolist() == [10.0, 20.0]
    assert s.effort.tolist() == [-1.0, -2.0]
    assert s.stamp == pytest.approx(1.234, abs=1e-9)


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda m: setattr(m, "name", ["base", "wrist"]), "do not match the expected joints"),
        (lambda m: setattr(m, "position", [1.0]), "position has length 1, expected 2"),
        (lambda m: setattr(m, "velocity", [0.0, float("nan")]), "velocity holds NaN/Inf"),
        (lambda m: setattr(m, "effort", [0.0, float("inf")]), "effort holds NaN/Inf"),
    ],
)
def test_malformed_joint_states_are_refused(mutate, match):
    msg = js(3)
    mutate(msg)
    with pytest.raises(MalformedMessageError, match=match):
        conversions.read_joint_state(msg, NAMES)


def test_labelled_array_round_trip_and_layout():
    msg = conversions.make_array(["tau1", "tau2"], [1.5, -2.5], 0.25)
    assert msg.layout.dim[0].label == "tau1,tau2,stamp"
    assert msg.layout.dim[0].size == 3 and msg.layout.dim[0].stride == 3
    back = deserialize_message(serialize_message(msg), Float64MultiArray)
    values, stamp = conversions.read_array(back, ["tau1", "tau2"])
    assert values.tolist() == [1.5, -2.5] and stamp == 0.25


def test_labelled_array_refuses_wrong_labels_sizes_and_nan():
    msg = conversions.make_array(["a", "b"], [1.0, 2.0], 0.0)
    with pytest.raises(MalformedMessageError, match=r"labels .* do not match"):
        conversions.read_array(msg, ["a", "c"])
    msg.data = [1.0, 2.0]
    with pytest.raises(MalformedMessageError, match="has size 3, 2 data"):
        conversions.read_array(msg, ["a", "b"])
    msg = conversions.make_array(["a", "b"], [1.0, float("nan")], 0.0)
    with pytest.raises(MalformedMessageError, match="NaN/Inf"):
        conversions.read_array(msg, ["a", "b"])
    with pytest.raises(MalformedMessageError, match="3 values for 2 labels"):
        conversions.make_array(["a", "b"], [1.0, 2.0, 3.0], 0.0)


def test_batch_decode_equals_rclpy_including_fallback(rng):
    msgs = [js(k, rng) for k in range(50)]
    odd = conversions.make_joint_state(NAMES, [1.0, 2.0], [3.0, 4.0], [], 0.5)  # empty effort: other layout
    msgs.insert(17, odd)
    # the suite's own bytes (zero padding, what the nodes publish and the bag holds); rclpy leaves the
    # padding after the strings uninitialized, and a message whose bytes before the arrays differ from the
    # first one's is decoded by rclpy instead (correct, slower): the fallback count would be garbage-driven
    raws = [serialize_message(m) if i == 17 else conversions.joint_state_cdr(
        NAMES, m.position, m.velocity, m.effort, conversions.stamp_to_sec(m.header.stamp)) for i, m in enumerate(msgs)]
    batch = decode_joint_states(raws)
    ref = [deserialize_message(r, JointState) for r in raws]
    assert batch.names == NAMES and batch.fallback == 1
    assert np.array_equal(batch.position, [m.position for m in ref])
    assert np.array_equal(batch.velocity, [m.velocity for m in ref])
    assert np.array_equal(batch.effort[17], [0.0, 0.0])
    assert np.array_equal(np.delete(batch.effort, 17, 0), [m.effort for i, m in enumerate(ref) if i != 17])
    assert np.array_equal(batch.stamp, [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in ref])


def test_batch_decode_arrays_equals_rclpy(rng):
    vals = rng.normal(size=(40, 5))
    raws = [serialize_message(conversions.make_array([f"x{i}" for i in range(5)], v, 0.002 * k))
            for k, v in enumerate(vals)]
    batch = decode_arrays(raws)
    assert batch.labels == tuple(f"x{i}" for i in range(5))
    assert np.array_equal(batch.values, vals)
    assert np.array_equal(batch.stamp, 0.002 * np.arange(40))
    other = serialize_message(conversions.make_array(["y"] * 5, vals[0], 1.0))
    with pytest.raises(MalformedMessageError, match="other labels"):
        decode_arrays([*raws, other])


def _write_bag(path: Path, n: int) -> list[bytes]:
    raws = []
    spec = {topics.JOINT_STATES: (topics.JOINT_STATE_TYPE, qos.sensor_profile()),
            topics.JOINT_COMMANDS: (topics.ARRAY_TYPE, qos.reliable_profile())}
    with bags.BagWriter(path, spec) as w:
        for k in range(n):
            a = serialize_message(js(k))
            b = serialize_message(conversions.make_array(list(NAMES), [k, -k], k * 0.002))
            w.write(topics.JOINT_STATES, k * 2_000_000, a)
            w.write(topics.JOINT_COMMANDS, k * 2_000_000 + 1, b)
            raws += [a, b]
    return raws


def test_bag_reads_back_with_rosbags_and_mcap_ros2_with_jazzy_hashes_and_qos(tmp_path):
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader

    bag = tmp_path / "b"
    raws = _write_bag(bag, 300)
    with AnyReader([bag]) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        first = next(r.messages())
        msg = r.deserialize(first[2], first[0].msgtype)
    assert counts == {topics.JOINT_STATES: 300, topics.JOINT_COMMANDS: 300}
    assert list(msg.name) == list(NAMES)
    third_party = {}
    for m in read_ros2_messages(str(bags.mcap_file(bag))):
        third_party[m.channel.topic] = third_party.get(m.channel.topic, 0) + 1
    assert third_party == counts
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    by_topic = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["topics_with_message_count"]}
    for topic, msgtype in ((topics.JOINT_STATES, "sensor_msgs/msg/JointState"),
                           (topics.JOINT_COMMANDS, "std_msgs/msg/Float64MultiArray")):
        pkg, _, name = msgtype.split("/")
        desc = json.loads((Path(sys.prefix) / "share" / pkg / "msg" / f"{name}.json").read_text())
        want = desc["type_hashes"][0]["hash_string"]
        assert by_topic[topic]["type_description_hash"] == want  # the Jazzy wheel's own hash
    assert by_topic[topics.JOINT_STATES]["offered_qos_profiles"][0]["reliability"] == "best_effort"
    assert by_topic[topics.JOINT_COMMANDS]["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert [m.data for m in bags.iter_raw(bag)] == raws
    # counts of every topic from the metadata, also of topics not read; they match the third-party count
    seen: dict[str, int] = {}
    only_states = list(bags.iter_raw(bag, [topics.JOINT_STATES], counts=seen))
    assert seen == third_party and len(only_states) == 300
    rec = bags.read_raw(bag, [topics.JOINT_COMMANDS])
    assert rec.complete and rec.bag_counts == third_party and len(rec.messages) == 300


def test_writer_refuses_existing_directory_and_unknown_topic(tmp_path):
    bag = tmp_path / "b"
    _write_bag(bag, 2)
    with pytest.raises(BagError, match="exists already"):
        bags.BagWriter(bag, {})
    w = bags.BagWriter(tmp_path / "c", {}).open()
    with pytest.raises(BagError, match="was not registered"):
        w.write("/nope", 0, b"")
    w.close()


def test_truncated_bag_is_a_clear_error_and_recovers_complete_chunks(tmp_path):
    bag = tmp_path / "full"
    raws = _write_bag(bag, 15000)  # ~3.3 MB: rosbags closes a chunk every 1 MiB
    data = bags.mcap_file(bag).read_bytes()
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "cut.mcap").write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError, match="truncated or corrupted"):
        list(bags.iter_raw(cut))
    rec = bags.read_raw(cut, recover=True)
    assert not rec.complete and "truncated" in rec.error and rec.bag_counts == {}  # no metadata to count from
    got = [m.data for m in rec.messages]
    # every recovered message is exactly the written one, in order, from the start
    assert 0 < len(got) < len(raws) and got == raws[: len(got)]
    # roughly the half that lies in complete chunks (chunks are ~1 MiB of the ~2.4 MiB file)
    assert len(got) >= len(raws) // 4


def test_not_an_mcap_file_is_refused(tmp_path):
    d = tmp_path / "junk"
    d.mkdir()
    (d / "junk.mcap").write_bytes(b"hello, not a bag at all" * 10)
    with pytest.raises(BagError, match=r"not an MCAP file|truncated or corrupted"):
        bags.read_raw(d, recover=True)
    with pytest.raises(BagError, match="bag not found"):
        bags.read_raw(tmp_path / "missing")
