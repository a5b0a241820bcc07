"""Bag comparisons shared by the recorder tests (not a test module)."""

from __future__ import annotations

from pathlib import Path

from msg_utils import bags

#: The per-tick topics of a Megatorque run (deterministic bytes in lockstep).
TICK_TOPICS = ("/joint_states", "/joint_commands", "/estimator/estimate", "/observer/state",
               "/plant/ground_truth", "/clock")


def assert_same_tick_messages(bag_a: Path, bag_b: Path, published: dict[str, int]) -> list[bags.RawMessage]:
    """Both bags hold every per-tick message published, with the same bytes in the same order; returns
    ``bag_a``'s per-tick messages."""
    msgs_a = bags.read_raw(bag_a, list(TICK_TOPICS)).messages
    msgs_b = bags.read_raw(bag_b, list(TICK_TOPICS)).messages
    for topic in TICK_TOPICS:
        a = [m.data for m in msgs_a if m.topic == topic]
        b = [m.data for m in msgs_b if m.topic == topic]
        assert len(a) == len(b) == published[topic], topic
        assert a == b, f"{topic}: {sum(x != y for x, y in zip(a, b))} of {len(a)} messages differ"
    return msgs_a
