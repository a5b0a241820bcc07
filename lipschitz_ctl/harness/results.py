"""Turning a finished loop into a :class:`ScenarioResult`: scenario metrics + timing + bag.

Scenario metrics reuse the offline simulations' own functions
(:func:`lipschitz_ctl.scenarios.megatorque.tracking_metrics` on a
``ClosedLoopTrace`` rebuilt from what the plant and the estimator logged;
:func:`lipschitz_ctl.scenarios.flexible_link.trajectory_metrics` on a
``Trajectory``), so a ROS run and an offline run are judged by the same code.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..config import get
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


# ------------------------------------------------------------------------ megatorque
def megatorque_trace(loop: Loop, cfg: Mapping[str, Any]) -> Any:
    """The offline ``ClosedLoopTrace`` of what the plant and the estimator logged in this run."""
    from ..models.megatorque import MegatorqueParams, base_link_disturbance, base_link_inertia
    from ..models.megatorque_reference import DesiredTrajectory
    from ..scenarios.megatorque import ClosedLoopTrace

    plant = loop.nodes["plant"]
    lg = plant.log
    stamps = lg.stamp
    n = len(stamps)
    labels = list(plant.truth_labels or ())
    truth = lg.truth
    col = {name: i for i, name in enumerate(labels)}
    q = truth[:, [col["q[0]"], col["q[1]"]]]
    qd = truth[:, [col["qd[0]"], col["qd[1]"]]]
    dt = plant.dt
    t = np.asarray(lg.tick, dtype=float) * dt
    tau_cmd = np.asarray(lg.commanded[:n], dtype=float)
    params = MegatorqueParams.from_config(cfg)
    lim = np.asarray(params.tau_max)
    applied = np.clip(tau_cmd, -lim, lim)
    traj = DesiredTrajectory.from_config(cfg)
    th = ts = None
    est = loop.nodes.get("estimator")
    if est is not None and len(est.history):
        by_stamp = history(est)
        vals = np.array([by_stamp[s] for s in stamps.tolist() if s in by_stamp])
        if len(vals) == n:
            th, ts = vals[:, 0:6], vals[:, 6:10]
    return ClosedLoopTrace(
        t=t,
        q=q,
        qd=qd,
        q_meas=np.asarray(lg.position, dtype=float),
        qd_meas=np.asarray(lg.velocity, dtype=float),
        qd1_desired=traj.amplitude * np.sin(traj.omega * t),
        tau_cmd=tau_cmd,
        tau_applied=applied,
        I_true=np.asarray(base_link_inertia(params, q[:, 1]), dtype=float),
        d_true=np.asarray(base_link_disturbance(params, q[:, 1], qd[:, 0], qd[:, 1], applied[:, 1]), dtype=float),
        theta_hat=th,
        theta_star=ts,
    )


def observer_velocity_errors(loop: Loop) -> dict[str, Any]:
    """RMS velocity error vs the true q̇ of the observer and of the drive (after the first 0.1 s)."""
    plant = loop.nodes["plant"]
    obs = loop.nodes["observer"]
    labels = list(plant.truth_labels or ())
    if "qd[0]" not in labels or not len(obs.history):
        return {}
    truth = plant.log.truth
    qd_true = truth[:, [labels.index("qd[0]"), labels.index("qd[1]")]]
    by_stamp = history(obs)
    stamps = plant.log.stamp.tolist()
    idx = [i for i, s in enumerate(stamps) if s in by_stamp]
    qd_obs = np.array([by_stamp[stamps[i]][2:4] for i in idx])
    qd_drive = np.asarray(plant.log.velocity, dtype=float)[idx]
    skip = round(0.1 / plant.dt)
    e_obs = qd_obs[skip:] - qd_true[idx][skip:]
    e_drv = qd_drive[skip:] - qd_true[idx][skip:]
    rms_o = np.sqrt(np.mean(e_obs**2, axis=0))
    rms_d = np.sqrt(np.mean(e_drv**2, axis=0))
    return {
        "velocity_rms_error_observer": rms_o.tolist(),
        "velocity_rms_error_drive": rms_d.tolist(),
        "velocity_error_ratio_drive_over_observer": (rms_d / rms_o).tolist(),
    }


def megatorque_metrics(loop: Loop, cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The offline simulation's keys for the law that ran, from the ROS run's logs."""
    from ..nodes.adapters import controller_law
    from ..scenarios.megatorque import tracking_metrics

    tr = megatorque_trace(loop, cfg)
    kind = controller_law("megatorque", loop.law)
    first_cycle = 2.0 if tr.t[-1] >= 2.0 else 0.0  # runs shorter than a cycle: judge all of it
    metrics: dict[str, Any] = {kind: tracking_metrics(tr, after=first_cycle)}
    after = tr.t >= first_cycle - 1e-12
    if np.any(after):
        metrics["I_mean"] = float(np.mean(tr.I_true[after]))
        metrics["I_peak_to_peak"] = float(np.ptp(tr.I_true[after]))
    metrics["elbow_peak_speed"] = float(np.max(np.abs(tr.qd_meas[:, 1])))
    if tr.theta_star is not None and np.any(after):
        metrics["I_hat_mean"] = float(np.mean(tr.theta_star[after, 0]))
        metrics["d_hat_rms_error"] = float(np.sqrt(np.mean((tr.theta_star[after, 1] - tr.d_true[after]) ** 2)))
        metrics["fc_hat_final"] = float(tr.theta_star[-1, 3])
        metrics["fv_hat_final"] = float(tr.theta_star[-1, 2])
    metrics["observer"] = observer_velocity_errors(loop)
    return metrics


# --------------------------------------------------------------------- flexible link
def flexible_link_trajectory(loop: Loop) -> Any:
    """The offline ``Trajectory`` (t, x, x̂, u) of this run."""
    from ..scenarios.flexible_link import Trajectory

    plant = loop.nodes["plant"]
    lg = plant.log
    n = len(lg)
    by_stamp = history(loop.nodes["observer"])
    x_hat = np.array([by_stamp.get(s, np.full(4, np.nan)) for s in lg.stamp.tolist()])
    return Trajectory(
        t=np.asarray(lg.tick, dtype=float) * plant.dt,
        x=np.asarray(lg.truth, dtype=float),
        x_hat=x_hat,
        u=np.asarray(lg.commanded[:n], dtype=float),
    )


def flexible_link_metrics(loop: Loop, cfg: Mapping[str, Any]) -> dict[str, Any]:
    """``output_feedback`` metrics of the offline simulation, from this run."""
    from ..scenarios.flexible_link import trajectory_metrics

    tr = flexible_link_trajectory(loop)
    return {"output_feedback": trajectory_metrics(tr, float(get(cfg, "sim.settle_fraction")))}

