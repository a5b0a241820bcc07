"""Intra-process recording (``LoopOptions(recorder="inprocess")``, harness/intra_recorder.py).

The in-process recorder is fed by its process's publishers instead of subscribing over DDS. Its
bag must hold exactly what the subscribing recorder's holds (every per-tick message, same bytes,
same order), with log times the lockstep sim time; a publisher in another process is reported and
counted, not silently missed; a publisher created after the tap was attached is recorded; and a
failing write never reaches the publishing node.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from bag_checks import assert_same_tick_messages

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.errors import ConfigError
from lipschitz_ctl.harness import Loop, LoopOptions
from lipschitz_ctl.harness.intra_recorder import IntraProcessTap
from lipschitz_ctl.harness.ros_env import ros_context
from lipschitz_ctl.nodes.recorder import RecorderNode
from msg_utils import bags, conversions, topics


def _run(tmp: Path, recorder: str) -> tuple[Path, dict[str, int], dict[str, int]]:
    cfg = load_scenario_config("megatorque", overrides=["sim.t_final=1.0"])
    # two runs compared message by message: a lockstep timeout (the plant advancing on its watchdog)
    # in either would differ; at 10 s it means a dead node, not a loaded machine (0.5 s expired once)
    opts = LoopOptions(mode="lockstep", seconds=1.0, bag_dir=tmp, bag_name=recorder, recorder=recorder,
                       node_overrides={"plant": {"lockstep_timeout_s": 10.0}})
    with Loop("megatorque", cfg, opts) as loop:
        plant = loop.nodes["plant"]
        calls: list[int] = []
        plant.idle_hooks.append(lambda: calls.append(loop.nodes["recorder"].queued))
        loop.run()
        published = loop.published_counts()
        rec = loop.nodes["recorder"]
        if recorder == "inprocess":  # the queue is written after every handled command (before our hook)
            assert rec.flush_pending in plant.idle_hooks
            assert len(calls) == published["/joint_commands"] == 500 and set(calls) == {0}
        rec.close()
        assert rec.intra_process == (recorder == "inprocess") and rec.write_errors == 0
        assert loop.bag is not None
        return loop.bag, published, rec.counts


def test_intra_process_bag_equals_the_subscribing_recorders_bag(tmp_path):
    bag_i, pub_i, counts_i = _run(tmp_path, "inprocess")
    bag_d, pub_d, counts_d = _run(tmp_path, "dds")
    assert pub_i["/joint_states"] == pub_d["/joint_states"] == 500
    # intra-process: exactly what was published, every topic (the DDS recorder misses nothing either)
    assert {t: counts_i[t] for t in pub_i} == pub_i
    assert all(counts_d[t] == n for t, n in pub_d.items() if t != "/diagnostics")
    msgs_i = assert_same_tick_messages(bag_i, bag_d, pub_i)
    # log times: the sim time at publication, i.e. sample k and its command at k * 2 ms exactly
    for topic in ("/joint_states", "/clock", "/joint_commands"):
        logged = [m.timestamp_ns for m in msgs_i if m.topic == topic]
        assert logged == [2_000_000 * k for k in range(len(logged))], topic


def test_external_publishers_are_reported_and_later_publishers_recorded(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    from msg_utils.qos import topic_qos

    with ros_context() as ctx, ros_context() as other:
        rec = RecorderNode(context=ctx, intra_process=True, topics=[topics.JOINT_COMMANDS, topics.DIAGNOSTICS],
                           parameter_overrides=_params(tmp_path))
        from rclpy.node import Node
        from std_msgs.msg import Float64MultiArray

        local = Node("local_publisher", context=ctx)
        tap = IntraProcessTap(rec)
        tap.attach(local)
        late = local.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, topic_qos(topics.DIAGNOSTICS, "realtime"))
        cmd = local.create_publisher(Float64MultiArray, topics.JOINT_COMMANDS,
                                     topic_qos(topics.JOINT_COMMANDS, "realtime"))
        foreign = Node("foreign_publisher", context=other)
        f_pub = foreign.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, topic_qos(topics.DIAGNOSTICS, "realtime"))
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(rec)
        end = time.monotonic() + 20.0
        while rec.count_publishers(topics.DIAGNOSTICS) < 2 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        assert rec.check_external_publishers() == {topics.DIAGNOSTICS: 1}
        assert tap.local_publishers(topics.DIAGNOSTICS) == 1 and tap.local_publishers(topics.JOINT_COMMANDS) == 1
        for _ in range(3):
            late.publish(DiagnosticArray())
            f_pub.publish(DiagnosticArray())
        cmd.publish(conversions.array_cdr(("base", "elbow"), [1.0, 2.0], 0.002))
        assert rec.counts == {topics.JOINT_COMMANDS: 1, topics.DIAGNOSTICS: 3}  # the foreign 3 are not in the bag
        # a failing write (disk full) is counted; the publisher never sees it
        def full(*_a: object) -> None:
            raise OSError(28, "No space left on device")

        rec.writer.write = full  # type: ignore[method-assign]
        cmd.publish(conversions.array_cdr(("base", "elbow"), [3.0, 4.0], 0.004))
        late.publish(DiagnosticArray())
        rec.flush_pending()  # what the flush timer does
        assert rec.write_errors == 2 and rec.counts == {topics.JOINT_COMMANDS: 1, topics.DIAGNOSTICS: 3}
        del rec.writer.write
        tap.detach()
        assert "publish" not in cmd.__dict__ and "create_publisher" not in local.__dict__
        cmd.publish(conversions.array_cdr(("base", "elbow"), [5.0, 6.0], 0.006))
        assert rec.counts[topics.JOINT_COMMANDS] == 1  # detached: no longer recorded
        rec.close()
        ex.shutdown()
        for n in (local, foreign, rec):
            n.destroy_node()
    got = [(m.topic, m.data) for m in bags.read_raw(rec.path).messages]
    assert got.count((topics.JOINT_COMMANDS, conversions.array_cdr(("base", "elbow"), [1.0, 2.0], 0.002))) == 1
    assert len(got) == 4


def test_the_tap_needs_an_intra_process_recorder(tmp_path):
    with ros_context() as ctx:
        rec = RecorderNode(context=ctx, topics=[topics.JOINT_COMMANDS], parameter_overrides=_params(tmp_path))
        with pytest.raises(ConfigError, match=r"IntraProcessTap needs a RecorderNode\(intra_process=True\)"):
            IntraProcessTap(rec)
        rec.close()
        rec.destroy_node()


def _params(tmp_path: Path) -> list[object]:
    from rclpy.parameter import Parameter

    return [Parameter("bag_dir", value=str(tmp_path)), Parameter("bag_name", value=f"b{time.time_ns()}")]


def test_lazy_publishers_skip_topics_nobody_is_matched_on_and_the_tap_counts_as_a_subscriber(tmp_path):
    """Without a recorder nobody subscribes to /observer/state and /plant/ground_truth in the adaptive run
    (volatile topics: nothing is lost by not sending); the estimate feeds the controller. The observer
    still runs every tick (its log) and the loop is the offline one (test_ros_harness)."""
    cfg = load_scenario_config("megatorque", overrides=["sim.t_final=0.2"])
    for record in (False, True):
        opts = LoopOptions(mode="lockstep", seconds=0.2, bag_dir=tmp_path, bag_name=f"lazy{record}", record=record)
        with Loop("megatorque", cfg, opts) as loop:
            loop.run()
            n = loop.nodes
            ticks = n["plant"].ticks
            assert ticks == 100 and len(n["observer"].history) == ticks
            assert n["estimator"].published == ticks
            assert n["observer"].published == n["plant"].truth_published == (ticks if record else 0)
            if record:
                assert n["recorder"].counts["/observer/state"] == ticks
                assert n["observer"].pub.get_subscription_count() == 1  # the tap's recorder, no DDS reader
