"""Health that goes stale: REP-107 style frequency status with bounds, staleness, windowed drop counts.

Modelled on ``diagnostic_updater``'s ``FrequencyStatus`` (ROS REP-107): at
every diagnostics update the event count is pushed into a ring of the last
``window`` updates and the rate is the events over that span — so the rate
*decays* when the events stop, unlike a meter of the whole run. The level is
OK inside ``[min_hz·(1 − tolerance), max_hz·(1 + tolerance)]``, WARN outside,
and STALE once no event has arrived for ``stale_after_s`` (or none ever
did). Drops are judged per window too: inputs dropped since the previous
update make the status WARN; the totals are reported alongside, never as the
level. Times are explicit (steady clock seconds), so it is testable without
ROS.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

#: diagnostic_msgs/DiagnosticStatus levels.
OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


@dataclass(frozen=True)
class Status:
    """One component's judgement: level, message and the numbers behind it."""

    level: int
    message: str
    values: Mapping[str, Any] = field(default_factory=dict)


def worst(statuses: Iterable[Status]) -> Status:
    """The worst of ``statuses`` (ERROR beats STALE beats WARN beats OK); messages of equal level joined.

    The values of every status are kept (the numbers behind an OK component are reported too).
    """
    items = list(statuses)
    values: dict[str, Any] = {}
    for st in items:
        values.update(st.values)
    if not items:
        return Status(OK, "ok")
    rank = {OK: 0, WARN: 1, STALE: 2, ERROR: 3}
    top = max(rank[s.level] for s in items)
    chosen = [s for s in items if rank[s.level] == top]
    if top == 0:
        return Status(OK, "ok", values)
    return Status(chosen[0].level, "; ".join(s.message for s in chosen), values)


class FrequencyStatus:
    """Event rate over the last ``window`` updates vs ``[min_hz, max_hz]``; STALE after ``stale_after_s``.

    Parameters
    ----------
    name
        What the events are (e.g. ``/joint_states``), used in messages.
    min_hz, max_hz
        Expected rate bounds (``max_hz`` may be ``inf``).
    tolerance
        Relative slack on both bounds (diagnostic_updater's ``tolerance``).
    window
        Number of updates the rate is measured over.
    stale_after_s
        STALE when the last event is older than this (or there was none).
    key
        Prefix of the reported values (``<key>rate_hz``, ``<key>events``, ``<key>last_event_age_s``).
    """

    def __init__(self, name: str, *, min_hz: float, max_hz: float = math.inf, tolerance: float = 0.1,
                 window: int = 5, stale_after_s: float = 0.5, key: str = "") -> None:
        if not (min_hz >= 0 and max_hz >= min_hz and tolerance >= 0 and window >= 1 and stale_after_s > 0):
            raise ValueError(f"bad frequency status bounds: min {min_hz}, max {max_hz}, tol {tolerance}, "
                             f"window {window}, stale after {stale_after_s}")
        self.name = name
        self.key = key
        self.min_hz = float(min_hz)
        self.max_hz = float(max_hz)
        self.tolerance = float(tolerance)
        self.stale_after_s = float(stale_after_s)
        self.count = 0
        self.last_event: float | None = None
        self._ring: deque[tuple[float, int]] = deque(maxlen=int(window) + 1)

    def tick(self, now: float) -> None:
        """One event at steady time ``now`` [s]."""
        self.count += 1
        self.last_event = now

    def rate_hz(self) -> float:
        """Events per second over the span of the ring (0 with fewer than two updates)."""
        if len(self._ring) < 2:
            return 0.0
        (t_a, c_a), (t_b, c_b) = self._ring[0], self._ring[-1]
        return (c_b - c_a) / (t_b - t_a) if t_b > t_a else 0.0

    def update(self, now: float) -> Status:
        """Push the count at ``now`` into the window and judge it."""
        self._ring.append((now, self.count))
        hz = self.rate_hz()
        k = self.key
        values: dict[str, Any] = {f"{k}rate_hz": hz, f"{k}events": self.count}
        if self.last_event is None:
            return Status(STALE, f"no {self.name} received yet", values)
        age = now - self.last_event
        values[f"{k}last_event_age_s"] = age
        if age > self.stale_after_s:
            return Status(STALE, f"stale: no {self.name} for {age:.2f} s (> {self.stale_after_s:g} s)", values)
        if len(self._ring) < 2:
            return Status(OK, f"{self.name} arriving", values)
        lo = self.min_hz * (1.0 - self.tolerance)
        hi = self.max_hz * (1.0 + self.tolerance)
        if hz < lo:
            return Status(WARN, f"{self.name} at {hz:.1f} Hz < {lo:.1f} Hz", values)
        if hz > hi:
            return Status(WARN, f"{self.name} at {hz:.1f} Hz > {hi:.1f} Hz", values)
        return Status(OK, "ok", values)


class DropWindow:
    """Drops by reason since the last update (judged) and in total (reported)."""

    def __init__(self) -> None:
        self.total: dict[str, int] = {}
        self._seen: dict[str, int] = {}

    def update(self, counts: Mapping[str, int]) -> Status:
        """Judge the drops of ``counts`` (running totals by reason) that happened since the last update."""
        new = {k: v - self._seen.get(k, 0) for k, v in counts.items() if v - self._seen.get(k, 0) > 0}
        self._seen = dict(counts)
        self.total = dict(counts)
        if not new:
            return Status(OK, "ok")
        text = ", ".join(f"{k} {v}" for k, v in sorted(new.items()))
        return Status(WARN, f"{sum(new.values())} inputs dropped since the last report ({text})", {"recent": new})
