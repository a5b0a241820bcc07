"""``lipschitz-ctl bag info``: counts, rates, gaps and spans of bags written by rosbags (a third-party writer).

Every number is asserted against what the test wrote: the message count per
topic, the mean rate (count - 1) / span, the first/last receive times, the
gaps (interval > K x median period) with their start and length.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lipschitz_ctl.baginfo import bag_info, topic_timing
from lipschitz_ctl.cli import main
from lipschitz_ctl.errors import BagError, ConfigError

T0 = 1_700_000_000_000_000_000  # ns


def write_bag(path: Path, stamps: dict[str, list[int]]) -> None:
    """One std_msgs/Float64MultiArray (no labels) per stamp and topic, with rosbags' writer."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    Arr, Lay = store.types["std_msgs/msg/Float64MultiArray"], store.types["std_msgs/msg/MultiArrayLayout"]
    msgtype = "std_msgs/msg/Float64MultiArray"
    events = sorted((t, topic) for topic, ts in stamps.items() for t in ts)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {topic: w.add_connection(topic, msgtype, typestore=store) for topic in stamps}
        for i, (t, topic) in enumerate(events):
            msg = Arr(layout=Lay(dim=[], data_offset=0), data=np.array([float(i), 2.0]))
            w.write(conns[topic], t, store.serialize_cdr(msg, msgtype))


@pytest.fixture
def gappy(tmp_path: Path) -> tuple[Path, dict[str, list[int]]]:
    # /fast: 100 Hz for 2 s with samples 50..59 missing (one 0.11-s interval); /slow: 10 Hz, 21 messages
    fast = [T0 + k * 10_000_000 for k in range(200) if not 50 <= k < 60]
    slow = [T0 + 3_000_000 + k * 100_000_000 for k in range(21)]
    stamps = {"/fast": fast, "/slow": slow, "/empty": []}
    bag = tmp_path / "gappy"
    write_bag(bag, stamps)
    return bag, stamps


def test_counts_rates_spans_and_gaps_are_what_was_written(gappy):
    bag, stamps = gappy
    slow_last = stamps["/slow"][-1]
    info = bag_info(bag, gap_factor=3.0)
    assert info["complete"] is True
    assert set(info["topics"]) == {"/fast", "/slow", "/empty"}
    assert info["messages"] == len(stamps["/fast"]) + len(stamps["/slow"]) == 211
    fast, slow, empty = (info["topics"][t] for t in ("/fast", "/slow", "/empty"))
    assert fast["type"] == slow["type"] == empty["type"] == "std_msgs/msg/Float64MultiArray"
    assert (fast["count"], slow["count"], empty["count"]) == (190, 21, 0)
    assert fast["first_s"] == pytest.approx(T0 * 1e-9) and fast["last_s"] == pytest.approx((T0 + 1_990_000_000) * 1e-9)
    assert fast["span_s"] == pytest.approx(1.99, rel=1e-12)
    assert fast["rate_hz"] == pytest.approx(189 / 1.99, rel=1e-12)
    assert fast["median_period_s"] == pytest.approx(0.01, rel=1e-12)
    assert fast["gaps"] == 1 and fast["largest_gap_s"] == pytest.approx(0.11, rel=1e-12)
    assert fast["gap_list"] == [{"start_s": pytest.approx((T0 + 490_000_000) * 1e-9),
                                 "length_s": pytest.approx(0.11, rel=1e-12)}]
    assert slow["rate_hz"] == pytest.approx(10.0, rel=1e-12) and slow["gaps"] == 0
    assert info["duration_s"] == pytest.approx((slow_last - T0) * 1e-9, rel=1e-12)  # first /fast to last /slow
    # a gap factor above 11 no longer counts the 0.11-s interval
    assert bag_info(bag, gap_factor=12.0)["topics"]["/fast"]["gaps"] == 0


def test_cli_json_and_table(gappy, capsys):
    bag, _ = gappy
    assert main(["bag", "info", str(bag), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["topics"]["/fast"]["count"] == 190 and info["topics"]["/fast"]["gaps"] == 1
    assert main(["bag", "info", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "/fast" in out and "190" in out and "std_msgs/msg/Float64MultiArray" in out


def test_truncated_bag_needs_recover_and_then_counts_the_complete_chunks(gappy, tmp_path, capsys):
    bag, _ = gappy
    mcap = next(bag.glob("*.mcap"))
    cut = tmp_path / "cut"
    cut.mkdir()
    data = mcap.read_bytes()
    (cut / mcap.name).write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(BagError, match="truncated or corrupted"):
        bag_info(cut)
    assert main(["bag", "info", str(cut)]) == 2
    assert "--recover" in capsys.readouterr().err
    info = bag_info(cut, recover=True)
    assert info["complete"] is False and "truncated" in info["recovery_error"]
    assert info["messages"] <= 211  # whatever was in complete chunks, in time order
    for t in info["topics"].values():
        assert t["non_monotonic"] == 0


def test_bad_gap_factor_and_missing_bag(tmp_path):
    with pytest.raises(ConfigError, match=r"--gap-factor must be a finite number > 1, got 1\.0"):
        topic_timing([1, 2, 3], gap_factor=1.0)
    with pytest.raises(BagError, match="bag not found"):
        bag_info(tmp_path / "nope")
