"""What a finished loop leaves for its scenario's metric extractors: timing and the nodes' logs.

:func:`run_logs` turns the plant, estimator and observer logs into a ROS-free
:class:`~lipschitz_ctl.runtime.spec.RunLogs`; the scenario's ``ros_result`` (declared in its
runtime) rebuilds the offline simulation's trace from it, so a ROS run and an offline run are
judged by the same code. :func:`timing_metrics` is the same for every scenario.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..runtime.spec import RunLogs
from .loop import Loop


def _ms(seconds: float | None) -> float | None:
    return None if seconds is None else float(seconds * 1e3)


def history(node: Any) -> dict[float, np.ndarray]:
    """``{stamp: values}`` of what an estimator/observer node published (its kept log)."""
    h = node.history
    if not len(h):
        return {}
    return dict(zip(h.column("stamp").tolist(), h.column("values")))


def timing_metrics(loop: Loop) -> dict[str, Any]:
    """rate_hz, tick_interval_p99_ms, latency_p50/p99/max_ms, missed_ticks and friends."""
    plant = loop.nodes["plant"]
    lg = plant.log
    n = plant.ticks
    out: dict[str, Any] = {"mode": loop.opts.mode, "ticks": n, "wall_time_s": loop.wall_s}
    fresh = lg.fresh
    # a missed tick: the command for the sample before it was not there when the period ended
    # (+ whole periods the real-time timer fell behind, integrated without a new sample)
    out["missed_ticks"] = int(np.count_nonzero(~fresh)) + int(plant.skipped_periods)
    out["skipped_periods"] = int(plant.skipped_periods)
    out["logged_ticks"] = len(lg)
    tick_wall = lg.tick_wall
    if loop.opts.mode == "realtime" and len(tick_wall) > 1:
        iv = np.diff(tick_wall)
        out["rate_hz"] = float((len(tick_wall) - 1) / (tick_wall[-1] - tick_wall[0]))
        out["tick_interval_p50_ms"] = float(np.percentile(iv, 50) * 1e3)
        out["tick_interval_p99_ms"] = float(np.percentile(iv, 99) * 1e3)
        out["tick_interval_max_ms"] = float(np.max(iv) * 1e3)
        late = lg.lateness
        out["tick_lateness_p99_ms"] = float(np.percentile(late, 99) * 1e3)
        out["ticks_late_by_more_than_one_period"] = int(np.count_nonzero(late > plant.period))
    else:
        out["rate_hz"] = 1.0 / plant.period  # lockstep: nominal rate of simulated time
        out["tick_interval_p99_ms"] = plant.period * 1e3
        out["lockstep_cycles_per_s"] = float(n / loop.wall_s) if loop.wall_s > 0 else None
        out["lockstep_timeouts"] = plant.lockstep_timeouts
    # every command that answered a published sample, late ones included (1-us histogram)
    out["latency_p50_ms"] = _ms(plant.latency.percentile(50))
    out["latency_p99_ms"] = _ms(plant.latency.percentile(99))
    out["latency_max_ms"] = _ms(plant.latency.max) if plant.latency.count else None
    out["latency_commands"] = plant.latency.count
    pol = plant.policy
    out["watchdog_trips"] = pol.trips
    out["late_commands"] = pol.late
    out["held_periods"] = pol.held_periods
    out["saturated_commands"] = pol.saturated
    out["drive_state"] = plant.driver.state.value
    out["dropped"] = {name: dict(node.drops.counts) for name, node in loop.nodes.items() if hasattr(node, "drops")}
    if "recorder" in loop.nodes:
        out["bag_counts"] = loop.nodes["recorder"].counts
        out["published_counts"] = loop.published_counts()
    return out


def run_logs(loop: Loop) -> RunLogs:
    """What the plant, estimator and observer of ``loop`` logged, as plain arrays (before teardown)."""
    plant = loop.nodes["plant"]
    lg = plant.log
    n = len(lg.stamp)
    est = loop.nodes.get("estimator")
    rt = loop.runtime
    return RunLogs(
        dt=plant.dt,
        law=loop.law,
        tick=np.asarray(lg.tick, dtype=np.int64),
        stamp=np.asarray(lg.stamp, dtype=float),
        position=np.asarray(lg.position, dtype=float),
        velocity=np.asarray(lg.velocity, dtype=float),
        commanded=np.asarray(lg.commanded[:n], dtype=float),
        truth=np.asarray(lg.truth, dtype=float),
        truth_labels=tuple(plant.truth_labels or ()),
        observer=history(loop.nodes["observer"]) if "observer" in loop.nodes else {},
        observer_layout=rt.observer_layout,
        estimates=history(est) if est is not None else {},
        estimate_layout=est.layout if est is not None else None,
    )
