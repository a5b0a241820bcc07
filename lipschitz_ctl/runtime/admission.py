"""Admission of stamped inputs: order, future and age bounds against the node clock, grid gaps.

Every per-tick input of the suite (joint states, observer states, estimates,
commands) carries the sampling stamp of the plant's tick it belongs to. A node
admits a stamp only if

* it is not further ahead of the node clock than ``future_tolerance`` (a
  stamp from the future, e.g. 10⁶ s ahead, is refused and — because a refused
  stamp never becomes the ordering's reference — cannot block the real
  samples that follow);
* it is not older than ``stale_after`` (real time only; 0 disables);
* it is later than the last admitted stamp (duplicates and out-of-order
  stamps are refused) and at least ``min_spacing`` after it (at most one
  sample per grid slot: a flood of well-formed messages cannot push more than
  the nominal rate through).

Admitted stamps are placed on the nominal grid of spacing ``period``; the
number of grid slots skipped since the previous admitted stamp is counted as
missing samples (a sequence gap: what a best-effort queue lost or the
publisher never sent).

The plant's own real-time stamps run up to ~2 ms ahead of the wall clock
(they are t₀ + k·dt on the physics grid, the timer fires at jittered
instants), so the tolerance must cover a few periods: the default 0.05 s is
25 periods at 500 Hz and still refuses anything a clock error or an attacker
would produce beyond that. Across machines the tolerance must also cover the
clock synchronisation error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ConfigError


@dataclass(frozen=True)
class AdmissionPolicy:
    """Bounds of one input stream (seconds)."""

    period: float
    future_tolerance: float = 0.05
    stale_after: float = 0.0
    min_spacing: float = 0.0

    def __post_init__(self) -> None:
        for name in ("period", "future_tolerance"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"admission {name} must be a finite number > 0, got {v!r}")
        for name in ("stale_after", "min_spacing"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"admission {name} must be a finite number >= 0, got {v!r}")
        if self.min_spacing >= self.period:
            raise ConfigError(f"admission min_spacing {self.min_spacing} must be < period {self.period}")


class InputGate:
    """Decides, stamp by stamp, whether one input stream's message is admitted.

    :meth:`admit` returns ``None`` (admitted, the stamp becomes the reference)
    or the reason of the refusal (``future``, ``stale``, ``duplicate``,
    ``out_of_order``, ``rate_limited``); :attr:`detail` then says why, with
    the numbers. A refusal changes nothing but the counters.
    """

    def __init__(self, topic: str, policy: AdmissionPolicy) -> None:
        self.topic = topic
        self.policy = policy
        self.last: float | None = None
        self.detail = ""
        self.admitted = 0
        self.missing = 0
        self.largest_gap = 0

    def reset(self) -> None:
        """Forget the reference stamp (a new experiment epoch); counters are kept."""
        self.last = None

    def admit(self, stamp: float, now: float | None) -> str | None:
        """Admit ``stamp`` [s] given the node clock ``now`` [s] (None: no clock checks, e.g. replay)."""
        p = self.policy
        if not math.isfinite(stamp):
            self.detail = f"{self.topic} stamp {stamp} is not finite"
            return "malformed"
        if now is not None:
            ahead = stamp - now
            if ahead > p.future_tolerance:
                self.detail = (f"{self.topic} stamped {stamp:.6f} s is {ahead:.6g} s ahead of the node clock "
                               f"{now:.6f} s (tolerance {p.future_tolerance:g} s)")
                return "future"
            if p.stale_after > 0 and -ahead > p.stale_after:
                self.detail = f"{self.topic} is {-ahead * 1e3:.1f} ms old > {p.stale_after * 1e3:.1f} ms"
                return "stale"
        last = self.last
        if last is not None:
            if stamp <= last:
                self.detail = f"{self.topic} stamped {stamp:.6f} after {last:.6f}"
                return "duplicate" if stamp == last else "out_of_order"
            if stamp - last < p.min_spacing:
                self.detail = (f"{self.topic} stamped {(stamp - last) * 1e3:.3f} ms after the last one "
                               f"(< {p.min_spacing * 1e3:.3f} ms: more than one sample per period)")
                return "rate_limited"
            gap = round((stamp - last) / p.period) - 1
            if gap > 0:
                self.missing += gap
                self.largest_gap = max(self.largest_gap, gap)
        self.last = stamp
        self.admitted += 1
        return None
