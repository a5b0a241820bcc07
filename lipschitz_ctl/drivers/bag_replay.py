"""``BagReplayDriver``: joint states played back from a recorded bag, one per ``read()``.

Lets the estimator and observer run offline over a recorded run exactly as
they ran live: the replay feeds them the same messages. ``write()`` is
accepted (and saturated) but cannot change the recording; the efforts that
were applied live are in the recorded joint states.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from msg_utils import bags
from msg_utils.batch_decode import MessageBlock, decode_joint_states
from msg_utils.conversions import JointSample, read_array_any
from msg_utils.errors import MalformedMessageError
from msg_utils.topics import GROUND_TRUTH, JOINT_STATES

from ..errors import BagError, DriverError
from .base import FloatArray, JointLimits, JointReading, LifecycleDriver


@dataclass
class JointStateArrays:
    """A bag's joint states in time order, joints in the expected order: stamps (N,), arrays (N, n)."""

    stamp: FloatArray
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray


def joint_state_arrays(bag: Path | str, messages: Sequence[bags.RawMessage] | bags.TopicMessages | None,
                       joint_names: Sequence[str]) -> JointStateArrays:
    """Decode every ``/joint_states`` message of ``messages`` in one batch, sorted by stamp (stable).

    ``messages``: the bag's messages (the ``/joint_states`` ones are used), or the
    ``/joint_states`` of :func:`msg_utils.bags.read_topics` (None: there were none).

    Raises
    ------
    BagError
        No joint states, undecodable ones, or joints other than ``joint_names``.
    """
    if isinstance(messages, bags.TopicMessages):
        states: MessageBlock | list[bytes] = messages.block
    else:
        states = [m.data for m in messages or () if m.topic == JOINT_STATES]
    if not len(states):
        raise BagError(f"bag {bag} holds no {JOINT_STATES} messages")
    try:
        batch = decode_joint_states(states)
    except MalformedMessageError as exc:
        raise BagError(f"bag {bag}: {JOINT_STATES} cannot be decoded ({exc})") from exc
    if set(batch.names) != set(joint_names):
        raise BagError(f"bag {bag} records joints {list(batch.names)}, expected {list(joint_names)}")
    order = np.array([batch.names.index(n) for n in joint_names], dtype=np.intp)
    idx = np.argsort(batch.stamp, kind="stable")
    rows = np.ix_(idx, order)
    return JointStateArrays(batch.stamp[idx], batch.position[rows], batch.velocity[rows], batch.effort[rows])


class BagReplayDriver(LifecycleDriver):
    """Play ``/joint_states`` (and the matching ``/plant/ground_truth``) from a bag.

    Parameters
    ----------
    bag
        Bag directory (or its ``.mcap``).
    joint_names
        Expected joints, in the order ``read()`` returns them.
    dt
        Nominal period of the recording [s].
    recover
        Read a truncated bag's complete chunks instead of failing.
    messages
        The bag's messages if already read (the bag is then not read again).
    with_truth
        Also load ``/plant/ground_truth`` into ``JointReading.truth``.
    """

    def __init__(
        self,
        bag: Path | str,
        joint_names: Sequence[str],
        *,
        dt: float,
        effort_limits: Sequence[float] | None = None,
        recover: bool = False,
        messages: Sequence[bags.RawMessage] | None = None,
        with_truth: bool = True,
    ) -> None:
        n = len(joint_names)
        eff = np.full(n, np.inf) if effort_limits is None else np.asarray(effort_limits, dtype=float)
        super().__init__(joint_names, JointLimits(eff, np.full(n, np.inf)), dt)
        self.bag = Path(bag)
        self.recover = recover
        self._messages = list(messages) if messages is not None else None
        self.with_truth = with_truth
        self.samples: list[JointSample] = []
        self.batch: Any = None
        self.truth: dict[float, dict[str, float]] = {}
        self.skipped = 0
        self.complete = True
        self._i = 0

    def _on_configure(self) -> None:
        from rclpy.serialization import deserialize_message
        from std_msgs.msg import Float64MultiArray

        if self._messages is not None:
            messages, self.complete = self._messages, True
        else:
            rec = bags.read_raw(self.bag, [JOINT_STATES, GROUND_TRUTH], recover=self.recover)
            messages, self.complete = rec.messages, rec.complete
        js = joint_state_arrays(self.bag, messages, self.joint_names)
        self.batch = js
        self.samples = [
            JointSample(self.joint_names, js.position[i], js.velocity[i], js.effort[i], float(js.stamp[i]))
            for i in range(js.stamp.size)
        ]
        for m in messages:
            if not self.with_truth or m.topic != GROUND_TRUTH:
                continue
            try:
                labels, values, stamp = read_array_any(deserialize_message(m.data, Float64MultiArray))
            except MalformedMessageError:
                self.skipped += 1
                continue
            self.truth[stamp] = dict(zip(labels, values.tolist()))
        self._i = 0

    @property
    def remaining(self) -> int:
        """Joint states not read yet."""
        return len(self.samples) - self._i

    def _on_read(self) -> JointReading:
        if self._i >= len(self.samples):
            raise DriverError(f"bag {self.bag} exhausted after {len(self.samples)} joint states")
        s = self.samples[self._i]
        self._i += 1
        return JointReading(s.stamp, s.position, s.velocity, s.effort, dict(self.truth.get(s.stamp, {})))

    def _on_write(self, applied: FloatArray) -> None:
        """Nothing to drive: the recording already holds what was applied."""
