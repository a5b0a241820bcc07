"""What effort the plant applies each period: the command policy between the network and the drive.

The plant publishes sample k (stamp s_k) and applies, over the period that
starts then, the effort this policy returns. Commands carry the stamp of the
sample they were computed from.

Acceptance (:meth:`CommandPolicy.offer`)
    * ``s == s_k`` — *fresh*: the command for the current sample;
    * ``s_k − max_age ≤ s < s_k`` and newer than anything accepted — *late*:
      it missed its period but is still the newest information there is; it
      is applied from the next period on (counted);
    * anything else is refused: future stamps (no sample of that stamp
      exists), stamps not newer than the last accepted one (duplicates,
      out of order — also a second publisher echoing the stamp after the
      real controller), commands older than ``max_age``, and every command
      while commands are refused (:attr:`refusing`, e.g. a second publisher
      on the command topic).
    Values beyond the effort limits are saturated and counted.

Each period (:meth:`CommandPolicy.effort`)
    * a command accepted since the last period is applied;
    * otherwise the last applied effort is **held** for ``hold_s``, then
      **ramped** linearly to zero over ``ramp_s`` (the moment the hold expires
      is a *watchdog trip*), then zero;
    * after a trip, returning commands go through a **soft restart** of
      ``restart_ramp_s``: over its n = ``restart_ramp_s / period`` applied
      periods the effort blends from the effort at the trip's end e₀ (zero
      after a full ramp) to the command, e = e₀ + (j/n)(u − e₀) in the j-th,
      then the command passes unchanged. No torque step on recovery (a
      constant command is reached in steps of at most |u − e₀|/n), and the
      restart always ends after n periods. It is a gain ramp, not a slew
      limit: a slew limit held "until the effort caught up" put a rate
      limiter in the loop, and the Megatorque's saturating controller,
      reversing faster than 240 N m per 0.1 s, never let it catch up — the
      base swung ±6 rad/s, the elbow's reaction tripped its velocity limit
      (a NaN flood in the fault suite, docs/decisions.md).

With every command fresh and within limits the policy is the identity: the
lockstep loop stays bit for bit equal to the offline simulation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..errors import ConfigError, ValidationError


@dataclass(frozen=True)
class CommandPolicyConfig:
    """Timing and limits of :class:`CommandPolicy` (seconds; limits per joint, ``inf`` for none)."""

    period: float
    limits: tuple[float, ...]
    hold_s: float = 0.02
    ramp_s: float = 0.05
    restart_ramp_s: float = 0.1
    max_age_s: float = 0.02

    def __post_init__(self) -> None:
        if not (math.isfinite(self.period) and self.period > 0):
            raise ConfigError(f"command policy period must be a finite number > 0, got {self.period!r}")
        for name in ("hold_s", "ramp_s", "restart_ramp_s", "max_age_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"command policy {name} must be a finite number >= 0, got {v!r}")
        if not self.limits or any(not (lim > 0) for lim in self.limits):
            raise ConfigError(f"effort limits must be > 0 (inf for none), got {list(self.limits)}")


class CommandPolicy:
    """The plant's command acceptance, watchdog (hold → ramp → zero) and soft restart; pure, explicit time."""

    def __init__(self, cfg: CommandPolicyConfig) -> None:
        self.cfg = cfg
        self.n = len(cfg.limits)
        self.limits = [float(v) for v in cfg.limits]
        # soft restart after a trip: applied periods of the blend from the trip's effort to the command
        self._restart_ticks = max(1, round(cfg.restart_ramp_s / cfg.period)) if cfg.restart_ramp_s > 0 else 0
        self._restart_j = 0
        self._restart_from: list[float] = [0.0] * self.n
        self._hold_ticks = cfg.hold_s / cfg.period
        self._ramp_ticks = cfg.ramp_s / cfg.period
        self.applied = [0.0] * self.n
        self.refusing = False
        self._pending: list[float] | None = None
        self._pending_stamp: float | None = None
        self.accepted_stamp: float | None = None
        self.current_stamp: float | None = None
        self._since = 0  # periods since the last accepted command was applied
        self._held: list[float] = [0.0] * self.n
        self.restarting = False  # soft restart (gain ramp) after a trip
        self.tripped = False  # the hold expired and no command has come back yet
        # counters
        self.fresh = 0
        self.late = 0
        self.trips = 0
        self.held_periods = 0
        self.ramped_periods = 0
        self.zero_periods = 0
        self.saturated = 0
        self.slewed_periods = 0
        self.refused = 0
        self.detail = ""

    # ------------------------------------------------------------------ samples and commands
    def sample(self, stamp: float) -> None:
        """The plant published the sample stamped ``stamp``: the command for it is due now."""
        self.current_stamp = stamp

    def offer(self, stamp: float, values: Sequence[float]) -> str | None:
        """Offer a command computed for the sample stamped ``stamp``; None if accepted, else why not.

        Raises
        ------
        ValidationError
            If ``values`` has the wrong length or holds NaN/Inf (callers validate first).
        """
        if len(values) != self.n:
            raise ValidationError(f"command has {len(values)} efforts, the plant has {self.n} joints")
        cur = self.current_stamp
        if cur is None:
            self.detail = f"command stamped {stamp:.6f} before the first sample"
            return "not_running"
        if self.refusing:
            self.refused += 1
            self.detail = f"command stamped {stamp:.6f} refused: commands are refused (multiple publishers)"
            return "refused"
        if stamp > cur:
            self.detail = f"command stamped {stamp:.6f} > latest sample {cur:.6f}"
            return "future"
        acc = self.accepted_stamp
        if acc is not None and stamp <= acc:
            self.detail = f"command stamped {stamp:.6f} <= last accepted {acc:.6f}"
            return "duplicate" if stamp == acc else "out_of_order"
        if cur - stamp > self.cfg.max_age_s + 1e-9:
            self.detail = (f"command for {stamp:.6f} arrived {cur - stamp:.6f} s after its sample "
                           f"(> max age {self.cfg.max_age_s:g} s)")
            return "stale"
        out = []
        saturated = False
        for v, lim in zip(values, self.limits):
            if not math.isfinite(v):
                raise ValidationError(f"command holds NaN/Inf: {list(values)}")
            if v > lim:
                v, saturated = lim, True
            elif v < -lim:
                v, saturated = -lim, True
            out.append(float(v))
        if saturated:
            self.saturated += 1
        self.accepted_stamp = stamp
        self._pending = out
        self._pending_stamp = stamp
        if stamp == cur:
            self.fresh += 1
        else:
            self.late += 1
        return None

    def cut(self) -> None:
        """Skip the hold: from the next period on, ramp the applied effort to zero (commands are distrusted,
        e.g. a second publisher appeared: the last accepted command may not be the controller's)."""
        self._pending = None
        self._since = max(self._since, math.ceil(self._hold_ticks - 1e-9))

    @property
    def fresh_pending(self) -> bool:
        """True if the command for the current sample has been accepted (lockstep advances on it)."""
        return self._pending is not None and self._pending_stamp == self.current_stamp

    # --------------------------------------------------------------------------- per period
    def effort(self) -> tuple[list[float], str]:
        """The effort for the period starting now and how it was chosen.

        Kinds: ``fresh``, ``late`` (a command that missed its period), ``slew``
        (the soft restart after a trip; the name kept for logs and bags), ``hold``, ``ramp``, ``zero``.
        """
        cmd = self._pending
        if cmd is not None:
            kind = "fresh" if self._pending_stamp == self.current_stamp else "late"
            self._pending = None
            self._since = 0
            self.tripped = False
            if self.restarting:
                if self._restart_j == 0:
                    self._restart_from = list(self.applied)
                self._restart_j += 1
                if self._restart_j >= self._restart_ticks:
                    self.restarting = False
                    self.applied = cmd
                else:
                    w = self._restart_j / self._restart_ticks
                    self.applied = [a + w * (c - a) for a, c in zip(self._restart_from, cmd)]
                    self.slewed_periods += 1
                    kind = "slew"
            else:
                self.applied = cmd
            self._held = self.applied
            return list(self.applied), kind
        self._since += 1
        since = self._since
        if since <= self._hold_ticks + 1e-9:
            self.held_periods += 1
            self.applied = self._held
            return list(self.applied), "hold"
        if not self.tripped:
            self.tripped = True
            self.trips += 1
            self.restarting = self._restart_ticks > 0
            self._restart_j = 0
        x = (since - self._hold_ticks) / self._ramp_ticks if self._ramp_ticks > 0 else 1.0
        if x < 1.0:
            self.ramped_periods += 1
            self.applied = [h * (1.0 - x) for h in self._held]
            return list(self.applied), "ramp"
        self.zero_periods += 1
        self.applied = [0.0] * self.n
        return list(self.applied), "zero"

    @property
    def watchdog_active(self) -> bool:
        """True while the hold has expired (ramping or at zero) and no command has come back."""
        return self.tripped


def overspeed_guard(effort: Sequence[float], velocity: Sequence[float], trip: Sequence[float],
                    fraction: float) -> tuple[list[float], bool]:
    """Cut the effort that would drive a joint further above ``fraction`` of its trip speed.

    A servo drive in torque mode with a speed limit: once ``|q̇_i| > fraction·trip_i``, effort of
    the same sign as ``q̇_i`` is set to zero (effort that brakes passes). A controller that
    overshoots while recovering then coasts below the drive's (latching) velocity trip instead of
    tripping it. ``fraction`` 0 disables the guard. Returns the effort and whether it cut.
    """
    if fraction <= 0.0:
        return list(effort), False
    out = list(effort)
    cut = False
    for i, (e, v, lim) in enumerate(zip(effort, velocity, trip)):
        if abs(v) > fraction * lim and e * v > 0.0:
            out[i] = 0.0
            cut = True
    return out, cut
