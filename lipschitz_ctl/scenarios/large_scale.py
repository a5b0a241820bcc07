"""Chapter 3 scenarios: decentralized output feedback of large-scale systems.

* ``large-scale-are``: Example 3.1 by the ARE route (§3.4.2) — γ, Pᵢ, P̃ᵢ, Kᵢ,
  Lᵢ and the conditions (3.64)/(3.71); Figures 3.3/3.4 with 100L₁, 10L₂.
* ``large-scale-lmi``: Example 3.1 by the two-step LMI route (§3.4.1) — K_D,
  L_D, γᵢ, βᵢ, the certified α; the printed K_D, L_D certified by (3.21);
  Figures 3.1/3.2.
* ``large-scale-diverging``: Example 3.1's structure with lightly damped
  subsystems whose open loop diverges at α = 0.2; the LMI design certifies
  and stabilizes it; the ARE route's largest certified α is reported.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..config import get
from ..controllers.decentralized import DecentralizedController
from ..design.decentralized import AreTuning, LargeScaleSystem, are_conditions, design_are, largest_alpha_are
from ..design.decentralized.are_route import prefeedback_gains
from ..design.decentralized.system import split_block_diag
from ..errors import ConfigError, LipschitzCtlError
from ..integrators import rk4_step
from ..models.large_scale import LargeScalePlant, example_3_1, lightly_damped
from . import plotting
from .base import Comparison, Scenario, ScenarioResult

if TYPE_CHECKING:
    from ..design.decentralized.lmi_route import LmiOptions

FloatArray = NDArray[np.float64]

#: Values printed in §3.4 (Example 3.1).
THESIS_ARE: dict[str, Any] = {
    "gamma": 0.4,
    "P1": [[0.93171, 0.00798], [0.00798, 0.00614]],
    "Pt1": [[1.6912, 0.01144], [0.01144, 0.01163]],
    "P2": [[0.78946, 0.66216, 0.03058], [0.66216, 0.8394, 0.0378], [0.03058, 0.0378, 0.00927]],
    "Pt2": [[0.43093, 0.38521, 0.00547], [0.38521, 0.61093, 0.01494], [0.00547, 0.01494, 0.00853]],
    "K1": [[-0.00798, -0.00614]],
    "K2": [[-0.03058, -0.03780, -0.00927]],
    "L1": [[0.14882], [-0.14645]],
    "L2": [[0.33579], [-0.2157], [0.1625]],
}
THESIS_LMI: dict[str, Any] = {
    "K_D": [[1.4162, 0.02399, 0, 0, 0], [0, 0, 0.00411, 0.00635, 0.00023]],
    "L_D": [[0.12752, 0], [-0.70268, 0], [0, 0.25635], [0, 0.10646], [0, -1.1093]],
    "M_bar_D": [[6.9444, -0.00219, 0, 0, 0], [0, 0, 0.02921, 0.05512, -0.01157]],
    "Y": [
        [5.0306, -7.50042, 0, 0, 0],
        [-7.5004, 442.7348, 0, 0, 0],
        [0, 0, 64.4923, -36.8027, -8.94841],
        [0, 0, -36.8027, 32.8764, -10.34002],
        [0, 0, -8.94841, -10.34, 387.4311],
    ],
    "gamma_i": [38.2554, 6.9444],
    "beta_i": [0.5227, 0.5628],
    "alpha": 0.2,
}


# ------------------------------------------------------------------ building
def _alpha_pair(cfg: Mapping[str, Any]) -> tuple[float, float]:
    al = get(cfg, "plant.alpha")
    if not isinstance(al, Sequence) or len(al) != 2:
        raise ConfigError(f"plant.alpha must list two interconnection bounds, got {al!r}")
    return float(al[0]), float(al[1])


def plant_from_config(cfg: Mapping[str, Any], *, variant: str) -> LargeScalePlant:
    """Example 3.1 (``variant="example"``) or its lightly damped variant (``"diverging"``)."""
    if variant == "example":
        return example_3_1(_alpha_pair(cfg))
    if variant == "diverging":
        return lightly_damped(
            zeta=float(get(cfg, "plant.zeta")),
            omega=float(get(cfg, "plant.omega")),
            real_pole=float(get(cfg, "plant.real_pole")),
            alpha=_alpha_pair(cfg),
        )
    raise ConfigError(f"unknown plant variant {variant!r}")


def system_of(plant: LargeScalePlant) -> LargeScaleSystem:
    """The validated design data (3.1)/(3.2) of a plant."""
    return LargeScaleSystem.from_matrices(plant.A, plant.B, plant.C, plant.alpha, plant.H)


def tunings_from_config(items: Any, where: str) -> list[AreTuning]:
    """AreTuning per subsystem from a YAML list of mappings."""
    if not isinstance(items, Sequence) or isinstance(items, str):
        raise ConfigError(f"{where} must be a list of per-subsystem mappings")
    out = []
    keys = ("eta", "eta_tilde", "eps", "eps1", "eps2", "eps3", "amplification")
    for k, item in enumerate(items):
        if not isinstance(item, Mapping):
            raise ConfigError(f"{where}[{k}] must be a mapping, got {item!r}")
        unknown = set(item) - set(keys)
        if unknown:
            raise ConfigError(f"{where}[{k}]: unknown keys {sorted(unknown)}; known {list(keys)}")
        vals = {key: float(v) for key, v in item.items()}
        try:
            out.append(
                AreTuning(
                    eta=vals["eta"], eta_tilde=vals["eta_tilde"], eps=vals["eps"],
                    eps1=vals.get("eps1", 1.0), eps2=vals.get("eps2", 1.0), eps3=vals.get("eps3", 1.0),
                    amplification=vals.get("amplification", 1.0),
                )
            )
        except KeyError as exc:
            raise ConfigError(f"{where}[{k}] is missing {exc.args[0]!r}") from exc
    return out


def lmi_options(cfg: Mapping[str, Any], *, margin: float | None = None) -> LmiOptions:
    """LmiOptions from the ``lmi`` section."""
    from ..design.decentralized.lmi_route import LmiOptions  # cvxpy: the [lmi] extra

    lc = get(cfg, "lmi")
    return LmiOptions(
        margin=float(lc["margin"] if margin is None else margin),
        margin_step2=float(lc["margin_step2"]),
        definiteness=float(lc["definiteness"]),
        bounded=bool(lc["bounded"]),
        alpha_bar=float(lc["alpha_bar"]),
        beta_bar=float(lc["beta_bar"]),
        solvers=tuple(str(s) for s in lc["solvers"]),
    )


# ---------------------------------------------------------------- simulation
@dataclass
class Trace:
    """A closed-loop run: time, state, estimate and inputs (rows per sample)."""

    t: FloatArray
    x: FloatArray
    xhat: FloatArray
    u: FloatArray
    diverged: bool

    @property
    def norm_x(self) -> FloatArray:
        """‖x(t)‖."""
        return np.asarray(np.linalg.norm(self.x, axis=1), dtype=float)

    @property
    def norm_error(self) -> FloatArray:
        """‖x(t) − x̂(t)‖."""
        return np.asarray(np.linalg.norm(self.x - self.xhat, axis=1), dtype=float)


def simulate_loop(
    plant: LargeScalePlant,
    K_blocks: Sequence[FloatArray],
    L_blocks: Sequence[FloatArray],
    *,
    t_final: float,
    dt: float,
    x0: float,
    xhat0: float,
    record_every: int = 1,
    blowup: float = np.inf,
) -> Trace:
    """Plant (3.1) with h(t, x) of the model, under the decentralized (3.43)/(3.44).

    Every control period dt: each local controller gets only its own yᵢ and
    returns uᵢ; the plant is advanced by RK4 with u held. Zero gains give the
    open loop.
    """
    if dt <= 0 or t_final <= 0:
        raise ConfigError(f"sim.dt and sim.t_final must be > 0, got dt={dt}, t_final={t_final}")
    if record_every < 1:
        raise ConfigError(f"sim.record_every must be >= 1, got {record_every}")
    h = plant.interconnection()
    off = plant.offsets
    ctrl = DecentralizedController.from_gains(
        plant.A, plant.B, plant.C, K_blocks, L_blocks,
        xhat0=[np.full(k, float(xhat0)) for k in plant.sizes],
    )
    import scipy.linalg as sla

    AD = np.asarray(sla.block_diag(*plant.A), dtype=float)
    BD = np.asarray(sla.block_diag(*plant.B), dtype=float)
    x = plant.x0(x0)
    steps = round(t_final / dt)
    ts, xs, xhs, us = [], [], [], []
    diverged = False
    for k in range(steps + 1):
        t = k * dt
        ys = [plant.C[i] @ x[off[i] : off[i + 1]] for i in range(len(plant.A))]
        xh = ctrl.xhat()
        u_list = ctrl.step(t, dt, ys)
        u = np.concatenate(u_list)
        if k % record_every == 0 or k == steps:
            ts.append(t)
            xs.append(x.copy())
            xhs.append(xh)
            us.append(u.copy())
        if k == steps:
            break
        x = rk4_step(_plant_rhs(AD, BD @ u, h), t, x, dt)
        if not np.all(np.isfinite(x)) or float(np.linalg.norm(x)) > blowup:
            diverged = True
            ts.append(t + dt)
            xs.append(np.where(np.isfinite(x), x, np.nan))
            xhs.append(ctrl.xhat())
            us.append(u.copy())
            break
    return Trace(np.array(ts), np.array(xs), np.array(xhs), np.array(us), diverged)


def _plant_rhs(AD: FloatArray, Bu: FloatArray, h: Any) -> Any:
    """ẋ = A_Dx + B_Du + h(t, x) with u held (3.7)."""

    def f(t: float, x: FloatArray) -> FloatArray:
        return np.asarray(AD @ x + Bu + h(t, x), dtype=float)

    return f


def _sim_args(cfg: Mapping[str, Any]) -> dict[str, Any]:
    sc = get(cfg, "sim")
    return {
        "t_final": float(sc["t_final"]),
        "dt": float(sc["dt"]),
        "x0": float(get(cfg, "plant.x0")),
        "xhat0": float(get(cfg, "plant.xhat0")),
        "record_every": int(sc.get("record_every", 1)),
        "blowup": float(sc.get("blowup", np.inf)),
    }


def trace_metrics(tr: Trace) -> dict[str, Any]:
    """Final/peak norms of a run."""
    nx = tr.norm_x
    ne = tr.norm_error
    return {
        "t_final": float(tr.t[-1]),
        "norm_x0": float(nx[0]),
        "final_norm_x": float(nx[-1]),
        "final_norm_error": float(ne[-1]),
        "peak_norm_x": float(np.nanmax(nx)),
        "peak_abs_u": [float(np.nanmax(np.abs(tr.u[:, j]))) for j in range(tr.u.shape[1])],
        "converged": bool(not tr.diverged and nx[-1] < 1e-2 * nx[0]),
        "diverged": bool(tr.diverged or nx[-1] > nx[0]),
    }


def decentralized_gains(cfg: Mapping[str, Any], route: str) -> tuple[LargeScalePlant, list[FloatArray],
                                                                       list[FloatArray]]:
    """Example 3.1's plant and the per-subsystem gains Kᵢ (3.43), Lᵢ (3.44) of ``route`` (``are`` or ``lmi``).

    The gains the offline ``simulate`` of ``large-scale-<route>`` runs with (ARE: the amplified Lᵢ).
    """
    if route == "are":
        plant, _system, d = _are_design(cfg)
        return plant, [s.K for s in d.subsystems], [s.L for s in d.subsystems]
    if route == "lmi":
        plant = plant_from_config(cfg, variant="example")
        _system, dl = _lmi_design(cfg, plant)
        ns = list(plant.sizes)
        ms = [b.shape[1] for b in plant.B]
        ps = [c.shape[0] for c in plant.C]
        return (plant, split_block_diag(dl.K_D, ms, ns, name="K_D"), split_block_diag(dl.L_D, ns, ps, name="L_D"))
    raise ConfigError(f"decentralized route must be 'are' or 'lmi', got {route!r}")


# ------------------------------------------------------------------- figures
def _subsystem_figure(tr: Trace, plant: LargeScalePlant, i: int, path: Path, *, title: str) -> Path:
    """Figure 3.1-3.4 layout: each state of subsystem i with its estimate, then uᵢ."""
    import matplotlib.pyplot as plt

    off = plant.offsets
    n_i = plant.sizes[i]
    panels = n_i + 1
    if n_i <= 2:
        fig, axs = plt.subplots(panels, 1, figsize=(8.0, 2.6 * panels), sharex=True, squeeze=False)
        axes = list(axs[:, 0])
    else:
        rows = (panels + 1) // 2
        fig, axs = plt.subplots(rows, 2, figsize=(11.0, 3.0 * rows), sharex=True, squeeze=False)
        axes = list(axs.ravel())
    fig.suptitle(title)
    for k in range(n_i):
        name = f"x{i + 1}{k + 1}"
        plotting.plot_pair(
            axes[k], tr.t, tr.x[:, off[i] + k], tr.xhat[:, off[i] + k],
            label=name, est_label=f"estimate x̂{i + 1}{k + 1}", ylabel=f"{name} [-]",
        )
    ax_u = axes[n_i]
    ax_u.plot(tr.t, tr.u[:, i], "-", lw=1.2, label=f"u{i + 1}")
    ax_u.set_ylabel(f"u{i + 1} [-]")
    ax_u.grid(True, alpha=0.3)
    ax_u.legend(loc="best", fontsize=8)
    for ax in axes[panels:]:
        ax.set_visible(False)
    for ax in axes[:panels]:
        ax.set_xlabel("time t [s]")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# ---------------------------------------------------------------- ARE route
def _are_design(cfg: Mapping[str, Any]) -> tuple[LargeScalePlant, LargeScaleSystem, Any]:
    plant = plant_from_config(cfg, variant="example")
    system = system_of(plant)
    tunings = tunings_from_config(get(cfg, "design.tunings"), "design.tunings")
    return plant, system, design_are(system, tunings)


def design_large_scale_are(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """``design large-scale-are``: γ, P1, Pt1, P2, Pt2, K1, K2, L1, L2 (3.56, unamplified), conditions."""
    _plant, system, d = _are_design(cfg)
    return _are_result(cfg, system, d)


def _are_result(cfg: Mapping[str, Any], system: LargeScaleSystem, d: Any) -> dict[str, Any]:
    """The ARE design as a dict, with the (3.21) certificate of its gains when ``certificate.enabled``."""
    out: dict[str, Any] = d.as_dict()
    if bool(cfg.get("certificate", {}).get("enabled", False)):
        from ..design.decentralized import certify_gains  # cvxpy: the [lmi] extra

        cert = certify_gains(system, d.K_D, d.L_D, margin=float(get(cfg, "certificate.margin")))
        out["certificate_3_21"] = cert.as_dict()
    return out


def are_comparison(result: Mapping[str, Any]) -> list[Comparison]:
    """Ours vs §3.4.2 entry by entry (P, P̃, L to 1e-5; K to the printed digits)."""
    rows = [Comparison("γ (3.53)", float(result["gamma"]), THESIS_ARE["gamma"])]
    for key in ("P1", "Pt1", "P2", "Pt2", "K1", "K2", "L1", "L2"):
        ours = np.asarray(result[key], dtype=float)
        printed = np.asarray(THESIS_ARE[key], dtype=float)
        for idx in np.ndindex(printed.shape):
            if key.startswith("P") and idx[0] > idx[1]:
                continue  # symmetric
            diff = abs(float(ours[idx]) - float(printed[idx]))
            rows.append(
                Comparison(f"{key}{list(idx)}", float(ours[idx]), float(printed[idx]), note=f"abs. diff {diff:.1e}")
            )
    return rows


def simulate_large_scale_are(cfg: Mapping[str, Any], out: Path | None) -> ScenarioResult:
    """Figures 3.3/3.4 (into ``out``; none if ``None``): Example 3.1 under the ARE design with 100L₁ and 10L₂."""
    plant, system, d = _are_design(cfg)
    res = _are_result(cfg, system, d)
    tr = simulate_loop(plant, [s.K for s in d.subsystems], [s.L for s in d.subsystems], **_sim_args(cfg))
    zero_K = [np.zeros((b.shape[1], b.shape[0])) for b in plant.B]
    zero_L = [np.zeros((c.shape[1], c.shape[0])) for c in plant.C]
    tr_ol = simulate_loop(plant, zero_K, zero_L, **_sim_args(cfg))
    figs = [] if out is None else [
        _subsystem_figure(tr, plant, 0, out / "figure_3_3.png",
                          title="Figure 3.3: Example 3.1, subsystem 1 (3.77), ARE route, observer gain 100 L1"),
        _subsystem_figure(tr, plant, 1, out / "figure_3_4.png",
                          title="Figure 3.4: Example 3.1, subsystem 2 (3.78), ARE route, observer gain 10 L2"),
    ]
    metrics: dict[str, Any] = {
        "design": res,
        "closed_loop": trace_metrics(tr),
        "open_loop": trace_metrics(tr_ol),
        "amplification": [s.L[0, 0] / s.L_nominal[0, 0] for s in d.subsystems],
    }
    rows = are_comparison(res)
    rows.append(Comparison("‖x(T)‖ closed loop", metrics["closed_loop"]["final_norm_x"], None,
                           "thesis: x and x̂ converge to zero"))
    rows.append(Comparison("‖x(T)‖ open loop (u = 0)", metrics["open_loop"]["final_norm_x"], None,
                           "Example 3.1 converges in open loop too (Hurwitz A_i, small α)"))
    notes = [
        "conditions: " + "; ".join(
            f"{c['name']} sub {c['subsystem']}: {'ok' if c['satisfied'] else 'FAILS'} ({c['lhs']:.4g} {c['relation']} "
            f"{c['rhs']:.4g})" for c in res["conditions"] if c["required"]
        ),
    ]
    return ScenarioResult(metrics=metrics, comparison=rows, figures=figs, notes=notes)


# ---------------------------------------------------------------- LMI route
def _lmi_design(cfg: Mapping[str, Any], plant: LargeScalePlant) -> tuple[LargeScaleSystem, Any]:
    from ..design.decentralized import design_lmi  # cvxpy: the [lmi] extra

    system = system_of(plant)
    return system, design_lmi(system, lmi_options(cfg))


def design_large_scale_lmi(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """``design large-scale-lmi``: K_D, L_D, gamma_i, beta_i, alpha_certified, status, margins; certificates."""
    from ..design.decentralized import certify_gains  # cvxpy: the [lmi] extra
    from ..design.decentralized.lmi_route import step1_matrix

    plant = plant_from_config(cfg, variant="example")
    system, d = _lmi_design(cfg, plant)
    out = d.as_dict()
    out["alpha"] = list(plant.alpha)
    out["certified_at_alpha"] = bool(np.all(np.asarray(plant.alpha) <= d.alpha_certified_i))
    if bool(cfg.get("certificate", {}).get("enabled", False)):
        m = float(get(cfg, "certificate.margin"))
        ours = certify_gains(system, d.K_D, d.L_D, margin=m)
        printed = certify_gains(system, THESIS_LMI["K_D"], THESIS_LMI["L_D"], margin=m)
        out["certificate_3_21"] = ours.as_dict()
        out["printed_gains_certificate_3_21"] = printed.as_dict()
        out["printed_gains_certified_at_alpha"] = printed.certifies(plant.alpha)
    Yp = np.asarray(THESIS_LMI["Y"], dtype=float)
    out["printed_step1_max_eig"] = float(np.max(np.linalg.eigvalsh(
        step1_matrix(system, 0.5 * (Yp + Yp.T), np.asarray(THESIS_LMI["M_bar_D"]), np.asarray(THESIS_LMI["gamma_i"]))
    )))
    return out


def simulate_large_scale_lmi(cfg: Mapping[str, Any], out: Path | None) -> ScenarioResult:
    """Figures 3.1/3.2 (into ``out``; none if ``None``): Example 3.1 under the LMI design and the printed gains."""
    plant = plant_from_config(cfg, variant="example")
    res = design_large_scale_lmi(cfg)
    system = system_of(plant)
    ns = list(plant.sizes)
    ms = [b.shape[1] for b in plant.B]
    ps = [c.shape[0] for c in plant.C]
    K_blocks = split_block_diag(res["K_D"], ms, ns, name="K_D")
    L_blocks = split_block_diag(res["L_D"], ns, ps, name="L_D")
    tr = simulate_loop(plant, K_blocks, L_blocks, **_sim_args(cfg))
    tr_printed = simulate_loop(
        plant,
        split_block_diag(THESIS_LMI["K_D"], ms, ns, name="printed K_D"),
        split_block_diag(THESIS_LMI["L_D"], ns, ps, name="printed L_D"),
        **_sim_args(cfg),
    )
    figs = [] if out is None else [
        _subsystem_figure(tr, plant, 0, out / "figure_3_1.png",
                          title="Figure 3.1: Example 3.1, subsystem 1 (3.77), LMI route"),
        _subsystem_figure(tr, plant, 1, out / "figure_3_2.png",
                          title="Figure 3.2: Example 3.1, subsystem 2 (3.78), LMI route"),
    ]
    metrics: dict[str, Any] = {
        "design": res,
        "closed_loop": trace_metrics(tr),
        "closed_loop_printed_gains": trace_metrics(tr_printed),
        "n": system.n,
    }
    rows = [
        Comparison("LMI status", None, None, f"ours: {res['status']} (thesis: solved)"),
        Comparison("α certified, ours (Remark 3.5, min_i 1/√(β_iγ_i))", res["alpha_certified"],
                   THESIS_LMI["alpha"], "thesis claims α = 0.2 certified"),
    ]
    for i in range(2):
        rows.append(Comparison(f"γ_{i + 1} (3.40)", float(res["gamma_i"][i]), THESIS_LMI["gamma_i"][i],
                               "printed LMI point is feasible but not optimal (DESIGN.md)"))
        rows.append(Comparison(f"β_{i + 1} (3.41)", float(res["beta_i"][i]), THESIS_LMI["beta_i"][i], ""))
        rows.append(Comparison(f"1/√(β_{i + 1}γ_{i + 1})", float(res["alpha_certified_i"][i]),
                               float(1 / np.sqrt(THESIS_LMI["beta_i"][i] * THESIS_LMI["gamma_i"][i])),
                               "thesis column from the printed γ_i, β_i"))
    if "printed_gains_certificate_3_21" in res:
        rows.append(Comparison("α certified by (3.21) for the printed K_D, L_D",
                               res["printed_gains_certificate_3_21"]["alpha_max"], THESIS_LMI["alpha"],
                               "fixed-gain check; thesis needs α = 0.2"))
        rows.append(Comparison("α certified by (3.21) for our K_D, L_D",
                               res["certificate_3_21"]["alpha_max"], None, "fixed-gain check"))
    rows.append(Comparison("λ_max(F_opt) (3.28) at the printed Y, M̄_D, γ_i", res["printed_step1_max_eig"], None,
                           "negative: the printed Step-1 point is feasible, with margin ≈ this"))
    rows.append(Comparison("(3.42) for subsystem 1 with the printed γ_1, β_1: min(1/√γ_1, 1/√(β_1γ_1))",
                           float(min(1 / np.sqrt(THESIS_LMI["gamma_i"][0]),
                                     1 / np.sqrt(THESIS_LMI["beta_i"][0] * THESIS_LMI["gamma_i"][0]))),
                           THESIS_LMI["alpha"], "printed numbers give 0.162 < α = 0.2: (3.42) as printed fails"))
    K_ours = np.asarray(res["K_D"])
    K_thesis = np.asarray(THESIS_LMI["K_D"])
    rows.append(Comparison("K_D[0,0]", float(K_ours[0, 0]), float(K_thesis[0, 0]),
                           "not reproducible: the printed point is not the optimum"))
    rows.append(Comparison("‖x(T)‖ closed loop, our gains", metrics["closed_loop"]["final_norm_x"], None,
                           "thesis: converges"))
    rows.append(Comparison("‖x(T)‖ closed loop, printed gains", metrics["closed_loop_printed_gains"]["final_norm_x"],
                           None, "thesis: converges"))
    notes = [
        f"LMI margins: λ_max(F_opt) = {res['margins']['max_eig_step1']:.3g}, Step 2 "
        f"{res['margins']['max_eig_step2']:.3g}, (3.21) at α_cert {res['margins']['max_eig_closed_loop_3_21']:.3g}",
    ]
    return ScenarioResult(metrics=metrics, comparison=rows, figures=figs, notes=notes)


# --------------------------------------------------------- diverging variant
def open_loop_linear_threshold(system: LargeScaleSystem, *, alpha_max: float, factor_at_origin: float = 1.0) -> float:
    """Smallest uniform α at which the open loop's linearization A_D + α·c·[H₁; …; H_N] loses stability.

    ``factor_at_origin`` c is the interconnection factor at x = 0 (cos(0) = 1 and
    ½(1 + cos 0) = 1). Beyond this α the origin of the open loop is unstable,
    so the open loop cannot converge (from almost every initial state).
    Returns ``alpha_max`` if stable on the whole range.
    """
    AD, Hs = system.A_D, system.H_stack

    def abscissa(a: float) -> float:
        return float(np.max(np.linalg.eigvals(AD + a * factor_at_origin * Hs).real))

    if abscissa(0.0) >= 0:
        return 0.0
    if abscissa(alpha_max) < 0:
        return alpha_max
    lo, hi = 0.0, alpha_max
    while hi - lo > 1e-9 * alpha_max:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if abscissa(mid) < 0 else (lo, mid)
    return hi


def _prefeedback_tunings(cfg: Mapping[str, Any], system: LargeScaleSystem) -> list[AreTuning]:
    pf = get(cfg, "are.prefeedback")
    base = tunings_from_config([pf["tuning"]], "are.prefeedback.tuning")[0]
    out = []
    for sub, pc, po in zip(system.subsystems, pf["controller_poles"], pf["observer_poles"], strict=True):
        Kb, Lb = prefeedback_gains(sub, pc, po)
        out.append(AreTuning(base.eta, base.eta_tilde, base.eps, base.eps1, base.eps2, base.eps3,
                             base.amplification, Kb, Lb))
    return out


def design_large_scale_diverging(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """``design large-scale-diverging``: open-loop thresholds and what each route certifies."""
    from ..design.decentralized import certify_gains, design_lmi  # cvxpy: the [lmi] extra

    plant = plant_from_config(cfg, variant="diverging")
    system = system_of(plant)
    alpha = float(max(plant.alpha))
    cert_margin = float(get(cfg, "certificate.margin"))
    zeros_K = np.zeros((sum(b.shape[1] for b in plant.B), system.n))
    zeros_L = np.zeros((system.n, sum(c.shape[0] for c in plant.C)))
    ol_cert = certify_gains(system, zeros_K, zeros_L, margin=cert_margin)
    a_lin = open_loop_linear_threshold(system, alpha_max=float(get(cfg, "threshold.alpha_max")))
    d = design_lmi(system, lmi_options(cfg))
    lmi_cert = certify_gains(system, d.K_D, d.L_D, margin=cert_margin)
    sweep = []
    for m in get(cfg, "lmi.margin_sweep"):
        try:  # the configured margin's design is d already
            ds = d if float(m) == lmi_options(cfg).margin else design_lmi(system, lmi_options(cfg, margin=float(m)))
            sweep.append({"margin": float(m), "status": ds.status, "alpha_certified": ds.alpha_certified})
        except LipschitzCtlError as exc:
            sweep.append({"margin": float(m), "status": f"failed: {exc}", "alpha_certified": 0.0})
    a_max = float(get(cfg, "are.alpha_search_max"))
    plain = tunings_from_config(get(cfg, "are.plain"), "are.plain")
    pre = _prefeedback_tunings(cfg, system)
    are_plain = largest_alpha_are(system, plain, alpha_max=a_max, rtol=1e-3)
    are_pre = largest_alpha_are(system, pre, alpha_max=a_max, rtol=1e-3)
    ok_plain, conds_plain = are_conditions(system, plain)
    ok_pre, conds_pre = are_conditions(system, pre)
    return {
        "alpha": list(plant.alpha),
        "open_loop": {
            "alpha_linear_threshold": a_lin,
            "alpha_certified_3_21": ol_cert.alpha_max,
            "spectral_abscissa_at_alpha": float(
                np.max(np.linalg.eigvals(system.A_D + alpha * system.H_stack).real)
            ),
        },
        "lmi": {
            **{k: v for k, v in d.as_dict().items() if k in (
                "K_D", "L_D", "gamma_i", "beta_i", "alpha_certified", "alpha_certified_i", "status", "margins")},
            "certificate_3_21_alpha_max": lmi_cert.alpha_max,
            "certified_at_alpha": bool(alpha <= d.alpha_certified),
            "margin_sweep": sweep,
        },
        "are": {
            "largest_alpha_plain": are_plain,
            "largest_alpha_prefeedback": are_pre,
            "conditions_at_alpha_plain": {"all_hold": ok_plain, "conditions": [c.as_dict() for c in conds_plain]},
            "conditions_at_alpha_prefeedback": {"all_hold": ok_pre, "conditions": [c.as_dict() for c in conds_pre]},
            "certifies_a_diverging_case": bool(max(are_plain, are_pre) > a_lin),
        },
    }


def _diverging_figure(tr: Trace, tr_ol: Trace, res: Mapping[str, Any], alpha: float, out: Path) -> Path:
    """Open loop vs LMI design in one figure, the certified α's in the title."""
    import matplotlib.pyplot as plt

    ol = res["open_loop"]
    lmi = res["lmi"]
    fig, axes = plotting.new_figure(3, title=(
        f"Lightly damped Example 3.1 variant at α = {alpha:g}: open loop diverges, LMI design converges"), height=3.0)
    axes[0].semilogy(tr_ol.t, tr_ol.norm_x, "r-", lw=1.4,
                     label=f"open loop u = 0 (unstable for α > {ol['alpha_linear_threshold']:.3g})")
    axes[0].semilogy(tr.t, np.maximum(tr.norm_x, 1e-12), "b-", lw=1.4,
                     label=f"LMI design (certified α ≤ {lmi['alpha_certified']:.3g}; (3.21): "
                     f"{lmi['certificate_3_21_alpha_max']:.3g})")
    axes[0].semilogy(tr.t, np.maximum(tr.norm_error, 1e-12), "b--", lw=1.0, label="LMI design ‖x − x̂‖")
    axes[0].set_ylabel("‖x‖ [-]")
    axes[0].grid(True, alpha=0.3, which="both")
    axes[0].legend(loc="best", fontsize=8)
    axes[1].plot(tr_ol.t, tr_ol.x[:, 0], "r-", lw=1.2, label="x11 open loop")
    axes[1].set_ylabel("x11 [-]")
    axes[1].grid(True, alpha=0.3)
    axes[1].plot(tr.t, tr.x[:, 0], "b-", lw=1.2, label="x11 LMI design")
    axes[1].plot(tr.t, tr.xhat[:, 0], "c--", lw=1.0, label="x̂11 LMI design")
    axes[1].legend(loc="best", fontsize=8)
    axes[2].plot(tr.t, tr.u[:, 0], "-", lw=1.2, label="u1 (LMI design)")
    axes[2].plot(tr.t, tr.u[:, 1], "-", lw=1.2, label="u2 (LMI design)")
    axes[2].set_ylabel("u [-]")
    axes[2].grid(True, alpha=0.3)
    axes[2].legend(loc="best", fontsize=8)
    axes[0].set_title(
        f"ARE route certifies α ≤ {res['are']['largest_alpha_plain']:.3g} (plain), "
        f"≤ {res['are']['largest_alpha_prefeedback']:.3g} (Remark 3.7 pre-feedback + Remark 3.13); "
        f"open loop certified by (3.21) up to α = {ol['alpha_certified_3_21']:.3g}",
        fontsize=8,
    )
    fig_path = plotting.save(fig, out / "diverging_open_vs_designed.png")
    plt.close("all")
    return fig_path


def simulate_large_scale_diverging(cfg: Mapping[str, Any], out: Path | None) -> ScenarioResult:
    """Open loop vs LMI design on the diverging variant, in one figure with the certificate values (``out``)."""
    plant = plant_from_config(cfg, variant="diverging")
    res = design_large_scale_diverging(cfg)
    ns = list(plant.sizes)
    ms = [b.shape[1] for b in plant.B]
    ps = [c.shape[0] for c in plant.C]
    lmi = res["lmi"]
    K_blocks = split_block_diag(lmi["K_D"], ms, ns, name="K_D")
    L_blocks = split_block_diag(lmi["L_D"], ns, ps, name="L_D")
    args = _sim_args(cfg)
    tr = simulate_loop(plant, K_blocks, L_blocks, **args)
    zero_K = [np.zeros((m, n)) for m, n in zip(ms, ns, strict=True)]
    zero_L = [np.zeros((n, p)) for n, p in zip(ns, ps, strict=True)]
    tr_ol = simulate_loop(plant, zero_K, zero_L, **args)
    ol = res["open_loop"]
    figures = [] if out is None else [_diverging_figure(tr, tr_ol, res, max(plant.alpha), out)]
    metrics = {
        "design": res,
        "closed_loop_lmi": trace_metrics(tr),
        "open_loop": trace_metrics(tr_ol),
    }
    rows = [
        Comparison("open loop: α where the linearization loses stability", ol["alpha_linear_threshold"], None,
                   "beyond it the open loop cannot converge"),
        Comparison("open loop: α certified by (3.21) with K = L = 0", ol["alpha_certified_3_21"], None, ""),
        Comparison("LMI route: α certified (Remark 3.5)", lmi["alpha_certified"], None,
                   f"status {lmi['status']}"),
        Comparison("LMI gains: α certified by (3.21)", lmi["certificate_3_21_alpha_max"], None, ""),
        Comparison("ARE route: largest α with (3.64)/(3.71) (plain)", res["are"]["largest_alpha_plain"], None, ""),
        Comparison("ARE route: largest α (pre-feedback + Remark 3.13)", res["are"]["largest_alpha_prefeedback"],
                   None, "below the open-loop threshold: too conservative here"),
        Comparison("‖x(T)‖ open loop", metrics["open_loop"]["final_norm_x"], None,
                   "diverged" if metrics["open_loop"]["diverged"] else "did not diverge"),
        Comparison("‖x(T)‖ LMI design", metrics["closed_loop_lmi"]["final_norm_x"], None,
                   "converged" if metrics["closed_loop_lmi"]["converged"] else "did not converge"),
    ]
    return ScenarioResult(metrics=metrics, comparison=rows, figures=figures, notes=[])


SCENARIOS = [
    Scenario(
        name="large-scale-are",
        summary="decentralized output feedback, ARE route (3.53)-(3.71) (Figs. 3.3-3.4)",
        section="Example 3.1 (Sec. 3.4.2)",
        design=design_large_scale_are,
        simulate=simulate_large_scale_are,
    ),
    Scenario(
        name="large-scale-lmi",
        summary="decentralized output feedback, two-step LMI route (3.40)-(3.41) (Figs. 3.1-3.2)",
        section="Example 3.1 (Sec. 3.4.1)",
        design=design_large_scale_lmi,
        simulate=simulate_large_scale_lmi,
    ),
    Scenario(
        name="large-scale-diverging",
        summary="lightly damped Example 3.1 variant: open loop diverges, LMI design certifies and stabilizes",
        section="Chapter 3 (beyond Example 3.1)",
        design=design_large_scale_diverging,
        simulate=simulate_large_scale_diverging,
    ),
]
