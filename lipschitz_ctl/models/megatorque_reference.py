"""The Megatorque experiment's reference signals (Sec. 5.2.3) and the tracking errors of Sec. 5.2.2.

* :class:`DesiredTrajectory` - q_d1 = A sin(omega t) and its derivatives (with the saturated error).
* :class:`ElbowTorqueSchedule` - the piecewise-constant elbow torque (4 N m, then 3 N m).
* :func:`tracking_signals` - e, e_dot, e_v, qr_dot, qr_ddot.

``from_config`` constructors take the whole scenario mapping (``config/megatorque.yaml``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError, ValidationError
from ..validation import as_vector, finite_scalar, positive

__all__ = ["DesiredTrajectory", "ElbowTorqueSchedule", "TrackingSignals", "config_key", "config_section",
           "tracking_signals"]


def config_section(cfg: Mapping[str, Any], name: str) -> Mapping[str, Any]:
    """Section ``name`` of the megatorque configuration (a mapping), or a :class:`ConfigError` naming it."""
    sec = cfg.get(name) if isinstance(cfg, Mapping) else None
    if not isinstance(sec, Mapping):
        raise ConfigError(f"megatorque config: missing section {name!r}")
    return sec


def config_key(sec: Mapping[str, Any], section: str, key: str) -> Any:
    """``sec[key]``, or a :class:`ConfigError` naming ``section.key``."""
    if key not in sec:
        raise ConfigError(f"megatorque config: missing key {section}.{key}")
    return sec[key]


_section = config_section
_key = config_key


@dataclass(frozen=True)
class DesiredTrajectory:
    """q_d1(t) = amplitude sin(omega t) (Sec. 5.2.3: 0.5 sin(pi t)) with its derivatives.

    ``error_limit`` (rad, not in the thesis): every law that tracks this reference — (5.79), the
    estimator (5.93), (5.107) — uses the position error saturated at ±error_limit (:meth:`saturate`).
    Inside the limit nothing changes (the thesis's run peaks at ``abs(e) = 0.017`` rad, the limit is
    0.1); outside, e_v = ė + Γ·sat(e) and q̈_r = q̈_d (the saturated error's derivative is 0), so a
    loop recovering from a large error (a restarted controller, a tripped watchdog) approaches the
    reference at ``abs(ė) <= Γ·error_limit`` instead of with saturated torque, overshoot and a
    velocity trip.
    """

    amplitude: float = 0.5
    omega: float = math.pi
    error_limit: float = math.inf

    def __post_init__(self) -> None:
        finite_scalar("amplitude", self.amplitude)
        positive("omega", self.omega)
        if not self.error_limit > 0:
            raise ValidationError(f"error_limit must be > 0 (inf for none), got {self.error_limit}")

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> DesiredTrajectory:
        """From section ``trajectory`` (keys ``amplitude`` rad, ``omega`` rad/s, ``error_limit`` rad)."""
        sec = _section(cfg, "trajectory")
        return cls(float(_key(sec, "trajectory", "amplitude")), float(_key(sec, "trajectory", "omega")),
                   float(_key(sec, "trajectory", "error_limit")))

    def saturate(self, e: float, e_dot: float) -> tuple[float, float]:
        """(sat(e), d sat(e)/dt): (e, ė) inside ±error_limit, (±error_limit, 0) outside."""
        lim = self.error_limit
        if -lim <= e <= lim:
            return e, e_dot
        return (lim if e > 0.0 else -lim), 0.0

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(q_d, dq_d/dt, d^2 q_d/dt^2) at time t."""
        s = math.sin(self.omega * t)
        c = math.cos(self.omega * t)
        a, w = self.amplitude, self.omega
        return a * s, a * w * c, -a * w * w * s


@dataclass(frozen=True)
class ElbowTorqueSchedule:
    """Piecewise-constant elbow torque: ``torques[i]`` on [switch_times[i-1], switch_times[i]).

    Sec. 5.2.3: 4 N m for the first 16 s, then 3 N m.
    """

    torques: tuple[float, ...] = (4.0, 3.0)
    switch_times: tuple[float, ...] = (16.0,)

    def __post_init__(self) -> None:
        tq = as_vector("elbow torques", self.torques)
        sw = as_vector("elbow switch_times", self.switch_times) if len(self.switch_times) else np.zeros(0)
        if sw.size != tq.size - 1:
            raise ValidationError(
                f"elbow schedule needs len(switch_times) = len(torques) - 1, got {sw.size} and {tq.size}"
            )
        if sw.size > 1 and np.any(np.diff(sw) <= 0):
            raise ValidationError(f"elbow switch_times must increase strictly, got {sw.tolist()}")
        object.__setattr__(self, "torques", tuple(float(v) for v in tq))
        object.__setattr__(self, "switch_times", tuple(float(v) for v in sw))

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> ElbowTorqueSchedule:
        """From section ``elbow`` (keys ``torques`` N m, ``switch_times`` s)."""
        sec = _section(cfg, "elbow")
        return cls(tuple(_key(sec, "elbow", "torques")), tuple(_key(sec, "elbow", "switch_times")))

    def __call__(self, t: float) -> float:
        """Elbow torque tau2(t) in N m."""
        for ts, tq in zip(self.switch_times, self.torques):
            if t < ts:
                return tq
        return self.torques[-1]



@dataclass(frozen=True)
class TrackingSignals:
    """e = q1 - q_d1, e_dot, e_v = e_dot + Gamma e, qr_dot = dq_d - Gamma e, qr_ddot = ddq_d - Gamma e_dot
    (Sec. 5.2.2; e_v, qr_dot, qr_ddot with the saturated error, see :class:`DesiredTrajectory`)."""

    e: float
    e_dot: float
    e_v: float
    qr_dot: float
    qr_ddot: float


def tracking_signals(traj: DesiredTrajectory, gamma: float, t: float, q1: float, qd1: float) -> TrackingSignals:
    """The error signals of Sec. 5.2.2 (e_v = e_dot + Gamma e, qr_dot = qd_dot - Gamma e)."""
    qd, qd_dot, qd_ddot = traj(t)
    e = q1 - qd
    e_dot = qd1 - qd_dot
    es, es_dot = traj.saturate(e, e_dot)
    return TrackingSignals(e, e_dot, e_dot + gamma * es, qd_dot - gamma * es, qd_ddot - gamma * es_dot)
