"""Was the effort the drive applied the controller's own command? (For adaptation laws that assume so.)

The adaptation (5.93) of the Megatorque's estimator assumes the control law (5.79) acts on the
arm. Whenever the plant applied something else over a period — the watchdog's hold, its ramp to
zero, the soft restart's blend, the overspeed guard's cut — the loop was open and adapting
integrates errors the law never saw. During a NaN flood the estimate went from d̂₀ = −6 to −52 and
f̂_c from +0.75 to −3.8 that way (docs/decisions.md).

:class:`ClosedLoopJudge` decides it from what the estimator node can see: the commands the
controller published (``/joint_commands``, stamped with the sample they answer) and the effort
each joint state reports as applied over the period before it. Sample k (stamp s_k) is
*closed-loop* iff its applied effort equals, bit for bit, a command stamped in
(m, s_k − period], m the stamp of the command matched last: a fresh command or a late one. A
held command (the one matched before), the ramp, zero, the soft restart's blend and the
overspeed guard's cut are open. (Counting holds of up to two periods as closed, since commands
two periods late still track, let the NaN flood's holds corrupt θ̂ again in 2 of 5 runs under
load: d̂₀ to −64, peak |e₁| 1.0–1.2 rad; with holds open, 0 of 6: docs/decisions.md.)
The judgment needs the commands up to s_k − period; commands from one publisher arrive in order,
so once any command stamped ≥ s_k − period has arrived the evidence is complete. Until then the
sample waits (bounded) and :attr:`closed` is the verdict of the newest judged sample: with every
command applied the verdict is closed whatever the order of arrival (a lockstep run stays
bit-identical to the offline loop); after a fault the freeze can start a few samples late, and
while no command comes at all (a dead controller) nothing is judged: the estimator's own rule on
zero effort takes over.

Pure, explicit stamps; no ROS.
"""

from __future__ import annotations

from collections import OrderedDict, deque
from collections.abc import Callable, Sequence

import numpy as np

from ..errors import ConfigError

__all__ = ["ClosedLoopJudge"]


def _ns(stamp: float) -> int:
    """A wire stamp (integral nanoseconds as float seconds) as integer nanoseconds."""
    return round(stamp * 1e9)


class ClosedLoopJudge:
    """Judges each sample's applied effort against the published commands (module docstring).

    Parameters
    ----------
    period
        The sampling period [s] (the command answering sample k−1 is stamped s_k − period).
    joint
        Index of the joint whose effort is compared (the one the adaptation's law drives).
    capacity
        Commands kept and samples waiting for their evidence (oldest dropped beyond it).
    on_judged
        Called with ``(stamp, closed)`` for every sample as it is judged (possibly later than it came).
    """

    def __init__(self, period: float, *, joint: int = 0, capacity: int = 256,
                 on_judged: Callable[[float, bool], None] | None = None) -> None:
        if not period > 0:
            raise ConfigError(f"closed-loop judge period must be > 0, got {period!r}")
        if joint < 0 or capacity < 2:
            raise ConfigError(f"closed-loop judge needs joint >= 0 and capacity >= 2, got {joint}, {capacity}")
        self.period_ns = round(period * 1e9)
        self.joint = joint
        self.capacity = capacity
        self.on_judged = on_judged
        self.open_samples = 0  # samples judged open
        self.unjudged = 0  # samples dropped from the queue before their evidence came
        self._commands: OrderedDict[int, float] = OrderedDict()
        self._pending: deque[tuple[int, float]] = deque()
        self.reset()

    def reset(self) -> None:
        """Forget every command and waiting sample (a new epoch of the experiment); verdict closed."""
        self.closed = True
        self._commands.clear()
        self._pending.clear()
        self._newest = -1  # newest command stamp [ns] (-1: none yet)
        self._matched: int | None = None  # stamp of the command matched last [ns]

    def command(self, stamp: float, values: Sequence[float] | np.ndarray) -> None:
        """The controller published ``values`` for the sample stamped ``stamp``."""
        ns = _ns(stamp)
        if ns <= self._newest:  # a duplicate or out of order: never a newer command
            return
        self._commands[ns] = float(values[self.joint])
        self._newest = ns
        while len(self._commands) > self.capacity:
            self._commands.popitem(last=False)
        self._judge()

    def sample(self, stamp: float, effort: Sequence[float] | np.ndarray, *, first: bool = False) -> bool:
        """The joint state stamped ``stamp`` reports ``effort`` applied over the period before it;
        the verdict to use now (:attr:`closed`). ``first``: the epoch's first sample (no command
        preceded it: nothing to judge)."""
        if not first:
            self._pending.append((_ns(stamp), float(effort[self.joint])))
            if len(self._pending) > self.capacity:
                self._pending.popleft()
                self.unjudged += 1
            self._judge()
        return self.closed

    def _judge(self) -> None:
        while self._pending and self._newest >= self._pending[0][0] - self.period_ns:
            stamp, applied = self._pending.popleft()
            last = stamp - self.period_ns
            closed = False
            for c in reversed(self._commands):  # newest first
                if c > last:
                    continue
                if self._matched is not None and c <= self._matched:
                    break
                if self._commands[c] == applied:
                    closed = True
                    self._matched = c
                    break
            self.closed = closed
            if not closed:
                self.open_samples += 1
            if self.on_judged is not None:
                self.on_judged(stamp * 1e-9, self.closed)
