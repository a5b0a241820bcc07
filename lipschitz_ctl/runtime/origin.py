"""The experiment's time origin: one t = 0 for every node, surviving node restarts.

The plant owns the experiment: when it starts it fixes the origin t₀ (the node
clock at its first sample; 0 in lockstep, where it owns the clock) and an
epoch id, and publishes both on a latched (transient-local) topic. Every
other node evaluates its references and schedules at ``t = stamp − t₀``, so a
node restarted mid-run resumes the experiment's reference instead of starting
a new one from its first sample. A new epoch (the plant itself restarted)
tells the nodes to reset their algorithms.
"""

from __future__ import annotations

import math
import uuid
from dataclasses import dataclass


def new_epoch(prefix: str) -> str:
    """A fresh epoch id, e.g. ``megatorque/4f1c0e9a``."""
    return f"{prefix}/{uuid.uuid4().hex[:12]}"


@dataclass(frozen=True)
class Origin:
    """t₀ [s, node clock] and the epoch it belongs to."""

    t0: float
    epoch: str


class OriginTracker:
    """What a consuming node knows of the origin; tells an epoch change apart from a repeat."""

    def __init__(self, *, lockstep: bool) -> None:
        self.lockstep = lockstep
        self.origin: Origin | None = Origin(0.0, "") if lockstep else None
        self.epochs = 0

    def update(self, t0: float, epoch: str) -> bool:
        """Take an origin message; return True if it starts a new epoch (the caller resets its algorithms)."""
        if not math.isfinite(t0):
            return False
        old = self.origin
        self.origin = Origin(0.0 if self.lockstep else float(t0), epoch)
        changed = old is not None and old.epoch != "" and old.epoch != epoch
        if old is None or old.epoch != epoch:
            self.epochs += 1
        return changed

    def time_of(self, stamp: float, dt: float) -> float | None:
        """Run time of ``stamp``, or None while the origin is unknown (real time before the first message).

        Lockstep: the stamp snapped to the grid k·dt (stamps are integral nanoseconds, so this
        recovers exactly the t_k = k·dt of the offline loop). Real time: ``stamp − t₀``.
        """
        o = self.origin
        if o is None:
            return None
        if self.lockstep:
            k = round(stamp / dt)
            return k * dt if abs(stamp - k * dt) < 1e-7 else stamp
        return stamp - o.t0
