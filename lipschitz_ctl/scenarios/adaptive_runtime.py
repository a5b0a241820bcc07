"""The ROS runtimes of Chapter 4: Example 4.2 (regulation) and Example 4.3 (LuGre link, tracking).

Nodes: the plant (the model behind the simulated-model driver; the measured state x as one
joint, position x[0], velocity x[1]), the estimator (Θ̂ (4.37)/(4.46), Ẑ (4.38), published at
each sample and advanced with it held) and the controller (u of (4.36) from the joint state and
the estimate; :mod:`lipschitz_ctl.pipelines.adaptive`). No observer node: the observer (4.38) is
part of the estimator. The loop over the nodes is the sampled-data loop
(:func:`~lipschitz_ctl.controllers.adaptive_observer.simulate_sampled`) with the same period and
plant sub-steps: Example 4.3's offline run is that loop (bit for bit); Example 4.2's offline run
integrates the law continuously (the sampled one differs by the zero-order hold; tested).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from msg_utils.codec import Layout

from ..config import get
from ..controllers.adaptive_observer import AdaptiveObserverController, ClosedLoopTrace
from ..design.adaptive import AdaptiveDesign
from ..models import example_4_2 as ex42
from ..models.lugre_link import LuGreLink
from ..runtime.spec import LawSpec, RunFn, RunLogs, RuntimeSetup, ScenarioRuntime
from ..validation import as_vector
from .adaptive import (
    _design_from_cfg,
    _figures_lugre,
    _lugre_parts,
    example_4_2_result,
    example_4_2_system,
    lugre_tracking_metrics,
)
from .base import Comparison, ScenarioResult

__all__ = ["EXAMPLE_4_2_RUNTIME", "LUGRE_RUNTIME", "trace_from_logs"]

Plant = Callable[[np.ndarray, np.ndarray, float], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class AdaptiveRun:
    """What the nodes of a Chapter 4 run share (``prepare``): the design (4.39)-(4.41), the reference."""

    design: AdaptiveDesign
    reference: Any = None


def _controller(setup: RuntimeSetup) -> AdaptiveObserverController:
    sc = get(setup.cfg, "sim")
    run: AdaptiveRun = setup.design
    return AdaptiveObserverController(run.design, theta_hat0=sc.get("theta_hat0"), z_hat0=sc.get("z_hat0"),
                                      reference=run.reference)


def _estimate_layout(setup: RuntimeSetup) -> Layout:
    from ..pipelines.adaptive import adaptive_estimate_layout

    return adaptive_estimate_layout(_controller(setup))


def _estimator(setup: RuntimeSetup, params: Mapping[str, Any]) -> Any:
    from ..pipelines.adaptive import AdaptiveEstimator

    ctl = _controller(setup)
    return AdaptiveEstimator(ctl, _estimate_layout(setup))


def _law(setup: RuntimeSetup) -> Any:
    from ..pipelines.adaptive import AdaptiveLaw

    return AdaptiveLaw(_controller(setup), _estimate_layout(setup))


def _model_driver(setup: RuntimeSetup, plant: Plant, x0: Any, z0: Any, joint: str, x_name: str) -> Any:
    """The sampled plant: [x; z]' = plant(x, z, u), u held, ``sim.plant_substeps`` RK4 steps per period."""
    from ..drivers.simulated_model import SimulatedModelDriver

    x0v = as_vector("sim.x0", x0, size=2)
    z0v = as_vector("sim.z0", z0)
    n, m = x0v.size, z0v.size

    def rhs(t: float, X: np.ndarray, u: np.ndarray) -> np.ndarray:
        dx, dz = plant(X[:n], X[n:], float(u[0]))  # as simulate_sampled's plant step, u a float
        return np.concatenate([dx, dz])

    C = np.hstack([np.eye(n), np.zeros((n, m))])
    labels = (*(f"{x_name}[{i}]" for i in range(n)), *(f"z[{i}]" for i in range(m)))
    return SimulatedModelDriver(
        rhs, C, np.concatenate([x0v, z0v]), joint_names=(joint,), position_rows=[0], velocity_rows=[1],
        effort_limits=[math.inf], dt=setup.period, substeps=int(get(setup.cfg, "sim").get("plant_substeps", 1)),
        state_labels=labels,
    )


def trace_from_logs(logs: RunLogs, layout: Layout, x_name: str, m: int) -> ClosedLoopTrace:
    """The offline ``ClosedLoopTrace`` (t, x, z, u, Θ̂, Ẑ) of one ROS run; Θ̂/Ẑ NaN where none was published."""
    rows, _ = RunLogs.aligned(logs.estimates, logs.stamp, len(layout))
    theta = [k for k in layout.labels if k.startswith("Theta_hat")]
    zhat = [k for k in layout.labels if k.startswith("Z_hat")]
    n = len(logs.stamp)
    return ClosedLoopTrace(
        t=logs.t,
        x=logs.truth_columns((f"{x_name}[0]", f"{x_name}[1]")),
        z=logs.truth_columns(tuple(f"z[{i}]" for i in range(m))),
        u=np.asarray(logs.commanded[:n, 0], dtype=float),
        theta_hat=layout.fields(rows, theta),
        z_hat=layout.fields(rows, zhat),
    )


# ------------------------------------------------------------------------ Example 4.2
def _ex42_prepare(cfg: Mapping[str, Any]) -> AdaptiveRun:
    return AdaptiveRun(_design_from_cfg(example_4_2_system(cfg), get(cfg, "design")))


def _ex42_driver(setup: RuntimeSetup, params: Mapping[str, Any]) -> Any:
    theta = as_vector("model.theta", get(setup.cfg, "model.theta"), size=2)
    sc = get(setup.cfg, "sim")
    return _model_driver(setup, lambda x, z, u: ex42.plant_rhs(x, z, u, theta), sc["x0"], sc["z0"], "x", "x")


def _ex42_result(run: RunFn, cfg: Mapping[str, Any], out_dir: Path) -> ScenarioResult:
    """Example 4.2 over ROS: the offline metrics (V (4.42), Ẑ → Z, ...) and Figures 4.2-4.4 of the run."""
    main = run()
    assert main.setup is not None
    ctl = _controller(main.setup)
    theta = as_vector("model.theta", get(cfg, "model.theta"), size=2)
    tr = trace_from_logs(main.logs, _estimate_layout(main.setup), "x", 2)
    out_dir.mkdir(parents=True, exist_ok=True)
    result = example_4_2_result(cfg, ctl, tr, theta, out_dir, loop="sampled")
    result.metrics.update(main.timing)
    if main.bag is not None:
        result.artifacts["bag"] = main.bag
    return result


#: Example 4.2 over ROS (entry point ``lipschitz_ctl.runtimes: example-4-2``).
EXAMPLE_4_2_RUNTIME = ScenarioRuntime(
    name="example-4-2",
    joint_names=("x",),
    control_period=lambda cfg: float(get(cfg, "sim.dt")),
    effort_limits=lambda cfg: (math.inf,),
    make_driver=_ex42_driver,
    laws={"adaptive": LawSpec(_law, ("joint_states", "estimate"), "(4.36) with the estimate")},
    estimators={"adaptive": _estimator},
    estimate_layout=_estimate_layout,
    node_params_file="example_4_2_nodes.yaml",
    default_seconds=20.0,
    ros_result=_ex42_result,
    prepare=_ex42_prepare,
)


# ------------------------------------------------------------------------ Example 4.3
def _lugre_prepare(cfg: Mapping[str, Any]) -> AdaptiveRun:
    _, system, ref = _lugre_parts(cfg)
    return AdaptiveRun(_design_from_cfg(system, get(cfg, "design")), ref)


def _lugre_driver(setup: RuntimeSetup, params: Mapping[str, Any]) -> Any:
    link = LuGreLink.from_config(get(setup.cfg, "model"))
    sc = get(setup.cfg, "sim")
    return _model_driver(setup, link.plant_rhs, sc["zeta0"], sc["z0"], "link", "zeta")


def _lugre_result(run: RunFn, cfg: Mapping[str, Any], out_dir: Path) -> ScenarioResult:
    """Example 4.3 over ROS: the tracking metrics of the offline run and Figures 4.6-4.8, from the nodes' run."""
    main = run()
    assert main.setup is not None
    ctl = _controller(main.setup)
    tr = trace_from_logs(main.logs, _estimate_layout(main.setup), "zeta", 1)
    notes = []
    transient = float(get(cfg, "sim").get("transient", 2.0))
    if tr.t.size and not tr.t[-1] > transient:  # a run shorter than the transient: judge its second half
        cfg = copy.deepcopy(dict(cfg))
        cfg["sim"]["transient"] = 0.5 * float(tr.t[-1])
        notes.append(f"run of {tr.t[-1]:.3g} s is shorter than sim.transient = {transient} s: metrics "
                     f"'after transient' use t > {cfg['sim']['transient']:.3g} s")
    metrics, xd, e, Z = lugre_tracking_metrics(cfg, ctl, tr, main.setup.design.reference)
    metrics.update(main.timing)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = _figures_lugre(out_dir, tr, xd, e, Z, ctl, {})
    comparison = [Comparison("RMS x1 after transient [rad]", metrics["rms_e1_after_transient"], None,
                             "thesis: experiment, Fig. 4.6 (no number printed)")]
    result = ScenarioResult(metrics=metrics, comparison=comparison, figures=figures, notes=notes)
    if main.bag is not None:
        result.artifacts["bag"] = main.bag
    return result


#: Example 4.3 (the LuGre link) over ROS (entry point ``lipschitz_ctl.runtimes: lugre-link``).
LUGRE_RUNTIME = ScenarioRuntime(
    name="lugre-link",
    joint_names=("link",),
    control_period=lambda cfg: float(get(cfg, "sim.dt")),
    effort_limits=lambda cfg: (math.inf,),
    make_driver=_lugre_driver,
    laws={"adaptive": LawSpec(_law, ("joint_states", "estimate"), "(4.36) tracking (4.54)-(4.55)")},
    estimators={"adaptive": _estimator},
    estimate_layout=_estimate_layout,
    node_params_file="lugre_link_nodes.yaml",
    default_seconds=20.0,
    ros_result=_lugre_result,
    prepare=_lugre_prepare,
)
