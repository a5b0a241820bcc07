"""In-process delivery between the nodes of the harness: what they compute from a sample goes on without DDS.

rclpy has no intra-process communication: a message one node of the process publishes to another
crosses DDS (a write into the reader's history, an event to the executor, a take, a Python call).
That round trip, not the callbacks, is most of what separates the in-process loop from a plain
function call: a prototype that passed every per-tick message in-process ran the lockstep loop at
1.5-2x the rate, but it never handed control back to the executor during a run (no timers, no
other process's messages) and was not taken.

:class:`IntraProcessDelivery` keeps one DDS hop per sample and removes the others. Every sample
still reaches the consumers over DDS (``/joint_states``: the executor takes it, so timers, the
start-up handshake and other processes' messages run between samples as before). What the nodes
publish *in reaction* — the estimate, the observer's state, the command — is handed to the
in-process subscribers of that topic directly, **run to completion**: a delivery is queued and made
when the callback that published it has returned (the executor's own order, one callback at a
time, never one node's callback inside another's), before the executor takes its next event.

Rules, per publication of a served topic:

* sent over DDS as before (and not delivered in-process) whenever the publisher is matched with more
  subscriptions than the in-process ones served (another process's subscriber, a recorder over
  DDS): their readers then get it from DDS, the in-process subscribers too — exactly today's path;
* sent over DDS as well while a served subscriber's node is not in the executor (the harness stops a
  node by removing it: its messages then queue in its reader as before);
* otherwise delivered in-process to every served subscription (the same bytes DDS would deliver:
  only raw subscriptions are served, and only publications that are CDR bytes; anything else goes
  over DDS).

Nothing is served that the plant publishes (the sample is the per-tick DDS hop; serving it would
run a lockstep run inside one callback). Messages from other processes (an intruder's commands, a
flood of joint states) arrive over DDS at the same subscriptions and go through the same callbacks.
A subscriber discovered less than a graph update ago may miss a message or two when the switch to
DDS is made, as it would have if it had been discovered that much later.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from ..errors import ConfigError

__all__ = ["SERVED_TOPICS", "IntraProcessDelivery"]

#: The topics the in-process nodes publish in reaction to a sample (never ``/joint_states``).
SERVED_TOPICS = ("/estimator/estimate", "/observer/state", "/joint_commands")


class IntraProcessDelivery:
    """Delivers the served topics between the attached nodes in-process (module docstring).

    Parameters
    ----------
    topics
        Topics to serve (a subset of :data:`SERVED_TOPICS`).
    """

    def __init__(self, topics: Sequence[str] = SERVED_TOPICS) -> None:
        bad = sorted(set(topics) - set(SERVED_TOPICS))
        if bad:
            raise ConfigError(f"in-process delivery serves only {list(SERVED_TOPICS)}, not {bad}")
        self.topics = frozenset(topics)
        self._queue: deque[tuple[Callable[[Any], None], Any]] = deque()
        self._depth = 0
        self._entries: dict[Any, Callable[[Any], None]] = {}  # subscription -> its own callback
        #: topic -> served (subscription, its callback, its node)
        self._local: dict[str, list[tuple[Any, Callable[[Any], None], Any]]] = {}
        self._retired: list[Any] = []  # destroyed subscriptions, with their entry wrappers
        self._pubs: list[Any] = []
        self._nodes: list[Any] = []
        self._executor: Any = None
        #: Messages handed to an in-process subscriber, per topic.
        self.delivered: dict[str, int] = {}
        #: Publications of a served topic sent over DDS instead (a subscriber outside the served ones).
        self.sent_over_dds: dict[str, int] = {}

    # ---------------------------------------------------------------------------------- wiring
    def attach(self, nodes: Iterable[Any]) -> None:
        """Serve the publishers of ``nodes`` on the served topics to the raw subscriptions of ``nodes``
        on them (also those created later; a destroyed one is no longer served); every subscription
        callback of ``nodes`` becomes an entry point that makes the queued deliveries when it returns.
        Publishers created after this are not served (they publish over DDS)."""
        nodes = list(nodes)
        for node in nodes:
            for sub in list(node.subscriptions):
                self._add_subscription(sub, node)
            create, destroy = node.create_subscription, node.destroy_subscription

            def create_subscription(*args: Any, _create: Any = create, _node: Any = node, **kwargs: Any) -> Any:
                sub = _create(*args, **kwargs)
                self._add_subscription(sub, _node)
                return sub

            def destroy_subscription(sub: Any, _destroy: Any = destroy) -> Any:
                self._remove_subscription(sub)
                return _destroy(sub)

            node.create_subscription = create_subscription
            node.destroy_subscription = destroy_subscription
            self._nodes.append(node)
        for node in nodes:
            for pub in list(node.publishers):
                if pub.topic_name in self.topics and "publish" not in pub.__dict__:
                    self._serve(pub)

    def bind_executor(self, executor: Any) -> None:
        """Deliver in-process only while every served subscriber's node is in ``executor`` (a node removed
        from it — the harness's way to stop a node — gets its messages from DDS again, queued as before)."""
        self._executor = executor

    def _all_spinning(self, local: list[tuple[Any, Any, Any]]) -> bool:
        if self._executor is None:
            return True
        nodes = self._executor.get_nodes()
        return all(node in nodes for _sub, _cb, node in local)

    def detach(self) -> None:
        """Make the queued deliveries, then restore every wrapped callback, publisher and node method
        (idempotent)."""
        self._drain()
        for sub, inner in self._entries.items():
            sub.callback = inner
        for pub in self._pubs:
            pub.__dict__.pop("publish", None)
        for node in self._nodes:
            node.__dict__.pop("create_subscription", None)
            node.__dict__.pop("destroy_subscription", None)
        self._entries.clear()
        self._retired.clear()
        self._pubs.clear()
        self._nodes.clear()
        self._local.clear()

    def _add_subscription(self, sub: Any, node: Any) -> None:
        if sub in self._entries:
            return
        inner = sub.callback
        self._entries[sub] = inner
        sub.callback = self._entry(inner)
        if sub.topic_name in self.topics and getattr(sub, "raw", False):
            self._local.setdefault(sub.topic_name, []).append((sub, inner, node))

    def _remove_subscription(self, sub: Any) -> None:
        # The subscription keeps its entry wrapper: a node may destroy a subscription from inside its own
        # callback, and the executor's call of that wrapper must not lose the wrapper's last reference.
        self._entries.pop(sub, None)
        self._retired.append(sub)
        served = self._local.get(sub.topic_name)
        if served is not None:
            served[:] = [entry for entry in served if entry[0] is not sub]

    def _serve(self, pub: Any) -> None:
        topic = pub.topic_name
        send = pub.publish
        matched = pub.get_subscription_count  # rclpy's own count (before a recorder tap adds to it)
        local = self._local.setdefault(topic, [])
        queue = self._queue
        self.delivered[topic] = 0
        self.sent_over_dds[topic] = 0

        def publish(msg: Any) -> None:
            served = len(local)
            if not served or type(msg) is not bytes or matched() > served or not self._all_spinning(local):
                self.sent_over_dds[topic] += 1
                send(msg)
                return
            for _sub, cb, _node in local:
                queue.append((cb, msg))
            self.delivered[topic] += served
            if self._depth == 0:  # published outside a callback (a timer, a caller): deliver now
                self._drain()

        pub.publish = publish
        self._pubs.append(pub)

    # ------------------------------------------------------------------------------- delivery
    def _entry(self, inner: Callable[[Any], None]) -> Callable[[Any], None]:
        def callback(msg: Any) -> None:
            self._depth += 1
            try:
                inner(msg)
            finally:
                self._depth -= 1
            if self._depth == 0:
                self._drain()

        return callback

    def _drain(self) -> None:
        """Make the queued deliveries in order, each run to completion (and what they queue, after them)."""
        queue = self._queue
        self._depth += 1
        try:
            while queue:
                cb, msg = queue.popleft()
                cb(msg)
        finally:
            self._depth -= 1

    @property
    def queued(self) -> int:
        """Deliveries not made yet (0 between executor callbacks)."""
        return len(self._queue)
