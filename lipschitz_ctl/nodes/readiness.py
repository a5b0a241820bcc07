"""Start-up handshake: every node reports which publishers its inputs are matched with.

The plant must not publish its first sample before every consumer it names (``start_nodes``) can
receive everything it needs: the plant's own topics, the other nodes' outputs, ``/clock`` in
lockstep. The plant can only see its *own* matches; a consumer whose subscription to another
node's topic is not yet matched (discovery takes seconds on a loaded machine, and a killed graph's
participants linger in the graph for their lease) would lose that topic's first messages. So each
node reports, on the latched topic :data:`msg_utils.topics.MATCHES`, the topics it publishes and
the number of publishers each of its input subscriptions is matched with; the plant starts once
every named node is matched, on each of its inputs, with every publisher of that topic among the
named nodes and the plant itself (:meth:`lipschitz_ctl.nodes.plant.PlantNode.graph_ready`) — a
count the reports determine, whatever the plant's own view of the graph (which may lag, or still
hold a killed graph's participants). Reports are re-sent whenever a count changes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from msg_utils.qos import latched_profile
from msg_utils.topics import MATCHES, TOPIC_TYPES

#: Period of the check of the node's own subscriptions [s] (steady clock).
CHECK_PERIOD_S = 0.02
#: ... while the node's per-tick inputs are flowing (a run is on; nobody waits for a handshake, and
#: the check costs ~60 µs with its graph queries: 1.4 % of a core for five nodes at 50 Hz, measured).
#: Within one such period of the inputs stopping (a plant restart) the fast checks resume — well
#: before a restarted plant process can wait for the reports.
RUNNING_CHECK_PERIOD_S = 0.25
#: A report is also re-sent this often when nothing changed [s]: the latched copy alone was measured to
#: miss a plant in another network namespace (2 of 3 runs) — a repeat costs nothing.
REPEAT_S = 0.5


class MatchReporter:
    """Publishes ``node``'s matched-publisher count of every input topic whenever one changes.

    ``running`` (optional) tells whether the node's per-tick inputs are flowing; while they are, the
    check runs every :data:`RUNNING_CHECK_PERIOD_S` instead of every :data:`CHECK_PERIOD_S`.
    """

    def __init__(self, node: Any, running: Callable[[], bool] | None = None) -> None:
        from diagnostic_msgs.msg import DiagnosticStatus
        from rclpy.clock import Clock, ClockType

        self.node = node
        self.pub = node.create_publisher(DiagnosticStatus, MATCHES, latched_profile())
        self.last: dict[str, int] | None = None
        self._sent_at = -1e9
        self.running = running
        self.checks = 0
        self._slow = False
        self.timer = node.create_timer(CHECK_PERIOD_S, self.check, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def counts(self) -> dict[str, int]:
        """``{"sub <topic>": matched publishers, "pub <topic>": 1}`` over the suite's topics."""
        out: dict[str, int] = {}
        for sub in self.node.subscriptions:
            topic = sub.topic_name
            if topic in TOPIC_TYPES:
                key = f"sub {topic}"
                out[key] = max(out.get(key, 0), sub.get_publisher_count())
        for pub in self.node.publishers:
            if pub.topic_name in TOPIC_TYPES:
                out[f"pub {pub.topic_name}"] = 1
        return out

    def check(self) -> None:
        import time

        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

        self.checks += 1
        if self.running is not None:
            slow = bool(self.running())
            if slow != self._slow:
                self._slow = slow
                self.timer.timer_period_ns = int(1e9 * (RUNNING_CHECK_PERIOD_S if slow else CHECK_PERIOD_S))
        now = self.counts()
        t = time.monotonic()
        if now == self.last and t - self._sent_at < REPEAT_S:
            return
        self.last = now
        self._sent_at = t
        msg = DiagnosticStatus(name=self.node.get_name(), hardware_id="matches")
        msg.values = [KeyValue(key=t, value=str(n)) for t, n in sorted(now.items())]
        self.pub.publish(msg)

    def stop(self) -> None:
        """No more checks (the run started; the last report stays latched)."""
        self.timer.cancel()


@dataclass(frozen=True)
class Report:
    """What one node reported: the topics it publishes and its inputs' matched publisher counts."""

    node: str
    publishes: frozenset[str]
    matched: dict[str, int]


def parse(msg: Any) -> Report:
    """The :class:`Report` of a :class:`MatchReporter` message."""
    pubs = {kv.key[4:] for kv in msg.values if kv.key.startswith("pub ")}
    subs = {kv.key[4:]: int(kv.value) for kv in msg.values if kv.key.startswith("sub ")}
    return Report(str(msg.name), frozenset(pubs), subs)


def unmatched(named: list[str], reports: dict[str, Report], own: set[str]) -> str:
    """Why the named nodes cannot all receive their inputs yet ("" when they can).

    ``own``: the topics the asking node (the plant) publishes itself.
    """
    for name in named:
        if name not in reports:
            return f"{name} has not reported its inputs' matches yet"
    for name in named:
        for topic, n in reports[name].matched.items():
            need = sum(1 for m in named if m != name and topic in reports[m].publishes) + (topic in own)
            if n < need:
                return f"{name} is matched with {n} of the {need} publishers of {topic}"
    return ""
