"""Example 2.1 (Sec. 2.6): flexible-link robot — design and the two simulations.

The offline simulation is the thesis's continuous-time loop (plant (2.59) and
observer (2.50) integrated together). ``sim.sampled: true`` runs instead the
sampled-data loop the ROS nodes run: at t_k = k·dt the controller reads
y_k = Cx(t_k), applies u_k (0, or −K x̂_k), the observer advances x̂ over
[t_k, t_k + dt) with y_k, u_k held, and the plant is integrated over the same
interval with ``plant_substeps`` RK4 steps.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import progress
from ..config import get
from ..controllers.output_feedback import OutputFeedbackController
from ..design.lipschitz_constant import check_lipschitz_constant
from ..design.lipschitz_design import (
    ControllerProcedure,
    ObserverProcedure,
    controller_procedure,
    observer_procedure,
)
from ..estimation.lipschitz_observer import LipschitzObserver
from ..integrators import rk4_step
from ..models.flexible_link import FlexibleLinkModel
from ..pipelines.flexible_link import FLEXIBLE_LINK_OBSERVER
from ..runtime.spec import LawSpec, RunFn, RunLogs, RuntimeSetup, ScenarioRuntime
from ..validation import as_vector
from .base import Comparison, Scenario, ScenarioResult

FloatArray = NDArray[np.float64]
NAME = "flexible-link"
MATRIX_KEYS = ("P_o", "L_prime", "L", "P_c", "K_prime", "K")


@dataclass(frozen=True)
class FlexibleLinkDesign:
    """Both halves of the Example 2.1 design."""

    model: FlexibleLinkModel
    observer: ObserverProcedure
    controller: ControllerProcedure


def _opt_matrix(value: Any) -> FloatArray | None:
    return None if value is None else np.asarray(value, dtype=float)


def build_design(cfg: Mapping[str, Any]) -> FlexibleLinkDesign:
    """Run Sec. 2.5 on the Example 2.1 data in ``cfg`` (see config/flexible-link.yaml)."""
    model = FlexibleLinkModel.from_config(get(cfg, "model"))
    oc = get(cfg, "observer")
    cc = get(cfg, "controller")
    L1 = _opt_matrix(oc.get("L1"))
    obs = observer_procedure(
        model.A,
        model.C,
        float(oc["gamma_prime"]),
        eps=float(oc["eps"]),
        eta=float(oc["eta"]),
        poles=None if L1 is not None else oc["poles"],
        L1=L1,
        T=np.diag(as_vector("observer.T", oc["T"], size=4)),
        solution=oc.get("solution", "antistabilizing"),
    )
    K1 = _opt_matrix(cc.get("K1"))
    ctl = controller_procedure(
        model.A,
        model.B,
        float(cc["gamma_prime"]),
        eta=float(cc["eta"]),
        poles=None if K1 is not None else cc["poles"],
        K1=K1,
        T=np.diag(as_vector("controller.T", cc["T"], size=4)),
        solution=cc.get("solution", "antistabilizing"),
    )
    return FlexibleLinkDesign(model=model, observer=obs, controller=ctl)


def _lipschitz_checks(d: FlexibleLinkDesign, cfg: Mapping[str, Any]) -> dict[str, float]:
    lc = cfg.get("lipschitz_check", {"box": np.pi, "samples": 400})
    box = float(lc["box"]) * np.ones(4)
    out = {}
    for key, proc in (("observer", d.observer), ("controller", d.controller)):
        gp = float(get(cfg, f"{key}.gamma_prime"))
        est = check_lipschitz_constant(
            d.model.phi, gp, -box, box, samples=int(lc["samples"]), transform=proc.T
        )
        out[f"gamma_prime_{key}_estimate"] = est.gamma
    return out


def design(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """``lipschitz-ctl design flexible-link``: δ's, P_o, L′, L, P_c, K′, K and the conditions."""
    d = build_design(cfg)
    o, c = d.observer, d.controller
    return {
        "delta_o": o.design.delta,
        "delta_c": c.design.delta,
        "P_o": o.design.P,
        "L_prime": o.design.L_prime,
        "L": o.L,
        "P_c": c.design.P,
        "K_prime": c.design.K_prime,
        "K": c.K,
        "L1": o.L1,
        "K1": c.K1,
        "observer_poles": sorted(o.placed_poles.real.tolist()),
        "controller_poles": sorted(c.placed_poles.real.tolist()),
        "conditions": {
            "(2.48)": {"lhs": o.design.gamma**2 + o.design.eta, "rhs": o.design.delta**2,
                       "satisfied": o.design.margin > 0},
            "(2.56)": {"lhs": c.design.gamma**2 + c.design.eta, "rhs": c.design.delta**2,
                       "satisfied": c.design.margin > 0},
        },
        "residuals": {"(2.49)": o.design.residual, "(2.57)": c.design.residual},
        "lipschitz": _lipschitz_checks(d, cfg),
    }


def design_comparison(result: Mapping[str, Any], thesis: Mapping[str, Any]) -> list[Comparison]:
    """Rows of ours vs printed for δ's and each matrix (relative Frobenius error in the note)."""
    rows = [
        Comparison("δ(A′, √(γ′²+ε_o)/‖C′‖ C′)", float(result["delta_o"]), float(thesis["delta_o"])),
        Comparison("δ(A′ᵀ, √(γ′²+η_c)/‖B′‖ B′ᵀ)", float(result["delta_c"]), float(thesis["delta_c"])),
    ]
    for key in MATRIX_KEYS:
        ours = np.asarray(result[key], dtype=float)
        printed = np.asarray(thesis[key], dtype=float)
        rel = float(np.linalg.norm(ours - printed) / np.linalg.norm(printed))
        rows.append(
            Comparison(f"‖{key}‖_F", float(np.linalg.norm(ours)), float(np.linalg.norm(printed)),
                       note=f"rel. Frobenius error of the matrix {rel:.2e}")
        )
    return rows


# ----------------------------------------------------------------------------- simulation


@dataclass
class Trajectory:
    """Sampled run: times, true states, estimates, inputs."""

    t: FloatArray
    x: FloatArray
    x_hat: FloatArray
    u: FloatArray


def simulate_loop(
    model: FlexibleLinkModel,
    controller: OutputFeedbackController,
    *,
    x0: FloatArray,
    t_final: float,
    dt: float,
    plant_substeps: int,
    closed_loop: bool,
    sampled: bool = False,
) -> Trajectory:
    """Simulate plant (2.59) with observer (2.50) and u = −Kx̂ (2.37) or u = 0.

    ``sampled=False`` (the thesis's continuous-time setting): plant and
    observer are integrated together, RK4 on [x; x̂] with step dt/substeps,
    u = −Kx̂(t) continuous. ``sampled=True``: the loop the ROS nodes run —
    y and u held over each sample period (zero-order hold), which leaves an
    O(dt) floor on the estimation error while the plant keeps moving.
    """
    steps = round(t_final / dt)
    n = model.n
    nu = model.B.shape[1]
    xs = np.empty((steps + 1, n))
    xh = np.empty((steps + 1, n))
    us = np.empty((steps + 1, nu))
    x = x0.astype(float).copy()
    h = dt / plant_substeps
    obs = controller.observer
    K = controller.K if closed_loop else np.zeros((nu, n))

    def joint(tt: float, z: FloatArray) -> FloatArray:
        xx, ee = z[:n], z[n:]
        uu = -K @ ee
        return np.concatenate([model.rhs(tt, xx, uu), obs.rhs(tt, ee, model.output(xx), uu)])

    for k in range(steps + 1):
        t = k * dt
        if k % 500 == 0:
            progress.update(k / steps)
        xs[k] = x
        xh[k] = obs.x_hat
        if not sampled:
            us[k] = -K @ obs.x_hat
            if k == steps:
                break
            z = np.concatenate([x, obs.x_hat])
            for j in range(plant_substeps):
                z = rk4_step(joint, t + j * h, z, h)
            x, obs.x_hat = z[:n], z[n:].copy()
            continue
        y = model.output(x)
        if closed_loop:
            u = controller.step(t, dt, y)
        else:
            u = np.zeros(nu)
            obs.step(t, dt, y, u)
        us[k] = u
        if k == steps:
            break
        def f(tt: float, xx: FloatArray, u_held: FloatArray = u) -> FloatArray:
            return model.rhs(tt, xx, u_held)

        for j in range(plant_substeps):
            x = rk4_step(f, t + j * h, x, h)
    return Trajectory(t=np.arange(steps + 1, dtype=float) * dt, x=xs, x_hat=xh, u=us)


def settle_time(t: FloatArray, norm: FloatArray, threshold: float) -> float | None:
    """First time after which ``norm`` stays below ``threshold`` (None if it never does)."""
    above = np.nonzero(norm >= threshold)[0]
    if above.size == 0:
        return float(t[0])
    last = int(above[-1])
    return None if last + 1 >= t.size else float(t[last + 1])


def trajectory_metrics(traj: Trajectory, settle_fraction: float) -> dict[str, Any]:
    """final_norm_x, final_norm_x_error (at t_final) and t_settle_x."""
    nx = np.linalg.norm(traj.x, axis=1)
    ne = np.linalg.norm(traj.x - traj.x_hat, axis=1)
    return {
        "final_norm_x": float(nx[-1]),
        "final_norm_x_error": float(ne[-1]),
        "t_settle_x": settle_time(traj.t, nx, settle_fraction * nx[0]),
        "t_final": float(traj.t[-1]),
    }


def make_controller(d: FlexibleLinkDesign, x_hat0: FloatArray) -> OutputFeedbackController:
    """Observer (2.50) with L (2.51) and u = −Kx̂ (2.37) with K (2.58)."""
    m = d.model
    obs = LipschitzObserver(m.A, m.B, m.C, d.observer.L, m.phi, x_hat0)
    return OutputFeedbackController(d.controller.K, obs)


def flexible_link_figures(runs: Mapping[str, Trajectory], out: Path) -> list[Path]:
    """Figures 2.1-2.2 (``observer_only`` run) and 2.3-2.4 (``output_feedback`` run), for the runs given."""
    from .plotting import new_figure, plot_pair, save

    figs = []
    specs = [
        ("observer_only", "u = 0", 1, (0, 1)),
        ("observer_only", "u = 0", 2, (2, 3)),
        ("output_feedback", "u = −Kx̂", 3, (0, 1)),
        ("output_feedback", "u = −Kx̂", 4, (2, 3)),
    ]
    labels = {
        0: ("θ_m", "motor angle θ_m [rad]"),
        1: ("ω_m", "motor speed ω_m [rad/s]"),
        2: ("θ_l", "link angle θ_l [rad]"),
        3: ("ω_l", "link speed ω_l [rad/s]"),
    }
    for run, ctl, num, idx in specs:
        if run not in runs:
            continue
        tr = runs[run]
        part = "motor" if idx[0] == 0 else "link"
        fig, axes = new_figure(2, title=f"Figure 2.{num}: Example 2.1, {part} states and estimates ({ctl})")
        for ax, i in zip(axes, idx, strict=True):
            name, ylabel = labels[i]
            plot_pair(ax, tr.t, tr.x[:, i], tr.x_hat[:, i], label=name, est_label=f"{name} estimate", ylabel=ylabel)
        figs.append(save(fig, out / f"figure_2_{num}.png"))
    return figs


def simulate(cfg: Mapping[str, Any], out: Path | None) -> ScenarioResult:
    """``lipschitz-ctl simulate flexible-link``: Sec. 2.6's two runs, Figures 2.1–2.4 (into ``out``), metrics."""
    d = build_design(cfg)
    sc = get(cfg, "sim")
    x0 = as_vector("sim.x0", sc["x0"], size=4)
    xh0 = as_vector("sim.xhat0", sc["xhat0"], size=4)
    runs = {
        name: simulate_loop(
            d.model,
            make_controller(d, xh0),
            x0=x0,
            t_final=float(sc["t_final"]),
            dt=float(sc["dt"]),
            plant_substeps=int(sc["plant_substeps"]),
            closed_loop=closed,
            sampled=bool(sc.get("sampled", False)),
        )
        for name, closed in (("observer_only", False), ("output_feedback", True))
    }
    frac = float(sc["settle_fraction"])
    metrics: dict[str, Any] = {k: trajectory_metrics(v, frac) for k, v in runs.items()}
    des = design(cfg)
    metrics["design"] = {k: des[k] for k in ("delta_o", "delta_c", "K", "L", "conditions")}
    comparison = design_comparison(des, get(cfg, "thesis"))
    o, f = metrics["observer_only"], metrics["output_feedback"]
    comparison += [
        Comparison("‖x(10 s)‖, u = 0", o["final_norm_x"], None, "thesis: converges very slowly"),
        Comparison("‖x(10 s)‖, u = −Kx̂", f["final_norm_x"], None, "thesis: converges rapidly"),
        Comparison("‖x − x̂‖(10 s), u = −Kx̂", f["final_norm_x_error"], None, "thesis: estimates converge"),
    ]
    figures = [] if out is None else flexible_link_figures(runs, out)
    return ScenarioResult(metrics=metrics, comparison=comparison, figures=figures)


# ------------------------------------------------------------------------------ over ROS
def _driver(setup: RuntimeSetup, params: Mapping[str, Any]) -> Any:
    """The flexible link (2.59) integrated with ``sim.plant_substeps`` RK4 steps per period; y = [θ_m, ω_m]."""
    import math

    from ..drivers.simulated_model import SimulatedModelDriver
    from ..models.flexible_link import STATE_NAMES

    cfg = setup.cfg
    model = FlexibleLinkModel.from_config(get(cfg, "model"))  # the plant needs no design
    return SimulatedModelDriver(
        model.rhs, model.C, get(cfg, "sim.x0"), joint_names=RUNTIME.joint_names, position_rows=[0],
        velocity_rows=[1], effort_limits=[math.inf], dt=setup.period, substeps=int(get(cfg, "sim.plant_substeps")),
        state_labels=STATE_NAMES,
    )


def _observer(setup: RuntimeSetup, params: Mapping[str, Any]) -> Any:
    """Observer (2.50) with the run's design (observer parameter ``max_gap_periods``)."""
    from ..pipelines.flexible_link import FlexibleLinkObserver

    x_hat0 = np.asarray(get(setup.cfg, "sim.xhat0"), dtype=float)
    return FlexibleLinkObserver(make_controller(setup.design, x_hat0).observer,
                                max_periods=int(params.get("max_gap_periods", 50)))


def _output_feedback_law(setup: RuntimeSetup) -> Any:
    from ..pipelines.flexible_link import OutputFeedbackLaw

    return OutputFeedbackLaw(make_controller(setup.design, np.zeros(4)))


def trajectory_from_logs(logs: RunLogs) -> Trajectory:
    """The offline ``Trajectory`` (t, x, x̂, u) of one ROS run (x̂ NaN where the observer published nothing)."""
    n = len(logs.stamp)
    x_hat, _ = RunLogs.aligned(logs.observer, logs.stamp, len(FLEXIBLE_LINK_OBSERVER))
    return Trajectory(t=logs.t, x=np.asarray(logs.truth, dtype=float), x_hat=x_hat,
                      u=np.asarray(logs.commanded[:n], dtype=float))


def ros_result(run: RunFn, cfg: Mapping[str, Any], out_dir: Path) -> ScenarioResult:
    """Example 2.1 over ROS: the output-feedback loop at the nodes' rate (Figures 2.3-2.4 from the run)."""
    main = run()
    traj = trajectory_from_logs(main.logs)
    metrics = {"output_feedback": trajectory_metrics(traj, float(get(cfg, "sim.settle_fraction"))), **main.timing}
    out_dir.mkdir(parents=True, exist_ok=True)
    result = ScenarioResult(metrics=metrics, figures=flexible_link_figures({"output_feedback": traj}, out_dir))
    if main.bag is not None:
        result.artifacts["bag"] = main.bag
    return result


def replay_errors(logs: RunLogs) -> dict[str, Any]:
    """Replayed x̂ against a bag's ground truth x: ``x_hat_error_initial`` and ``x_hat_error_final`` (2-norm)."""
    from ..models.flexible_link import STATE_NAMES

    if not len(logs.stamp) or not logs.observer:
        return {}
    O = np.array([logs.observer[s] for s in logs.stamp.tolist()])
    X = logs.truth_columns(STATE_NAMES)
    x_hat = FLEXIBLE_LINK_OBSERVER.fields(O, FLEXIBLE_LINK_OBSERVER.labels)
    return {"x_hat_error_final": float(np.linalg.norm(x_hat[-1] - X[-1])),
            "x_hat_error_initial": float(np.linalg.norm(x_hat[0] - X[0]))}


#: The ROS runtime of Example 2.1 (entry point ``lipschitz_ctl.runtimes: flexible-link``); the Sec. 2.5
#: design is computed once per run (``prepare``) and shared by the plant, observer and controller.
RUNTIME = ScenarioRuntime(
    name=NAME,
    joint_names=("motor",),
    control_period=lambda cfg: float(get(cfg, "sim.dt")),
    effort_limits=lambda cfg: (float("inf"),),
    make_driver=_driver,
    make_observer=_observer,
    observer_layout=FLEXIBLE_LINK_OBSERVER,
    laws={"output_feedback": LawSpec(_output_feedback_law, ("observer",), "u = -K x_hat (2.37)")},
    node_params_file="flexible_link_nodes.yaml",
    default_seconds=10.0,
    ros_result=ros_result,
    prepare=build_design,
    replay_errors=replay_errors,
)


SCENARIOS = [
    Scenario(
        name=NAME,
        summary="flexible-link robot: Lipschitz observer + output feedback (Figs. 2.1-2.4)",
        section="Example 2.1 (Sec. 2.6)",
        design=design,
        simulate=simulate,
    )
]
