"""Sec. 5.2.3 offline: the NSK Megatorque base link with time-varying I(t) and d(t).

The elbow is driven open-loop by a constant torque (4 N m for 16 s, then 3 N m)
and the base tracks q_d1 = 0.5 sin(pi t) with the adaptive controller (5.79) +
(5.97) and the projected-gradient estimator (5.93)/(5.96), or with the ideal
non-adaptive controller (5.107)/(5.109). Control period 2 ms.

Per-tick order (the contract the ROS lockstep loop mirrors exactly). At tick k,
t_k = k dt:

1. ``q_k, qd_k = sim.measure()`` - quantized positions and drive velocities;
2. ``est_k = estimator.step(t_k, dt, q_k[0], qd_k[0])`` - the estimate at t_k
   (window reset (5.96) first if t_k starts a window), then theta_hat is
   advanced to t_k + dt;
3. ``tau1_k = controller.step(t_k, dt, q_k[0], qd_k[0], est_k)`` (the ideal
   controller instead: ``ideal.step(t_k, dt, q_k[0], qd_k[0], q_k[1], qd_k[1],
   tau2_k)``), ``tau2_k = elbow(t_k)``;
4. ``sim.step([tau1_k, tau2_k], dt)`` - tau1_k saturated at the drive's 240 N m (as the
   controller node publishes it), held for dt.

The controller uses the drive's velocity, as the real experiment did; there is
no observer in the loop. The tracking error reported is the true
e1 = q1 - q_d1 at t_k (it differs from the measured one by at most one resolver
count, 4e-5 rad).

Besides the thesis's two runs, the scenario repeats the adaptive run with the
estimator frozen (Gamma_1 = 0), with a faster disturbance adaptation
(``sim.fast_gamma1``) and with the documented gain choice
(``sim.documented_gamma1``), so the metrics show what the estimator
contributes: block ``adaptation_off`` compares the printed and the documented
Gamma_1 with Gamma_1 = 0 (peak/RMS |e1| and their ratios) and reports how well
I_hat and d_hat follow I(t) and d(t).

Why the printed Gamma_1 gives no benefit in simulation (measured, see the
Chapter 5 decisions): with the robust term (5.97) the loop is stiff,
K_eff = K_v + (k_d + k_dtheta_dot ||Y2||) / eps0 ~ 300-550 N m s/rad, so the
d-coefficients adapt with a bandwidth of about Gamma_1[d0] / K_eff ~ 0.2 rad/s,
far below the ~20-40 rad/s content of d(t) at tau2 = 4 N m (a first-order
polynomial on T = 0.1 s windows cannot represent that d(t) either: Taylor
residual ~25 N m RMS); the unestimated residual then biases the estimates:
-e_v qr_ddot contains +Gamma e_v e_dot, whose mean is Gamma <e_dot^2> >= 0, and
the slowly excited I1 (its regressor carries the factor t - t0 <= T) is
integrated into I0 by every reset (5.96). The documented gains raise the
d-channel to Gamma_1[d0] = 3e4 (d-loop natural frequency sqrt(3e4 / I) ~ 100 rad/s)
and leave I at its initial value: with a fast d_hat, d_hat absorbs the I-error
term I_tilde qdd_d, so I is not separately identifiable on this trajectory and
I_hat drifts to its bound without changing the tracking.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from .. import progress
from ..config import get
from ..errors import ConfigError
from ..models.base_link_regressor import BASE_LINK_COEFFS
from ..models.megatorque import (
    MegatorqueParams,
    base_link_disturbance,
    base_link_inertia,
    base_link_inertia_rate,
)
from ..models.megatorque_reference import DesiredTrajectory, ElbowTorqueSchedule
from ..models.megatorque_sim import ArmSimulator
from ..pipelines.megatorque import ARM_ESTIMATE, ARM_OBSERVER, THETA_STAR
from ..runtime.spec import LawSpec, RunFn, RunLogs, RuntimeSetup, ScenarioRuntime
from .base import Comparison, Scenario, ScenarioResult

FloatArray = NDArray[np.float64]
NAME = "megatorque"
Kind = Literal["adaptive", "ideal"]

__all__ = [
    "SCENARIOS",
    "ClosedLoopTrace",
    "adaptation_off_metrics",
    "estimator_metrics",
    "inertia_drift_terms",
    "local_polynomial_fit",
    "run_closed_loop",
    "simulate",
    "tracking_metrics",
]


@dataclass
class ClosedLoopTrace:
    """Everything one offline run recorded at the ticks t_k (arrays of length N)."""

    t: FloatArray
    q: FloatArray  # true positions (N, 2)
    qd: FloatArray  # true velocities (N, 2)
    q_meas: FloatArray  # quantized positions (N, 2)
    qd_meas: FloatArray  # drive velocities (N, 2)
    qd1_desired: FloatArray  # q_d1(t_k)
    tau_cmd: FloatArray  # commanded torques (N, 2)
    tau_applied: FloatArray  # saturated torques (N, 2)
    I_true: FloatArray  # (5.103)
    d_true: FloatArray  # (5.104) with tau2_k
    theta_hat: FloatArray | None  # (N, 6) coefficients, adaptive only
    theta_star: FloatArray | None  # (N, 4) [I_hat, d_hat, fv_hat, fc_hat]
    resets: int = 0
    retractions: int = 0

    @property
    def e1(self) -> FloatArray:
        """True tracking error q1 - q_d1 (rad)."""
        return self.q[:, 0] - self.qd1_desired


def _ticks(cfg: Mapping[str, Any]) -> tuple[float, int]:
    dt = float(get(cfg, "drive.control_period"))
    t_final = float(get(cfg, "sim.t_final"))
    if not dt > 0 or not t_final > 0:
        raise ConfigError(f"need drive.control_period > 0 and sim.t_final > 0, got {dt} and {t_final}")
    return dt, round(t_final / dt)


def run_closed_loop(cfg: Mapping[str, Any], kind: Kind = "adaptive") -> ClosedLoopTrace:
    """Run the 2-ms loop of the module docstring offline for ``sim.t_final`` seconds.

    The estimator and the control law are the tick pipeline the nodes run
    (:mod:`lipschitz_ctl.pipelines.megatorque`, built by :data:`RUNTIME`): each tick hands them
    the joint sample the plant node would publish (quantized positions, drive velocities, the
    effort applied over the period that ended), so a lockstep ROS run reproduces this loop bit
    for bit by construction.

    Parameters
    ----------
    cfg
        The whole megatorque configuration (``config/megatorque.yaml``).
    kind
        ``"adaptive"`` ((5.79) + (5.93)) or ``"ideal"`` ((5.107)).
    """
    if kind not in ("adaptive", "ideal"):
        raise ConfigError(f"controller kind must be 'adaptive' or 'ideal', got {kind!r}")
    from msg_utils.conversions import JointSample

    from ..runtime.ticks import ControlInputs

    params = MegatorqueParams.from_config(cfg)
    sim = ArmSimulator.from_config(cfg)
    traj = DesiredTrajectory.from_config(cfg)
    dt, n = _ticks(cfg)
    setup = RUNTIME.setup(cfg)
    estimator = setup.estimator("adaptive") if kind == "adaptive" else None
    law = setup.law(kind)

    t = np.arange(n, dtype=float) * dt
    x = np.zeros((n, 4))
    qm = np.zeros((n, 2))
    vm = np.zeros((n, 2))
    tau = np.zeros((n, 2))
    th = np.zeros((n, 6)) if estimator is not None else None
    ts = np.zeros((n, 4)) if estimator is not None else None
    lim = np.asarray(params.tau_max, dtype=float)
    lim1 = float(lim[0])
    applied = np.zeros(2)  # over the period before t_0: nothing
    names = RUNTIME.joint_names
    for k in range(n):
        tk = float(t[k])
        x[k] = sim.state  # true state at t_k
        q, v = sim.measure()  # (1)
        qm[k] = q
        vm[k] = v
        sample = JointSample(names, np.asarray(q, dtype=float), np.asarray(v, dtype=float), applied, tk)
        inputs = ControlInputs(joint_states=sample)
        if estimator is not None and th is not None and ts is not None:
            inputs.estimate = estimator.update(tk, dt, sample)  # (2)
            th[k] = ARM_ESTIMATE.fields(inputs.estimate, BASE_LINK_COEFFS)
            ts[k] = ARM_ESTIMATE.fields(inputs.estimate, THETA_STAR)
        tau1, tau2 = law.update(tk, dt, inputs).tolist()  # (3)
        # the controller node saturates what it publishes at the drive's limits; so does this loop
        tau1 = lim1 if tau1 > lim1 else (-lim1 if tau1 < -lim1 else tau1)
        tau[k, 0] = tau1
        tau[k, 1] = tau2
        applied = np.clip(tau[k], -lim, lim)  # what the drive applies (and reports in the next sample)
        sim.step((tau1, tau2), dt)  # (4)
    applied_all = np.column_stack([np.clip(tau[:, 0], -lim[0], lim[0]), np.clip(tau[:, 1], -lim[1], lim[1])])
    qd_des = traj.amplitude * np.sin(traj.omega * t)
    inner = estimator.inner if estimator is not None else None  # type: ignore[attr-defined]
    return ClosedLoopTrace(
        t=t,
        q=x[:, :2].copy(),
        qd=x[:, 2:].copy(),
        q_meas=qm,
        qd_meas=vm,
        qd1_desired=qd_des,
        tau_cmd=tau,
        tau_applied=applied_all,
        I_true=np.asarray(base_link_inertia(params, x[:, 1]), dtype=float),
        d_true=np.asarray(base_link_disturbance(params, x[:, 1], x[:, 2], x[:, 3], applied_all[:, 1]), dtype=float),
        theta_hat=th,
        theta_star=ts,
        resets=inner.resets if inner is not None else 0,
        retractions=inner.projection.retractions if inner is not None else 0,
    )


def tracking_metrics(tr: ClosedLoopTrace, *, after: float = 2.0) -> dict[str, Any]:
    """Tracking and torque metrics of one run.

    ``peak_abs_e1``, ``rms_e1`` and ``peak_abs_tau1`` (commanded) are taken after
    ``after`` seconds (the first 2-s cycle holds the start-from-rest transient:
    q_d1 starts at 0.5 pi rad/s while the arm is at rest);
    ``peak_abs_e1_per_second`` covers every second of the run;
    ``peak_abs_tau1_first_cycle`` (commanded), ``peak_abs_tau1_applied`` (after
    saturation, whole run) and ``tau1_saturated_time`` show the transient.
    """
    e = tr.e1
    m = tr.t >= after - 1e-12
    dt = float(tr.t[1] - tr.t[0]) if tr.t.size > 1 else 0.0
    seconds = int(np.ceil(tr.t[-1] + dt - 1e-9))
    per_second = [float(np.max(np.abs(e[(tr.t >= s - 1e-12) & (tr.t < s + 1 - 1e-12)]))) for s in range(seconds)]
    sat = np.abs(tr.tau_cmd[:, 0]) > np.abs(tr.tau_applied[:, 0]) + 1e-12
    return {
        "peak_abs_e1": float(np.max(np.abs(e[m]))),
        "rms_e1": float(np.sqrt(np.mean(e[m] ** 2))),
        "peak_abs_e1_per_second": per_second,
        "peak_abs_tau1": float(np.max(np.abs(tr.tau_cmd[m, 0]))),
        "peak_abs_tau1_first_cycle": float(np.max(np.abs(tr.tau_cmd[~m, 0]))) if np.any(~m) else 0.0,
        "peak_abs_tau1_applied": float(np.max(np.abs(tr.tau_applied[:, 0]))),
        "tau1_saturated_time": float(np.count_nonzero(sat) * dt),
        "rms_tau1": float(np.sqrt(np.mean(tr.tau_cmd[m, 0] ** 2))),
    }


def _window_mean(tr: ClosedLoopTrace, values: FloatArray, window: Any) -> tuple[float, NDArray[np.bool_]]:
    a, b = (float(v) for v in window)
    m = (tr.t >= a - 1e-12) & (tr.t <= b + 1e-12)
    if not np.any(m):
        raise ConfigError(f"averaging window [{a}, {b}] s holds no samples (run ends at {tr.t[-1]:.3f} s)")
    return float(np.mean(values[m])), m


def estimator_metrics(tr: ClosedLoopTrace, *, after: float = 2.0) -> dict[str, float]:
    """How well the estimate follows the truth after ``after`` s: mean I_hat, RMS of d_hat - d, std of d.

    ``d_hat_rms_error`` below ``d_std`` means d_hat follows d(t) better than the best
    constant would; equal means d_hat has learnt nothing of d's variation.
    """
    if tr.theta_star is None:
        raise ConfigError("estimator metrics need an adaptive run (theta_star recorded)")
    m = tr.t >= after - 1e-12
    return {
        "I_hat_mean": float(np.mean(tr.theta_star[m, 0])),
        "I_mean": float(np.mean(tr.I_true[m])),
        "d_hat_rms_error": float(np.sqrt(np.mean((tr.theta_star[m, 1] - tr.d_true[m]) ** 2))),
        "d_std": float(np.std(tr.d_true[m])),
    }


def local_polynomial_fit(tr: ClosedLoopTrace, params: MegatorqueParams, window: float, span: Any
                         ) -> dict[str, float]:
    """How well first-order polynomials on windows of length T represent the true I(t), d(t) (5.73).

    Over the time span ``span`` = [a, b] s of the run: the RMS residual of the Taylor line at
    each window start (the coefficients the thesis estimates, a_1 = f'(t0); dI/dt exact from the
    state, dd/dt by central differences) and of the best least-squares line per window, next to
    the standard deviation of the signal. A residual near the standard deviation means no
    coefficient vector theta(t0) can represent the signal (k_delta_theta of (5.76) is then of the
    size of the signal, not the printed 0.05).
    """
    a, b = (float(v) for v in span)
    dt = float(tr.t[1] - tr.t[0])
    per = max(1, round(window / dt))
    idx = np.flatnonzero((tr.t >= a - 1e-12) & (tr.t < b - 1e-12))
    if idx.size < per:
        raise ConfigError(f"span [{a}, {b}] s holds fewer samples than one window of {window} s")
    starts = idx[(np.round((tr.t[idx] - tr.t[0]) / dt).astype(int) % per) == 0]
    idot = np.asarray(base_link_inertia_rate(params, tr.q[:, 1], tr.qd[:, 1]), dtype=float)
    ddot = np.gradient(tr.d_true, dt)
    res: dict[str, list[FloatArray]] = {"I_taylor": [], "I_line": [], "d_taylor": [], "d_line": []}
    for k0 in starts:
        seg = np.arange(k0, min(k0 + per, tr.t.size))
        tau = tr.t[seg] - tr.t[k0]
        basis = np.column_stack([np.ones_like(tau), tau])
        for name, f, fdot in (("I", tr.I_true, idot), ("d", tr.d_true, ddot)):
            res[f"{name}_taylor"].append(f[seg] - (f[k0] + tau * fdot[k0]))
            coef = np.linalg.lstsq(basis, f[seg], rcond=None)[0]
            res[f"{name}_line"].append(f[seg] - basis @ coef)
    rms = {k: float(np.sqrt(np.mean(np.concatenate(v) ** 2))) for k, v in res.items()}
    span_idx = np.concatenate([np.arange(k0, min(k0 + per, tr.t.size)) for k0 in starts])
    return {
        "I_taylor_residual_rms": rms["I_taylor"],
        "I_best_line_residual_rms": rms["I_line"],
        "I_std": float(np.std(tr.I_true[span_idx])),
        "d_taylor_residual_rms": rms["d_taylor"],
        "d_best_line_residual_rms": rms["d_line"],
        "d_std": float(np.std(tr.d_true[span_idx])),
    }


def inertia_drift_terms(tr: ClosedLoopTrace, cfg: Mapping[str, Any], *, after: float = 2.0) -> dict[str, float]:
    """Mean rates (kg m^2/s) at which (5.93) and (5.96) move I0_hat after ``after`` s, from the measured signals.

    dI0/dt = -Gamma_1[I0] e_v qr_ddot with qr_ddot = qdd_d - Gamma e_dot splits into

    * ``restoring`` = -Gamma_1[I0] <e_v qdd_d>: the information term, which pulls I0_hat towards I;
    * ``rectification`` = +Gamma_1[I0] Gamma <e_v e_dot>: since e_v = e_dot + Gamma e and <e e_dot> ~ 0,
      this is ~ Gamma_1[I0] Gamma <e_dot^2> >= 0 for any ripple the model does not explain (reported
      next to it as ``rectification_edot_sq``);
    * ``reset``: each reset (5.96) adds T I1_hat to I0_hat; the sum over the resets per second.

    ``total_change`` is I0_hat(end) - I0_hat(after), to be compared with the sum of the rates
    times the duration.
    """
    if tr.theta_hat is None:
        raise ConfigError("inertia drift terms need an adaptive run (theta_hat recorded)")
    traj = DesiredTrajectory.from_config(cfg)
    gamma = float(get(cfg, "adaptive.Gamma"))
    g_i0 = float(get(cfg, "estimator.gamma1")[0])
    m = tr.t >= after - 1e-12
    t = tr.t[m]
    qd = traj.amplitude * np.sin(traj.omega * t)
    qd_dot = traj.amplitude * traj.omega * np.cos(traj.omega * t)
    qd_ddot = -traj.amplitude * traj.omega**2 * np.sin(traj.omega * t)
    e = tr.q_meas[m, 0] - qd
    e_dot = tr.qd_meas[m, 0] - qd_dot
    e_v = e_dot + gamma * e
    idx = np.flatnonzero(m)
    dt = float(tr.t[1] - tr.t[0])
    window = float(get(cfg, "estimator.window"))
    per = max(1, round(window / dt))
    resets = idx[1:][np.round(tr.t[idx[1:]] / dt).astype(int) % per == 0]  # ticks that started a window
    duration = float(t[-1] - t[0])
    return {
        "restoring": float(-g_i0 * np.mean(e_v * qd_ddot)),
        "rectification": float(g_i0 * gamma * np.mean(e_v * e_dot)),
        "rectification_edot_sq": float(g_i0 * gamma * np.mean(e_dot**2)),
        "reset": float(window * np.sum(tr.theta_hat[resets, 1]) / duration),
        "duration": duration,
        "total_change": float(tr.theta_hat[idx[-1], 0] - tr.theta_hat[idx[0], 0]),
    }


def adaptation_off_metrics(frozen: ClosedLoopTrace, runs: list[tuple[list[float], ClosedLoopTrace]],
                           lower: FloatArray, upper: FloatArray, *, labels: tuple[str, ...], after: float = 2.0
                           ) -> dict[str, Any]:
    """The effect of turning adaptation off (Gamma_1 = 0) for each gain set in ``runs``.

    Returns ``{"gamma1_zero": {peak_abs_e1, rms_e1}, label: {gamma1, peak_abs_e1, rms_e1,
    rms_ratio, peak_ratio, estimates_in_box, I_hat_mean, I_mean, d_hat_rms_error, d_std}}``;
    the ratios are (with adaptation) / (Gamma_1 = 0), after ``after`` s (the first 2-s cycle), so a
    ratio below 1 means the estimator improves tracking.
    """
    if len(labels) != len(runs):
        raise ConfigError(f"need one label per run, got {len(labels)} labels for {len(runs)} runs")
    base = tracking_metrics(frozen, after=after)
    out: dict[str, Any] = {"gamma1_zero": {"peak_abs_e1": base["peak_abs_e1"], "rms_e1": base["rms_e1"]}}
    for label, (gain, tr) in zip(labels, runs):
        m = tracking_metrics(tr, after=after)
        assert tr.theta_hat is not None
        out[label] = {
            "gamma1": [float(g) for g in gain],
            "peak_abs_e1": m["peak_abs_e1"],
            "rms_e1": m["rms_e1"],
            "rms_ratio": m["rms_e1"] / base["rms_e1"],
            "peak_ratio": m["peak_abs_e1"] / base["peak_abs_e1"],
            "estimates_in_box": bool(np.all((tr.theta_hat > lower) & (tr.theta_hat < upper))),
            **estimator_metrics(tr, after=after),
        }
    return out


def _with_gamma1(cfg: Mapping[str, Any], gamma1: Any) -> dict[str, Any]:
    out = copy.deepcopy(dict(cfg))
    out["estimator"]["gamma1"] = list(gamma1)
    return out


def _figures(cfg: Mapping[str, Any], ad: ClosedLoopTrace, ideal: ClosedLoopTrace, out: Path) -> list[Path]:
    from . import plotting  # matplotlib: only when figures are drawn (not in the nodes, which load RUNTIME)

    t = ad.t
    assert ad.theta_hat is not None and ad.theta_star is not None
    th, ts = ad.theta_hat, ad.theta_star
    figs = []
    figs.append(plotting.stack_plot(out / "fig5_9_inertia_disturbance.png", t, [
        ("I(t) [kg m^2]", "", [("I(t) (5.103)", ad.I_true, "-")]),
        ("d(t) [N m]", "", [("d(t) (5.104)", ad.d_true, "-")]),
    ], title="Fig. 5.9: time-varying inertia and disturbance of the base link"))
    figs.append(plotting.stack_plot(out / "fig5_10_tracking_velocities.png", t, [
        ("e1 [rad]", "", [("e1 = q1 - qd1 (adaptive)", ad.e1, "-")]),
        ("velocity [rad/s]", "", [("qd1 (base)", ad.qd[:, 0], "-"), ("qd2 (elbow)", ad.qd[:, 1], "-")]),
    ], title="Fig. 5.10: base tracking error and joint velocities (adaptive controller)"))
    figs.append(plotting.stack_plot(out / "fig5_11_torques.png", t, [
        ("tau1 [N m]", "", [("tau1 commanded", ad.tau_cmd[:, 0], "-"), ("tau1 applied", ad.tau_applied[:, 0], "--")]),
        ("tau2 [N m]", "", [("tau2 (elbow)", ad.tau_applied[:, 1], "-")]),
    ], title="Fig. 5.11: motor torques (adaptive controller)"))
    figs.append(plotting.stack_plot(out / "fig5_12_disturbance_estimate.png", t, [
        ("coefficients", "", [("d0_hat [N m]", th[:, 2], "-"), ("d1_hat [N m/s]", th[:, 3], "-")]),
        ("d [N m]", "", [("d(t) true", ad.d_true, "-"), ("d_hat(t) = d0 + (t - t0) d1", ts[:, 1], "--")]),
    ], title="Fig. 5.12: estimated disturbance"))
    figs.append(plotting.stack_plot(out / "fig5_13_inertia_estimate.png", t, [
        ("coefficients", "", [("I0_hat [kg m^2]", th[:, 0], "-"), ("I1_hat [kg m^2/s]", th[:, 1], "-")]),
        ("I [kg m^2]", "", [("I(t) true", ad.I_true, "-"), ("I_hat(t) = I0 + (t - t0) I1", ts[:, 0], "--")]),
    ], title="Fig. 5.13: estimated inertia"))
    figs.append(plotting.stack_plot(out / "fig5_14_friction_estimates.png", t, [
        ("fv_hat [N m s/rad]", "", [("fv_hat", th[:, 4], "-"),
                                    ("fv1 true", np.full_like(t, float(get(cfg, "arm.fv1"))), ":")]),
        ("fc_hat [N m]", "", [("fc_hat", th[:, 5], "-"),
                              ("fc1 true", np.full_like(t, float(get(cfg, "arm.fc1"))), ":")]),
    ], title="Fig. 5.14: estimated friction coefficients"))
    figs.append(plotting.stack_plot(out / "fig5_15_ideal_controller.png", ideal.t, [
        ("e1 [rad]", "", [("e1 (ideal (5.107))", ideal.e1, "-")]),
        ("tau1 [N m]", "", [("tau1 commanded", ideal.tau_cmd[:, 0], "-")]),
        ("tau2 [N m]", "", [("tau2 (elbow)", ideal.tau_applied[:, 1], "-")]),
    ], title="Fig. 5.15: ideal non-adaptive controller"))
    return figs


def experiment_metrics(cfg: Mapping[str, Any], ad: ClosedLoopTrace, ideal: ClosedLoopTrace) -> dict[str, Any]:
    """The Sec. 5.2.3 metrics of an adaptive and an ideal run (offline or over ROS alike).

    Keys: ``adaptive`` and ``ideal`` (:func:`tracking_metrics`), ``I_mean``,
    ``I_peak_to_peak``, ``d_amplitude`` (half peak-to-peak in phase 1),
    ``elbow_speed_phase1``/``2`` (means over ``sim.phase1_window``/``2``),
    ``estimates_in_box`` and the estimator summaries.
    """
    params = MegatorqueParams.from_config(cfg)
    first = 2.0 if ad.t[-1] >= 2.0 else 0.0  # a run shorter than one 2-s cycle is judged as a whole
    metrics: dict[str, Any] = {
        "adaptive": tracking_metrics(ad, after=first),
        "ideal": tracking_metrics(ideal, after=first),
        "metrics_after_s": first,
    }
    after = ad.t >= first - 1e-12
    metrics["I_mean"] = float(np.mean(ad.I_true[after]))
    metrics["I_peak_to_peak"] = float(np.ptp(ad.I_true[after]))
    w1 = get(cfg, "sim.phase1_window")
    w2 = get(cfg, "sim.phase2_window")
    # A run shorter than a phase window (e.g. a few seconds over ROS) has no number for it: None.
    for key, amp_key, window in (("elbow_speed_phase1", "d_amplitude", w1),
                                 ("elbow_speed_phase2", "d_amplitude_phase2", w2)):
        if ad.t[-1] + float(ad.t[1] - ad.t[0]) < float(window[1]) - 1e-9:  # the run must cover the window
            metrics[key] = metrics[amp_key] = None
            continue
        speed, mask = _window_mean(ad, ad.qd[:, 1], window)
        metrics[key] = speed
        metrics[amp_key] = 0.5 * float(np.ptp(ad.d_true[mask]))
    metrics["elbow_peak_speed"] = float(np.max(np.abs(ad.qd_meas[:, 1])))
    metrics["rated_max_speed"] = params.max_speed_rad
    lower = np.asarray(get(cfg, "estimator.lower"), dtype=float)
    upper = np.asarray(get(cfg, "estimator.upper"), dtype=float)
    if ad.theta_hat is None or ad.theta_star is None:
        raise ConfigError("experiment metrics need the adaptive run's estimates (theta_hat, theta_star)")
    metrics["estimates_in_box"] = bool(np.all((ad.theta_hat > lower) & (ad.theta_hat < upper)))
    metrics["estimate_min"] = ad.theta_hat.min(axis=0).tolist()
    metrics["estimate_max"] = ad.theta_hat.max(axis=0).tolist()
    metrics["window_resets"] = ad.resets
    metrics["projection_retractions"] = ad.retractions
    metrics["I_hat_mean"] = float(np.mean(ad.theta_star[after, 0]))
    metrics["d_hat_rms_error"] = float(np.sqrt(np.mean((ad.theta_star[after, 1] - ad.d_true[after]) ** 2)))
    window = float(get(cfg, "estimator.window"))
    metrics["local_polynomial_fit"] = {
        "window": window,
        "phase1": local_polynomial_fit(ad, params, window, w1) if metrics["elbow_speed_phase1"] is not None else None,
        "phase2": local_polynomial_fit(ad, params, window, w2) if metrics["elbow_speed_phase2"] is not None else None,
    }
    metrics["fc_hat_final"] = float(ad.theta_star[-1, 3])
    metrics["fv_hat_final"] = float(ad.theta_star[-1, 2])
    return metrics


def experiment_comparison(cfg: Mapping[str, Any], metrics: Mapping[str, Any]) -> list[Comparison]:
    """Our Sec. 5.2.3 numbers next to the thesis's (from :func:`experiment_metrics`)."""
    w1 = get(cfg, "sim.phase1_window")
    w2 = get(cfg, "sim.phase2_window")
    return [
        Comparison("adaptive peak |e1| after 2 s [rad]", metrics["adaptive"]["peak_abs_e1"], 0.04,
                   "thesis's experiment; the simulation has no unmodelled dynamics", relation="<"),
        Comparison("ideal peak |e1| after 2 s [rad]", metrics["ideal"]["peak_abs_e1"], None,
                   "thesis: slightly smaller than adaptive"),
        Comparison("I(t) mean [kg m^2]", metrics["I_mean"], 3.15, "(5.103)"),
        Comparison("I(t) peak-to-peak [kg m^2]", metrics["I_peak_to_peak"], 0.11, "(5.103)"),
        Comparison("d(t) amplitude, tau2 = 4 N m [N m]", metrics["d_amplitude"], 50.0, "half peak-to-peak (5.104)"),
        Comparison("elbow speed, tau2 = 4 N m [rad/s]", metrics["elbow_speed_phase1"], 20.0, f"mean over {w1} s"),
        Comparison("elbow speed, tau2 = 3 N m [rad/s]", metrics["elbow_speed_phase2"], 6.0, f"mean over {w2} s"),
        Comparison("adaptive peak |tau1| after 2 s [N m]", metrics["adaptive"]["peak_abs_tau1"], 240.0,
                   "rated base torque", relation="<"),
    ]


experiment_figures = _figures


def simulate(cfg: Mapping[str, Any], out_dir: Path | None) -> ScenarioResult:
    """Run Sec. 5.2.3 offline: adaptive, ideal, Gamma_1 = 0 and faster-adaptation runs; Figs. 5.9-5.15 (``out_dir``)."""
    ad = run_closed_loop(cfg, "adaptive")
    progress.update(0.25)
    ideal = run_closed_loop(cfg, "ideal")
    progress.update(0.4)
    metrics = experiment_metrics(cfg, ad, ideal)
    lower = np.asarray(get(cfg, "estimator.lower"), dtype=float)
    upper = np.asarray(get(cfg, "estimator.upper"), dtype=float)

    notes = []
    if bool(get(cfg, "sim.compare_no_adaptation")):
        n_coef = len(get(cfg, "estimator.gamma1"))
        frozen = run_closed_loop(_with_gamma1(cfg, [0.0] * n_coef), "adaptive")
        progress.update(0.55)
        fast_gain = get(cfg, "sim.fast_gamma1")
        fast = run_closed_loop(_with_gamma1(cfg, fast_gain), "adaptive")
        progress.update(0.7)
        after = float(metrics["metrics_after_s"])  # 0 for a run shorter than the first 2-s cycle
        metrics["no_adaptation"] = tracking_metrics(frozen, after=after)
        fm = tracking_metrics(fast, after=after)
        assert fast.theta_hat is not None
        fm["gamma1"] = list(fast_gain)
        fm["estimates_in_box"] = bool(np.all((fast.theta_hat > lower) & (fast.theta_hat < upper)))
        fm["projection_retractions"] = fast.retractions
        metrics["fast_adaptation"] = fm
        base = metrics["no_adaptation"]
        metrics["adaptation_effect"] = {
            "printed_gains_rms_ratio": metrics["adaptive"]["rms_e1"] / base["rms_e1"],
            "printed_gains_peak_ratio": metrics["adaptive"]["peak_abs_e1"] / base["peak_abs_e1"],
            "fast_gains_rms_ratio": fm["rms_e1"] / base["rms_e1"],
            "fast_gains_peak_ratio": fm["peak_abs_e1"] / base["peak_abs_e1"],
        }
        documented_gain = get(cfg, "sim.documented_gamma1")
        documented = run_closed_loop(_with_gamma1(cfg, documented_gain), "adaptive")
        progress.update(0.85)
        metrics["adaptation_off"] = adaptation_off_metrics(
            frozen, [(list(get(cfg, "estimator.gamma1")), ad), (list(documented_gain), documented)],
            lower, upper, labels=("printed", "documented"), after=after,
        )
        metrics["adaptation_off"]["printed"]["I0_drift_terms"] = inertia_drift_terms(ad, cfg, after=after)
        notes.append(
            "ratios < 1 mean the estimator improves tracking over Gamma_1 = 0: "
            f"printed Gamma_1 rms ratio {metrics['adaptation_effect']['printed_gains_rms_ratio']:.3f}, "
            f"fast Gamma_1 {metrics['adaptation_effect']['fast_gains_rms_ratio']:.3f}, "
            f"documented Gamma_1 {metrics['adaptation_off']['documented']['rms_ratio']:.3f}"
        )

    figures = [] if out_dir is None else experiment_figures(cfg, ad, ideal, out_dir)
    comparison = experiment_comparison(cfg, metrics)
    return ScenarioResult(metrics=metrics, comparison=comparison, figures=figures, notes=notes)


# ------------------------------------------------------------------------------ over ROS
def _driver(setup: RuntimeSetup, params: Mapping[str, Any]) -> Any:
    """The simulated arm behind the drive (plant parameter ``velocity_trip_rev_s``: 0 = rated 3 rev/s)."""
    from ..drivers.megatorque import SimulatedMegatorque

    cfg = setup.cfg
    trip = float(params.get("velocity_trip_rev_s", 0.0)) or float(get(cfg, "drive.max_speed_rev_s"))
    return SimulatedMegatorque(ArmSimulator.from_config(cfg), get(cfg, "sim.x0"), dt=setup.period,
                               effort_limits=get(cfg, "arm.tau_max"), velocity_trip=trip * 2.0 * np.pi)


def _observer(setup: RuntimeSetup, params: Mapping[str, Any]) -> Any:
    """The joint-velocity observer (observer parameters velocity_bandwidth, use_model, max_gap_periods)."""
    from ..estimation.joint_velocity_observer import JointVelocityObserver
    from ..pipelines.megatorque import ArmVelocityObserver

    inner = JointVelocityObserver.from_config(setup.cfg, bandwidth=float(params.get("velocity_bandwidth", 60.0)),
                                              use_model=bool(params.get("use_model", True)))
    return ArmVelocityObserver(inner, max_periods=int(params.get("max_gap_periods", 50)))


def _adaptive_estimator(setup: RuntimeSetup, params: Mapping[str, Any]) -> Any:
    """Projected gradient (5.93) with resetting (5.96)."""
    from ..estimation.base_link_estimator import BaseLinkEstimator
    from ..pipelines.megatorque import ArmEstimator

    return ArmEstimator(BaseLinkEstimator.from_config(setup.cfg))


def _identifier(algorithm: Literal["ls", "gradient"]) -> Any:
    def make(setup: RuntimeSetup, params: Mapping[str, Any]) -> Any:
        """Identification by modified LS (5.50)-(5.53) or gradient (5.69) (config section ``identification``)."""
        from ..estimation.base_link_identification import BaseLinkIdentifier
        from ..pipelines.megatorque import ArmIdentifier

        return ArmIdentifier(BaseLinkIdentifier.from_config(setup.cfg, algorithm=algorithm))

    return make


def _adaptive_law(setup: RuntimeSetup) -> Any:
    from ..controllers.mechanical import AdaptiveBaseController
    from ..pipelines.megatorque import ArmAdaptiveLaw

    return ArmAdaptiveLaw(AdaptiveBaseController.from_config(setup.cfg), ElbowTorqueSchedule.from_config(setup.cfg))


def _ideal_law(setup: RuntimeSetup) -> Any:
    from ..controllers.mechanical import IdealBaseController
    from ..pipelines.megatorque import ArmIdealLaw

    return ArmIdealLaw(IdealBaseController.from_config(setup.cfg), ElbowTorqueSchedule.from_config(setup.cfg))


def trace_from_logs(logs: RunLogs, cfg: Mapping[str, Any]) -> ClosedLoopTrace:
    """The offline ``ClosedLoopTrace`` of what the plant and the estimator logged in one ROS run."""
    n = len(logs.stamp)
    q = logs.truth_columns(("q[0]", "q[1]"))
    qd = logs.truth_columns(("qd[0]", "qd[1]"))
    t = logs.t
    tau_cmd = np.asarray(logs.commanded[:n], dtype=float)
    params = MegatorqueParams.from_config(cfg)
    applied = np.clip(tau_cmd, -np.asarray(params.tau_max), np.asarray(params.tau_max))
    traj = DesiredTrajectory.from_config(cfg)
    th = ts = None
    if logs.estimate_layout is not None and logs.estimates:
        rows, found = RunLogs.aligned(logs.estimates, logs.stamp, len(logs.estimate_layout))
        if found == n:
            th = logs.estimate_layout.fields(rows, BASE_LINK_COEFFS)
            ts = logs.estimate_layout.fields(rows, THETA_STAR)
    return ClosedLoopTrace(
        t=t, q=q, qd=qd, q_meas=np.asarray(logs.position, dtype=float), qd_meas=np.asarray(logs.velocity, dtype=float),
        qd1_desired=traj.amplitude * np.sin(traj.omega * t), tau_cmd=tau_cmd, tau_applied=applied,
        I_true=np.asarray(base_link_inertia(params, q[:, 1]), dtype=float),
        d_true=np.asarray(base_link_disturbance(params, q[:, 1], qd[:, 0], qd[:, 1], applied[:, 1]), dtype=float),
        theta_hat=th, theta_star=ts,
    )


def observer_velocity_errors(logs: RunLogs) -> dict[str, Any]:
    """RMS velocity error vs the true q̇ of the observer and of the drive (after the first 0.1 s)."""
    if "qd[0]" not in logs.truth_labels or not logs.observer:
        return {}
    qd_true = logs.truth_columns(("qd[0]", "qd[1]"))
    idx = [i for i, s in enumerate(logs.stamp.tolist()) if s in logs.observer]
    rows = np.array([logs.observer[float(logs.stamp[i])] for i in idx])
    qd_obs = ARM_OBSERVER.fields(rows, ("qd_hat[0]", "qd_hat[1]"))
    qd_drive = np.asarray(logs.velocity, dtype=float)[idx]
    skip = round(0.1 / logs.dt)
    e_obs = qd_obs[skip:] - qd_true[idx][skip:]
    e_drv = qd_drive[skip:] - qd_true[idx][skip:]
    rms_o = np.sqrt(np.mean(e_obs**2, axis=0))
    rms_d = np.sqrt(np.mean(e_drv**2, axis=0))
    return {
        "velocity_rms_error_observer": rms_o.tolist(),
        "velocity_rms_error_drive": rms_d.tolist(),
        "velocity_error_ratio_drive_over_observer": (rms_d / rms_o).tolist(),
    }


def law_metrics(logs: RunLogs, cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The offline simulation's keys for the law that ran, from one ROS run's logs."""
    tr = trace_from_logs(logs, cfg)
    kind = RUNTIME.law_name(logs.law)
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
    metrics["observer"] = observer_velocity_errors(logs)
    return metrics


#: Timing keys of the companion (ideal-law) run reported next to the main run's.
COMPANION_TIMING = ("rate_hz", "missed_ticks", "latency_p50_ms", "latency_p99_ms", "latency_max_ms", "wall_time_s")


def ros_result(run: RunFn, cfg: Mapping[str, Any], out_dir: Path) -> ScenarioResult:
    """Sec. 5.2.3 over ROS: the adaptive run (recorded) and the ideal run, the offline metrics and figures.

    A user-chosen single law (controller parameter ``law`` = ideal) reports that run's metrics only.
    """
    main = run()
    progress.update(0.5, "megatorque: ideal-controller run")
    if RUNTIME.law_name(main.law) != "adaptive":
        single = ScenarioResult(metrics={**law_metrics(main.logs, cfg), **main.timing})
        if main.bag is not None:
            single.artifacts["bag"] = main.bag
        return single
    trace = trace_from_logs(main.logs, cfg)
    ideal = run(overrides={"controller": {"law": "ideal"}}, record=False)
    ideal_trace = trace_from_logs(ideal.logs, cfg)
    metrics: dict[str, Any] = experiment_metrics(cfg, trace, ideal_trace)
    metrics.update(main.timing)
    metrics["observer"] = observer_velocity_errors(main.logs)
    metrics["ideal_run"] = {k: ideal.timing.get(k) for k in COMPANION_TIMING}
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = experiment_figures(cfg, trace, ideal_trace, out_dir)
    result = ScenarioResult(metrics=metrics, comparison=experiment_comparison(cfg, metrics), figures=figures)
    if main.bag is not None:
        result.artifacts["bag"] = main.bag
    return result


def replay_errors(logs: RunLogs) -> dict[str, Any]:
    """Replayed estimates and observer velocities against a bag's ground truth (``lipschitz-ctl replay``).

    ``I_hat_rms_error``, ``d_hat_rms_error`` after the first 2 s; ``velocity_rms_error_observer`` and
    ``velocity_rms_error_drive`` (per joint) after the first 0.1 s.
    """
    out: dict[str, Any] = {}
    if not len(logs.stamp):
        return out
    stamps = logs.stamp.tolist()
    t = logs.stamp - logs.stamp[0]
    after = t >= 2.0 - 1e-9
    if logs.estimates and logs.estimate_layout is not None and np.any(after):
        E = np.array([logs.estimates[s] for s in stamps])
        truth = logs.truth_columns(("I", "d"))
        est = logs.estimate_layout.fields(E, ("I_hat", "d_hat"))
        for j, key in enumerate(("I_hat_rms_error", "d_hat_rms_error")):
            out[key] = float(np.sqrt(np.mean((est[after, j] - truth[after, j]) ** 2)))
    if logs.observer:
        O = ARM_OBSERVER.fields(np.array([logs.observer[s] for s in stamps]), ("qd_hat[0]", "qd_hat[1]"))
        skip = t >= 0.1
        qd = logs.truth_columns(("qd[0]", "qd[1]"))
        out["velocity_rms_error_observer"] = np.sqrt(np.mean((O[skip] - qd[skip]) ** 2, axis=0)).tolist()
        out["velocity_rms_error_drive"] = np.sqrt(np.mean((logs.velocity[skip] - qd[skip]) ** 2, axis=0)).tolist()
    return out


#: The ROS runtime of Sec. 5.2.3 (entry point ``lipschitz_ctl.runtimes: megatorque``).
RUNTIME = ScenarioRuntime(
    name=NAME,
    joint_names=("base", "elbow"),
    control_period=lambda cfg: float(get(cfg, "drive.control_period")),
    effort_limits=lambda cfg: tuple(float(v) for v in get(cfg, "arm.tau_max")),
    make_driver=_driver,
    make_observer=_observer,
    observer_layout=ARM_OBSERVER,
    laws={
        "adaptive": LawSpec(_adaptive_law, ("joint_states", "estimate"), "(5.79) + (5.97) with the estimate"),
        "ideal": LawSpec(_ideal_law, ("joint_states",), "(5.107) + (5.109)"),
    },
    estimators={"adaptive": _adaptive_estimator, "ls": _identifier("ls"), "gradient": _identifier("gradient")},
    estimate_layout=ARM_ESTIMATE,
    node_params_file="megatorque_nodes.yaml",
    default_seconds=30.0,
    ros_result=ros_result,
    replay_errors=replay_errors,
)


SCENARIOS = [
    Scenario(
        name=NAME,
        summary="NSK Megatorque base link, time-varying I(t), d(t): adaptive (5.79) vs ideal (5.107) (Figs. 5.9-5.15)",
        section="Sec. 5.2.3",
        simulate=simulate,
    )
]
