"""Example 5.1 (Sec. 5.1.5): modified least squares (5.50)-(5.53) vs modified gradient (5.69).

``lipschitz-ctl simulate example-5-1 --case N`` runs parameter set N of Table 5.1
(T = 0.1 s, rho0 = 2400, rho1 = 0.005, Gamma = 2400 I, orders 6 and 1), both
algorithms on the same recorded data, and writes Figure 5.(3+N) with the four
panels of the thesis: (a), (b) least squares, (c), (d) gradient.

Metrics: ``rms_error`` = {ls: [theta1, theta2], gradient: [...]} after
``sim.skip`` s, ``rms_rate`` (RMS of d theta^*_hat / dt, finite differences:
the smoothness the thesis compares under noise), ``max_reset_jump`` (the
discontinuity of theta^*_hat at the resets, zero by (5.53)), reset counts.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import get
from ..errors import ConfigError, NumericalError
from ..estimation.tv_identification import ModifiedGradient, ModifiedLeastSquares
from ..models.example_5_1 import Example51Case, simulate_example_5_1
from . import plotting
from .base import CliOption, Comparison, Scenario, ScenarioResult

FloatArray = NDArray[np.float64]
NAME = "example-5-1"

__all__ = ["SCENARIOS", "estimators", "run_case", "simulate"]


def _case(cfg: Mapping[str, Any]) -> Example51Case:
    number = get(cfg, "case")
    cases = get(cfg, "cases")
    try:
        n = int(number)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"case must be an integer 1-5, got {number!r}") from exc
    if n not in cases and str(n) not in cases:
        raise ConfigError(f"case {n} is not in Table 5.1; known sets: {sorted(int(k) for k in cases)}")
    return Example51Case.from_config(n, cases[n] if n in cases else cases[str(n)])


def estimators(cfg: Mapping[str, Any]) -> tuple[ModifiedLeastSquares, ModifiedGradient]:
    """The two estimators configured by section ``estimator``."""
    e = get(cfg, "estimator")
    orders = list(e["orders"])
    ls = ModifiedLeastSquares(
        orders,
        window=float(e["window"]),
        rho0=float(e["rho0"]),
        rho1=float(e["rho1"]),
        reset_covariance_at_window=bool(e["reset_covariance_at_window"]),
    )
    gr = ModifiedGradient(orders, window=float(e["window"]), gamma=float(e["gamma"]))
    return ls, gr


def run_case(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Simulate the configured case and run both estimators on it.

    Returns
    -------
    dict
        ``data`` (the plant record), ``ls`` and ``gradient`` (outputs of
        :meth:`~lipschitz_ctl.estimation.tv_identification.ModifiedLeastSquares.run`),
        ``case`` and the estimators (for their reset counters).

    Raises
    ------
    NumericalError
        If an estimate diverges (too large a gain for the step), instead of reporting inf/NaN errors.
    """
    case = _case(cfg)
    plant = get(cfg, "plant")
    sim = get(cfg, "sim")
    data = simulate_example_5_1(
        case,
        t_final=float(sim["t_final"]),
        dt=float(sim["dt"]),
        filter_pole=float(plant["filter_pole"]),
        input_variance=float(plant["input_variance"]),
        input_hold=float(plant["input_hold"]),
        rng=np.random.default_rng(int(sim["seed"])),
    )
    ls, gr = estimators(cfg)
    out: dict[str, Any] = {
        "case": case,
        "data": data,
        "ls": ls.run(data["t"], data["z"], data["phi"]),
        "gradient": gr.run(data["t"], data["z"], data["phi"]),
        "ls_estimator": ls,
        "gradient_estimator": gr,
    }
    for key, what in (("ls", "modified least squares (5.50)-(5.53)"), ("gradient", "modified gradient (5.69)")):
        bad = np.flatnonzero(~np.all(np.isfinite(out[key]["theta_star"]), axis=1))
        if bad.size:
            raise NumericalError(
                f"the {what} estimate diverged (not finite from t = {data['t'][bad[0]]:.4g} s): the explicit "
                f"update is unstable at sim.dt = {float(sim['dt']):g} with estimator.gamma = "
                f"{float(get(cfg, 'estimator.gamma')):g}, estimator.rho0 = {float(get(cfg, 'estimator.rho0')):g}"
            )
    return out


def _rms(x: FloatArray) -> list[float]:
    return np.sqrt(np.mean(x**2, axis=0)).tolist()


def _figure(t: FloatArray, truth: FloatArray, res: Mapping[str, Any], case: Example51Case, out_dir: Path) -> Path:
    """Figure 5.(3+N): theta1*, theta2* and both estimates, in the thesis's four panels."""
    fig, axes = plotting.new_figure(4, title=f"Fig. 5.{3 + case.number}: Example 5.1, set {case.number}", height=2.2)
    panels = [
        ("(a) LS: theta1 [-]", "ls", 0),
        ("(b) LS: theta2 [-]", "ls", 1),
        ("(c) gradient: theta1 [-]", "gradient", 0),
        ("(d) gradient: theta2 [-]", "gradient", 1),
    ]
    for ax, (ylabel, key, i) in zip(axes, panels):
        plotting.plot_pair(ax, t, truth[:, i], res[key]["theta_star"][:, i], label=f"theta{i + 1}*(t)",
                           est_label=f"estimate ({'least squares' if key == 'ls' else 'gradient'})", ylabel=ylabel)
    return plotting.save(fig, out_dir / f"fig5_{3 + case.number}_example_5_1_set{case.number}.png")


def simulate(cfg: Mapping[str, Any], out_dir: Path | None) -> ScenarioResult:
    """Run one set of Table 5.1; Figure 5.(3+N) (into ``out_dir``; none if ``None``) and the metrics."""
    res = run_case(cfg)
    case: Example51Case = res["case"]
    data = res["data"]
    t = data["t"]
    skip = float(get(cfg, "sim.skip"))
    m = t >= skip - 1e-12
    if not np.any(m):
        raise ConfigError(f"sim.skip = {skip} s leaves no samples (t_final = {t[-1]:.3f} s)")
    dt = float(t[1] - t[0])
    truth = data["theta_star"]
    metrics: dict[str, Any] = {"case": case.number, "rms_error": {}, "rms_rate": {}, "max_reset_jump": {}}
    for key in ("ls", "gradient"):
        est = res[key]["theta_star"]
        metrics["rms_error"][key] = _rms(est[m] - truth[m])
        rate = np.diff(est, axis=0) / dt
        metrics["rms_rate"][key] = _rms(rate[m[1:]])
        metrics["max_reset_jump"][key] = float(np.max(res[key]["reset_jump"]))
    metrics["rms_rate"]["truth"] = _rms((np.diff(truth, axis=0) / dt)[m[1:]])
    metrics["window_resets"] = res["gradient_estimator"].window_resets
    metrics["covariance_resets"] = res["ls_estimator"].covariance_resets
    metrics["noise_variance"] = case.noise_variance
    metrics["gradient_better_theta1"] = metrics["rms_error"]["gradient"][0] < metrics["rms_error"]["ls"][0]
    metrics["ls_smoother_theta1"] = metrics["rms_rate"]["ls"][0] < metrics["rms_rate"]["gradient"][0]

    figures = [] if out_dir is None else [_figure(t, truth, res, case, out_dir)]

    comparison = [
        Comparison(f"set {case.number}: theta1 RMS error, least squares", metrics["rms_error"]["ls"][0], None,
                   "thesis: converges to a small region (figures only)"),
        Comparison(f"set {case.number}: theta1 RMS error, gradient", metrics["rms_error"]["gradient"][0], None,
                   "thesis: gradient better without noise"),
        Comparison(f"set {case.number}: RMS d(theta1_hat)/dt, least squares", metrics["rms_rate"]["ls"][0], None,
                   "thesis: LS smoother with noise"),
        Comparison(f"set {case.number}: RMS d(theta1_hat)/dt, gradient", metrics["rms_rate"]["gradient"][0], None, ""),
        Comparison("max |jump| of theta*_hat at resets", max(metrics["max_reset_jump"].values()), 0.0, "(5.53)"),
    ]
    return ScenarioResult(metrics=metrics, comparison=comparison, figures=figures)


SCENARIOS = [
    Scenario(
        name=NAME,
        summary="time-varying parameters by local polynomials: modified LS vs gradient (Figs. 5.4-5.8)",
        section="Example 5.1 (Sec. 5.1.5)",
        simulate=simulate,
        options=(CliOption("--case", "case", int, "parameter set of Table 5.1 (1-5)"),),
        report_variants=tuple((f"set {n}", (f"case={n}",)) for n in range(1, 6)),
    )
]
