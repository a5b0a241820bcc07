"""Chapter 4 scenarios: Example 4.1 (reduction), 4.2 (regulation), 4.3 (LuGre link).

* ``example-4-1`` (design only): the modified form (4.14)-(4.15) of a system
  with m = 2, p = 3 and diagonal B_z, in the three cases of Example 4.1
  (general, f_z ≡ 0, g_z12 ≡ 0); ``--json`` prints a list of the cases with q
  and the kept components of Z and Θ.
* ``example-4-2``: the adaptive law (4.36)-(4.38) on (4.49) as a
  continuous-time closed loop (plant and law integrated together with RK4),
  Figures 4.2-4.4 and the Lyapunov function (4.42) along the run.
* ``lugre-link``: tracking of sin(0.4πt) by the NSK base link with LuGre
  friction (4.50)-(4.55), as the sampled-data (2 ms) loop a digital
  controller runs, Figures 4.6-4.8, plus a measurement-noise run with and
  without the σ-modification (4.46).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import get
from ..controllers.adaptive_observer import (
    AdaptiveObserverController,
    ClosedLoopTrace,
    simulate_continuous,
    simulate_sampled,
)
from ..design.adaptive import (
    AdaptiveDesign,
    AdaptiveSystem,
    SinusoidReference,
    build_modified_form,
    check_a45,
    design_adaptive,
    gamma_matrix,
    implied_Q,
)
from ..errors import ConfigError, ValidationError
from ..models import example_4_2 as ex42
from ..models.lugre_link import LuGreLink
from ..validation import as_vector
from .base import Comparison, Scenario, ScenarioResult

FloatArray = NDArray[np.float64]


def _matrix(value: Any) -> FloatArray | None:
    return None if value is None else np.asarray(value, dtype=float)


# --------------------------------------------------------------- Example 4.1
def example_4_1_system(cfg: Mapping[str, Any], case: Mapping[str, Any]) -> AdaptiveSystem:
    """A representative system for Example 4.1: m = 2, p = 3, B_z diagonal.

    Every entry of G_z, f_z and f_θ is bounded away from zero except those the
    case sets to zero (``fz_zero``: f_z ≡ 0; ``gz12_zero``: g_z12 ≡ 0); with
    ``declare: structural`` those zeros are declared, with ``sampled`` they
    must be detected on the sampled states.
    """
    sc = get(cfg, "system")
    fz_zero = bool(case.get("fz_zero", False))
    gz12_zero = bool(case.get("gz12_zero", False))
    declare = str(case.get("declare", "sampled"))
    if declare not in ("structural", "sampled"):
        raise ConfigError(f"case {case.get('name')!r}: declare must be 'structural' or 'sampled', got {declare!r}")

    def G_z(x: FloatArray) -> FloatArray:
        return np.array(
            [
                [1.0 + x[0] ** 2, 0.0 if gz12_zero else 2.0 + np.sin(x[1])],
                [3.0 + np.cos(x[0]), 1.0 + x[1] ** 2],
                [2.0 + np.sin(x[0]) * np.cos(x[1]), 4.0 - np.cos(x[1])],
            ]
        )

    def f_z(x: FloatArray) -> FloatArray:
        return np.zeros(2) if fz_zero else np.array([2.0 + np.cos(x[0]), 1.0 + x[1] ** 2])

    structural = declare == "structural"
    return AdaptiveSystem(
        M=np.array([[0.0, 1.0], [0.0, 0.0]]),
        h=np.array([0.0, 1.0]),
        d=lambda x: np.sin(x[0]),
        f_theta=lambda x: np.array([1.0 + x[0] ** 2, 2.0 + np.cos(x[1]), 1.5 + np.sin(x[0])]),
        f_z=f_z,
        G_z=G_z,
        a_z=lambda x: np.array([x[0], x[1]]),
        B_z=lambda x: np.diag([-1.0 - x[0] ** 2, -2.0 - np.sin(x[1]) ** 2]),
        p=3,
        m=2,
        theta_sign=np.array([1.0, -1.0, 1.0]),
        gz_zero=((0, 1),) if (structural and gz12_zero) else (),
        fz_zero=(0, 1) if (structural and fz_zero) else (),
        sample_low=_matrix(sc.get("sample_low")),
        sample_high=_matrix(sc.get("sample_high")),
        n_samples=int(sc.get("n_samples", 128)),
        seed=int(sc.get("seed", 0)),
    )


def design_example_4_1(cfg: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The three cases of Example 4.1: q and the kept components of Z and Θ."""
    out: list[dict[str, Any]] = []
    for case in get(cfg, "cases"):
        system = example_4_1_system(cfg, case)
        form = build_modified_form(system)
        info = form.describe()
        a45 = check_a45(system, np.eye(2))
        out.append(
            {
                "case": case["name"],
                "declared_by": case.get("declare", "sampled"),
                "q": info["q"],
                "q_thesis": case.get("thesis_q"),
                "Z": info["Z"],
                "Theta": info["Theta"],
                "components": info["components"],
                "dropped": info["dropped"],
                "zeros_declared": info["zeros"]["declared"],
                "zeros_sampled": info["zeros"]["sampled"],
                "A4.5_margin_with_P_z_I": a45.margin,
            }
        )
    return out


# --------------------------------------------------------------- Example 4.2
def example_4_2_system(cfg: Mapping[str, Any]) -> AdaptiveSystem:
    """The system (4.49) with the sampling box of ``design``."""
    dc = get(cfg, "design")
    return AdaptiveSystem(
        M=ex42.M,
        h=ex42.h,
        d=ex42.d,
        f_theta=ex42.f_theta,
        f_z=ex42.f_z,
        G_z=ex42.G_z,
        a_z=ex42.a_z,
        B_z=ex42.B_z,
        p=ex42.P,
        m=ex42.NZ,
        theta_sign=as_vector("design.theta_sign", get(dc, "theta_sign"), size=2),
        sample_low=_matrix(dc.get("sample_low")),
        sample_high=_matrix(dc.get("sample_high")),
    )


def _design_from_cfg(system: AdaptiveSystem, dc: Mapping[str, Any], *, sigma: float | None = None) -> AdaptiveDesign:
    return design_adaptive(
        system,
        Q=get(dc, "Q"),
        P_z=get(dc, "P_z"),
        Q_z=dc.get("Q_z"),
        Gamma=get(dc, "Gamma"),
        c=dc.get("c"),
        poles=dc.get("poles"),
        sigma=float(dc.get("sigma", 0.0)) if sigma is None else sigma,
        keep=tuple(dc.get("keep", ()) or ()),
    )


def design_example_4_2(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Modified form, c, P of (4.39), Γ, P_Z and the A4.5 checks for Example 4.2."""
    return _design_from_cfg(example_4_2_system(cfg), get(cfg, "design")).as_dict()


def lyapunov_trace(
    ctl: AdaptiveObserverController, trace: ClosedLoopTrace, theta: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """V (4.42) and its analytic rate (4.45)/(4.47) at every recorded sample."""
    V = np.empty(trace.t.size)
    Vdot = np.empty(trace.t.size)
    for i, t in enumerate(trace.t):
        kw = {"theta_est": trace.theta_hat[i], "z_hat": trace.z_hat[i]}
        V[i] = ctl.lyapunov(float(t), trace.x[i], theta, trace.z[i], **kw)
        Vdot[i] = ctl.lyapunov_rate(float(t), trace.x[i], theta, trace.z[i], **kw)
    return V, Vdot


def run_example_4_2(cfg: Mapping[str, Any]) -> tuple[AdaptiveObserverController, ClosedLoopTrace, FloatArray]:
    """Design and simulate Example 4.2 as configured; returns (controller, trace, true θ)."""
    system = example_4_2_system(cfg)
    design = _design_from_cfg(system, get(cfg, "design"))
    sc = get(cfg, "sim")
    theta = as_vector("model.theta", get(cfg, "model.theta"), size=2)
    ctl = AdaptiveObserverController(design, theta_hat0=sc.get("theta_hat0"), z_hat0=sc.get("z_hat0"))
    trace = simulate_continuous(
        ctl,
        lambda t, x, z, u: ex42.plant_rhs(x, z, u, theta),
        get(sc, "x0"),
        get(sc, "z0"),
        t_final=float(get(sc, "t_final")),
        dt=float(get(sc, "dt")),
        record_every=int(sc.get("record_every", 1)),
    )
    return ctl, trace, theta


def simulate_example_4_2(cfg: Mapping[str, Any], out_dir: Path | None) -> ScenarioResult:
    """Figures 4.2-4.4 (into ``out_dir``; none if ``None``) and metrics for Example 4.2."""
    ctl, tr, theta = run_example_4_2(cfg)
    return example_4_2_result(cfg, ctl, tr, theta, out_dir)


def example_4_2_result(cfg: Mapping[str, Any], ctl: AdaptiveObserverController, tr: ClosedLoopTrace, theta: FloatArray,
                       out_dir: Path | None, *, loop: str = "continuous") -> ScenarioResult:
    """Metrics, comparison and Figures 4.2-4.4 of one Example 4.2 run (offline or over ROS: ``loop``)."""
    form = ctl.form
    Z = np.array([form.lift_z(z) for z in tr.z])
    z_err = np.linalg.norm(tr.z_hat - Z, axis=1)
    norm_x = np.linalg.norm(tr.x, axis=1)
    V, Vdot = lyapunov_trace(ctl, tr, theta)
    dV = np.diff(V)
    below = np.nonzero(norm_x < 1e-3)[0]
    settle = float(tr.t[below[0]]) if below.size and np.all(norm_x[below[0]:] < 1e-3) else None
    # Integrated analytic rate vs the change of V (trapezoid): an independent check of (4.45).
    vdot_int = np.concatenate([[0.0], np.cumsum(0.5 * (Vdot[1:] + Vdot[:-1]) * np.diff(tr.t))])
    info = form.describe()
    metrics: dict[str, Any] = {
        "final_norm_x": float(norm_x[-1]),
        "final_norm_Z_error": float(z_err[-1]),
        "max_abs_theta_hat": float(np.max(np.abs(tr.theta_hat))),
        "initial_norm_Z_error": float(z_err[0]),
        "time_norm_x_below_1e-3": settle,
        "final_theta_hat": ctl.full_theta(tr.theta_hat[-1]).tolist(),
        "theta_true_Theta": form.theta_vector(theta).tolist(),
        "V_initial": float(V[0]),
        "V_final": float(V[-1]),
        "max_V_increase": float(max(0.0, np.max(dV))),
        "V_rate_integral_error": float(np.max(np.abs((V - V[0]) - vdot_int))),
        "max_abs_u": float(np.max(np.abs(tr.u))),
        "q": form.q,
        "components": info["components"],
        "dropped": info["dropped"],
        "A4.5_margin": ctl.design.a45.margin,
        "P": ctl.design.feedback.P.tolist(),
    }
    figures = [] if out_dir is None else _figures_4_2(out_dir, tr, Z, ctl, V)
    comparison = [
        Comparison("q (dimension of Θ and Z)", float(form.q), 5.0,
                   "thesis layout kept with keep=['1*z2']; automatic reduction gives 4 (Z5 pairs with f_z2 ≡ 0)"),
        Comparison("final ‖x‖", float(norm_x[-1]), None, "thesis: x → 0 (Fig. 4.2), no number printed"),
        Comparison("final ‖Ẑ − Z‖", float(z_err[-1]), None, "thesis: Ẑ → Z (Fig. 4.3)"),
        Comparison("max |Θ̂|", float(np.max(np.abs(tr.theta_hat))), None, "thesis: Θ̂ bounded (Fig. 4.4)"),
        Comparison("max increase of V (4.42)", float(max(0.0, np.max(dV))), 0.0, "Theorem 4.1: V̇ ≤ 0"),
    ]
    notes = [
        "Q of (4.39) is not printed; we use Q = I (config design.Q). P sets the adaptation speed, so the "
        "size of Θ̂ in Fig. 4.4 depends on this choice; with Q = I Θ̂ stays small and converges to a "
        "constant ≠ Θ (Remark 4.7: no persistent excitation in regulation).",
        "The thesis keeps Z5 = z2 although f_z2 ≡ 0 (G55 = 0): Ẑ5 is then an open-loop copy of z2 "
        "and does not enter u or Θ̂; the automatic reduction would drop it (q = 4), same closed loop.",
        "Continuous-time closed loop (plant + law integrated jointly, RK4, dt = "
        f"{get(cfg, 'sim.dt')} s)." if loop == "continuous" else
        f"Sampled-data loop over the ROS nodes: u held over each {get(cfg, 'sim.dt')}-s period, estimator RK4 "
        "with the sample held (AdaptiveObserverController.step).",
    ]
    return ScenarioResult(metrics=metrics, comparison=comparison, figures=figures, notes=notes)


def _figures_4_2(
    out: Path, tr: ClosedLoopTrace, Z: FloatArray, ctl: AdaptiveObserverController, V: FloatArray
) -> list[Path]:
    from . import plotting  # lazily: matplotlib costs ~0.5 s of imports

    p = ctl.form.system.p
    comps = ctl.form.components
    obs = ctl.form.observed
    figs = [
        plotting.stack_plot(
            out / "fig4_2_x.png",
            tr.t,
            [("x [-]", "", [("x1", tr.x[:, 0], "-"), ("x2", tr.x[:, 1], "--")])],
            title="Fig. 4.2 (Example 4.2): state x(t) → 0",
        )
    ]
    panels = []
    for j in range(ctl.form.system.m):
        lines: list[tuple[str, FloatArray, str]] = [(f"true z{j + 1}", tr.z[:, j], "k-")]
        for col, i in enumerate(obs):
            if comps[i].j == j:
                lines.append((f"Ẑ{int(i) + 1} ({comps[i].label(p)})", tr.z_hat[:, col], "--"))
        panels.append((f"z{j + 1} [-]", "", lines))
    figs.append(plotting.stack_plot(out / "fig4_3_Z.png", tr.t, panels,
                                    title="Fig. 4.3 (Example 4.2): Z and its estimates Ẑ"))
    est = ctl.form.estimated
    figs.append(
        plotting.stack_plot(
            out / "fig4_4_theta.png",
            tr.t,
            [("Θ̂ [-]", "", [(f"Θ̂{int(i) + 1} ({comps[i].label(p)})", tr.theta_hat[:, k], "-")
                             for k, i in enumerate(est)])],
            title="Fig. 4.4 (Example 4.2): estimated parameters Θ̂ (bounded)",
        )
    )
    figs.append(
        plotting.stack_plot(out / "example_4_2_lyapunov.png", tr.t, [("V [-]", "", [("V(t) of (4.42)", V, "-")])],
                            title="Example 4.2: Lyapunov function (4.42) along the run (non-increasing)")
    )
    return figs


# --------------------------------------------------------------- Example 4.3
#: Units of θ₁ (bristle stiffness), θ₂ (micro-damping), θ₃ (viscous) in (4.52).
THETA_UNITS = ("N·m/rad", "N·m·s/rad", "N·m·s/rad")

def lugre_system(link: LuGreLink, dc: Mapping[str, Any]) -> AdaptiveSystem:
    """The link (4.53) as a system of class (4.13) in ζ = [s, ṡ]."""
    return AdaptiveSystem(
        M=link.M,
        h=link.h,
        d=link.d,
        f_theta=link.f_theta,
        f_z=link.f_z,
        G_z=link.G_z,
        a_z=link.a_z,
        B_z=link.B_z,
        p=3,
        m=1,
        theta_sign=as_vector("design.theta_sign", dc.get("theta_sign", [1.0, 1.0, 1.0]), size=3),
        sample_low=_matrix(dc.get("sample_low")),
        sample_high=_matrix(dc.get("sample_high")),
    )


def _lugre_parts(cfg: Mapping[str, Any]) -> tuple[LuGreLink, AdaptiveSystem, SinusoidReference]:
    link = LuGreLink.from_config(get(cfg, "model"))
    system = lugre_system(link, get(cfg, "design"))
    rc = get(cfg, "reference")
    return link, system, SinusoidReference(float(get(rc, "amplitude")), float(get(rc, "omega")))


def design_lugre(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Modified form (4.55), c, P (4.39) vs the printed P, Γ, P_Z for Example 4.3."""
    link, system, _ = _lugre_parts(cfg)
    dc = get(cfg, "design")
    design = _design_from_cfg(system, dc)
    out = design.as_dict()
    P_th = _matrix(dc.get("P_thesis"))
    if P_th is not None:
        out["P_thesis"] = P_th.tolist()
        out["max_abs_P_minus_thesis"] = float(np.max(np.abs(design.feedback.P - P_th)))
        out["Q_implied_by_printed_c_P"] = implied_Q(link.M, link.h, design.feedback.c, P_th).tolist()
    return out


def _variant(base: AdaptiveDesign, *, sigma: float | None, gamma: Any | None) -> AdaptiveDesign:
    """``base`` with another Γ (4.37) and/or σ (4.46): the modified form, c, P (4.39) and the A4.5 checks
    depend on neither, so they are not recomputed."""
    changes: dict[str, Any] = {}
    if gamma is not None:
        changes["Gamma"] = gamma_matrix(base.form, gamma)
    if sigma is not None:
        if not (np.isfinite(sigma) and sigma >= 0):
            raise ValidationError(f"sigma (4.46) must be >= 0, got {sigma}")
        changes["sigma"] = float(sigma)
    return replace(base, **changes)


def run_lugre(
    cfg: Mapping[str, Any], *, sigma: float | None = None, noise_std: Any | None = None, seed: int = 0,
    t_final: float | None = None, gamma: Any | None = None, base: AdaptiveDesign | None = None,
) -> tuple[AdaptiveObserverController, ClosedLoopTrace, SinusoidReference]:
    """Design and run the sampled-data LuGre loop; returns (controller, trace, reference).

    ``gamma`` replaces the configured Γ (e.g. a negligible Γ for the baseline
    without adaptation: Θ̂ stays at Θ̂(0) = 0, leaving feedback + feedforward).
    ``base``, the configured design of an earlier run, is reused instead of
    designing again (only Γ and σ change between the runs of :func:`simulate_lugre`).
    """
    link, system, ref = _lugre_parts(cfg)
    if base is not None:
        design = _variant(base, sigma=sigma, gamma=gamma)
    else:
        dc = dict(get(cfg, "design"))
        if gamma is not None:
            dc["Gamma"] = gamma
        design = _design_from_cfg(system, dc, sigma=sigma)
    sc = get(cfg, "sim")
    ctl = AdaptiveObserverController(design, theta_hat0=sc.get("theta_hat0"), z_hat0=sc.get("z_hat0"),
                                     reference=ref)
    trace = simulate_sampled(
        ctl,
        lambda t, x, z, u: link.plant_rhs(x, z, u),
        get(sc, "zeta0"),
        get(sc, "z0"),
        t_final=float(get(sc, "t_final")) if t_final is None else t_final,
        dt=float(get(sc, "dt")),
        plant_substeps=int(sc.get("plant_substeps", 1)),
        noise_std=noise_std,
        rng=np.random.default_rng(seed),
        record_every=int(sc.get("record_every", 1)),
    )
    return ctl, trace, ref


def _rms(v: FloatArray) -> float:
    return float(np.sqrt(np.mean(np.square(v)))) if v.size else float("nan")


def _drift_rate(t: FloatArray, th: FloatArray) -> float:
    """Least-squares slope of ‖Θ̂(t)‖ over the second half of a run."""
    half = t >= 0.5 * t[-1]
    return float(np.polyfit(t[half], np.linalg.norm(th[half], axis=1), 1)[0])


def lugre_tracking_metrics(cfg: Mapping[str, Any], ctl: AdaptiveObserverController, tr: ClosedLoopTrace,
                           ref: SinusoidReference) -> tuple[dict[str, Any], FloatArray, FloatArray, FloatArray]:
    """Tracking, observer and estimate metrics of one Example 4.3 run (offline or over ROS).

    Returns the metrics and x_d, e = x − x_d and the lifted true Z at the trace's times.
    """
    form = ctl.form
    sc = get(cfg, "sim")
    transient = float(sc.get("transient", 2.0))
    xd = np.array([ref.state(float(t)) for t in tr.t])
    e = tr.x - xd
    Z = np.array([form.lift_z(z) for z in tr.z])
    z_err = tr.z_hat - Z
    after = tr.t > transient
    dc = get(cfg, "design")
    P_th = _matrix(dc.get("P_thesis"))
    P = ctl.design.feedback.P
    metrics: dict[str, Any] = {
        "rms_e1_after_transient": _rms(e[after, 0]),
        "rms_e2_after_transient": _rms(e[after, 1]),
        "rms_z_error_after_transient": _rms(np.linalg.norm(z_err[after], axis=1)),
        "rms_z_error_after_transient_per_component": [_rms(z_err[after, k]) for k in range(form.q_z)],
        "rms_z_after_transient": _rms(tr.z[after, 0]),
        "max_abs_e1_after_transient": float(np.max(np.abs(e[after, 0]))),
        "max_abs_e1": float(np.max(np.abs(e[:, 0]))),
        "transient_s": transient,
        "final_theta_hat": tr.theta_hat[-1].tolist(),
        "theta_true": list(LuGreLink.from_config(get(cfg, "model")).theta),
        "max_abs_theta_hat": float(np.max(np.abs(tr.theta_hat))),
        "max_abs_u": float(np.max(np.abs(tr.u))),
        "q": form.q,
        "q_z": form.q_z,
        "components": form.describe()["components"],
        "P": P.tolist(),
        "max_abs_P_minus_thesis": None if P_th is None else float(np.max(np.abs(P - P_th))),
    }
    return metrics, xd, e, Z


def simulate_lugre(cfg: Mapping[str, Any], out_dir: Path | None) -> ScenarioResult:
    """Figures 4.6-4.8 (into ``out_dir``; none if ``None``), the noise/σ-modification comparison and metrics."""
    ctl, tr, ref = run_lugre(cfg)
    metrics, xd, e, Z = lugre_tracking_metrics(cfg, ctl, tr, ref)
    form = ctl.form
    sc = get(cfg, "sim")
    transient = float(sc.get("transient", 2.0))
    dc = get(cfg, "design")
    P_th = _matrix(dc.get("P_thesis"))
    P = ctl.design.feedback.P
    if sc.get("baseline_without_adaptation", False):
        _, trb, _ = run_lugre(cfg, gamma=1e-12, base=ctl.design)
        eb = trb.x - np.array([ref.state(float(t)) for t in trb.t])
        metrics["baseline_rms_e1_after_transient"] = _rms(eb[trb.t > transient, 0])
    nc = cfg.get("noise", {}) or {}
    noise_traces: dict[str, ClosedLoopTrace] = {}
    if nc.get("enabled", False):
        std = as_vector("noise.std", get(nc, "std"), size=2)
        seed = int(nc.get("seed", 0))
        T = float(get(nc, "t_final"))
        for label, sig in (("no_sigma", 0.0), ("sigma", float(get(nc, "sigma")))):
            _, trn, _ = run_lugre(cfg, sigma=sig, noise_std=std, seed=seed, t_final=T, base=ctl.design)
            noise_traces[label] = trn
            en = trn.x - np.array([ref.state(float(t)) for t in trn.t])
            a = trn.t > transient
            metrics[f"noise_{label}_max_abs_theta_hat"] = float(np.max(np.abs(trn.theta_hat)))
            metrics[f"noise_{label}_theta_hat_norm_drift_per_s"] = _drift_rate(trn.t, trn.theta_hat)
            metrics[f"noise_{label}_final_theta_hat"] = trn.theta_hat[-1].tolist()
            metrics[f"noise_{label}_rms_e1_after_transient"] = _rms(en[a, 0])
        metrics["noise_std"] = std.tolist()
        metrics["noise_sigma"] = float(get(nc, "sigma"))
    figures = [] if out_dir is None else _figures_lugre(out_dir, tr, xd, e, Z, ctl, noise_traces)
    comparison: list[Comparison] = []
    if P_th is not None:
        names = ("P11", "P12", "P21", "P22")
        for k, nm in enumerate(names):
            i, j = divmod(k, 2)
            comparison.append(Comparison(f"{nm} of (4.39) with Q = {dc['Q'][0][0]} I", float(P[i, j]),
                                         float(P_th[i, j]), "printed c, P imply Q = 50 I exactly"))
    comparison += [
        Comparison("q (dimension of Θ)", float(form.q), 3.0, "Θ = [θ1, θ2, θ3]"),
        Comparison("estimated Z entries", float(form.q_z), 2.0, "Z3 need not be estimated (g33 = 0)"),
        Comparison("RMS x1 after transient [rad]", metrics["rms_e1_after_transient"], None,
                   "thesis: experiment, Fig. 4.6 (no number printed)"),
    ]
    if "baseline_rms_e1_after_transient" in metrics:
        comparison.append(Comparison("RMS x1 after transient, Θ̂ frozen at 0 [rad]",
                                     metrics["baseline_rms_e1_after_transient"], None,
                                     "baseline: same feedback + feedforward, no adaptation"))
    notes = [
        "The thesis's Figs. 4.6-4.8 are hardware experiments; ours simulate (4.50)-(4.52) with our θ = "
        f"{metrics['theta_true']} (not printed: θ1 = σ so that steady friction = g(ṡ), θ2 below the "
        "LuGre passivity bound, θ3 viscous).",
        "(4.54a) omits the term M x_d − ẋ_d = h·(−J s̈_d); the law adds it to d (inertia feedforward "
        "J s̈_d), otherwise the error dynamics are not (4.55).",
        "Sampled-data loop: 2 ms control period (NSK, Sec. 5.2.3), estimator RK4 with the measurement held, "
        f"plant RK4 with {sc.get('plant_substeps', 1)} substeps.",
        "With the printed high gains (poles at −50) hᵀPx is small, so Θ̂ adapts slowly and does not reach θ "
        "within the run; tracking is dominated by the feedback (Remark 4.7: convergence of Θ̂ not claimed).",
    ]
    if "baseline_rms_e1_after_transient" in metrics:
        notes.append(
            f"Baseline with Θ̂ frozen at 0: RMS x1 {metrics['baseline_rms_e1_after_transient']:.4g} rad vs "
            f"{metrics['rms_e1_after_transient']:.4g} rad adaptive — with the printed c, P, Γ the adaptation "
            "does not measurably change the tracking error in this simulation."
        )
    if noise_traces:
        notes.append(
            f"Measurement noise std {metrics['noise_std']}: without σ-modification ‖Θ̂‖ drifts at "
            f"{metrics['noise_no_sigma_theta_hat_norm_drift_per_s']:.3g} /s; with σ = {metrics['noise_sigma']} "
            f"(4.46) at {metrics['noise_sigma_theta_hat_norm_drift_per_s']:.3g} /s."
        )
    return ScenarioResult(metrics=metrics, comparison=comparison, figures=figures, notes=notes)


def _figures_lugre(
    out: Path, tr: ClosedLoopTrace, xd: FloatArray, e: FloatArray, Z: FloatArray,
    ctl: AdaptiveObserverController, noise: Mapping[str, ClosedLoopTrace],
) -> list[Path]:
    from . import plotting  # lazily: matplotlib costs ~0.5 s of imports

    p = ctl.form.system.p
    comps = ctl.form.components
    figs = [
        plotting.stack_plot(
            out / "fig4_6_tracking.png",
            tr.t,
            [
                ("s_d [rad]", "", [("s_d = sin(0.4πt)", xd[:, 0], "-")]),
                ("x1 = s − s_d [rad]", "", [("position error x1", e[:, 0], "-")]),
                ("x2 = ṡ − ṡ_d [rad/s]", "", [("velocity error x2", e[:, 1], "-")]),
            ],
            title="Fig. 4.6 (Example 4.3): desired position and tracking errors",
        )
    ]
    lines: list[tuple[str, FloatArray, str]] = [("true z", tr.z[:, 0], "k-")]
    for col, i in enumerate(ctl.form.observed):
        lines.append((f"Ẑ{int(i) + 1} ({comps[i].label(p)})", tr.z_hat[:, col], "--"))
    figs.append(plotting.stack_plot(out / "fig4_7_z.png", tr.t, [("friction state z [rad]", "", lines)],
                                    title="Fig. 4.7 (Example 4.3): LuGre state z and its estimates"))
    figs.append(
        plotting.stack_plot(
            out / "fig4_8_theta.png",
            tr.t,
            [(f"Θ̂{k + 1} [{THETA_UNITS[comps[int(i)].block]}]", "",
              [(f"Θ̂{k + 1} ({comps[int(i)].label(p)})", tr.theta_hat[:, k], "-")])
             for k, i in enumerate(ctl.form.estimated)],
            title="Fig. 4.8 (Example 4.3): estimated parameters Θ̂",
        )
    )
    if noise:
        a, b = noise["no_sigma"], noise["sigma"]
        figs.append(
            plotting.stack_plot(
                out / "lugre_noise_theta_norm.png",
                a.t,
                [("‖Θ̂‖ [-]", "", [("σ = 0 (4.37)", np.linalg.norm(a.theta_hat, axis=1), "-"),
                                    ("σ-modification (4.46)", np.linalg.norm(b.theta_hat, axis=1), "--")])],
                title="Example 4.3 with measurement noise: parameter drift and σ-modification",
            )
        )
    return figs


SCENARIOS = [
    Scenario(
        name="example-4-1",
        summary="reduction of the modified form (4.14)-(4.15): q = 8, 6, 7",
        section="Example 4.1 (Sec. 4.5)",
        design=design_example_4_1,
    ),
    Scenario(
        name="example-4-2",
        summary="adaptive controller + observer (4.36)-(4.38), regulation (Figs. 4.2-4.4)",
        section="Example 4.2 (Sec. 4.5)",
        design=design_example_4_2,
        simulate=simulate_example_4_2,
    ),
    Scenario(
        name="lugre-link",
        summary="NSK base link with LuGre friction: adaptive tracking (Figs. 4.6-4.8)",
        section="Example 4.3 (Sec. 4.5)",
        design=design_lugre,
        simulate=simulate_lugre,
    ),
]
