"""Speed of the offline Chapter-5 runs: the 30-s Megatorque experiment (target <= 3 s) and Example 5.1.

Rows: the whole 2-ms closed loop of ``scenarios/megatorque.py`` (adaptive and
ideal controller, 15,000 ticks for 30 s), then the cost per call of each piece
of one tick (simulator step with 4 RK4 sub-steps, estimator, controller), then
the Example 5.1 estimators per sample. Best of a few repetitions, same process.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from lipschitz_ctl.bench import BenchResult, best_time, print_result
from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.controllers.mechanical import AdaptiveBaseController
from lipschitz_ctl.estimation.base_link_estimator import BaseLinkEstimator
from lipschitz_ctl.estimation.tv_identification import ModifiedGradient, ModifiedLeastSquares
from lipschitz_ctl.models.example_5_1 import Example51Case, simulate_example_5_1
from lipschitz_ctl.models.megatorque_sim import ArmSimulator
from lipschitz_ctl.scenarios.megatorque import run_closed_loop

TARGET_S = 3.0


def _per_call_us(fn: Any, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return 1e6 * (time.perf_counter() - t0) / n


def run(quick: bool = False) -> BenchResult:
    cfg = load_scenario_config("megatorque")
    t_final = 6.0 if quick else 30.0
    cfg["sim"]["t_final"] = t_final
    repeat = 1 if quick else 3
    rows: list[list[Any]] = []
    summary: dict[str, Any] = {}
    for kind in ("adaptive", "ideal"):
        sec = best_time(lambda kind=kind: run_closed_loop(cfg, kind), repeat=repeat)
        scaled = sec * 30.0 / t_final
        ticks = round(t_final / 0.002)
        rows.append([f"megatorque {kind}, {t_final:g} s at 2 ms", ticks, sec, 1e6 * sec / ticks,
                     "yes" if scaled <= TARGET_S else "NO"])
        summary[f"megatorque_{kind}_30s_s"] = scaled
        if kind == "adaptive":
            summary["offline_speed_x_realtime"] = 30.0 / scaled

    n = 3000
    sim = ArmSimulator.from_config(cfg)
    tau = np.array([10.0, 4.0])
    rows.append(["  ArmSimulator.step (4 RK4 sub-steps)", n, None, _per_call_us(lambda: sim.step(tau, 0.002), n), ""])
    est = BaseLinkEstimator.from_config(cfg)
    clock = iter(range(10**9))
    rows.append(["  BaseLinkEstimator.step", n, None,
                 _per_call_us(lambda: est.step(next(clock) * 0.002, 0.002, 0.01, 0.5), n), ""])
    ctl = AdaptiveBaseController.from_config(cfg)
    e = est.step(1e4, 0.002, 0.0, 0.0)
    rows.append(["  AdaptiveBaseController.step", n, None, _per_call_us(lambda: ctl.step(1.0, 0.002, 0.01, 0.5, e), n),
                 ""])

    case = Example51Case(4, ((1.0, 1.0),), 0.5, 0.01)
    data = simulate_example_5_1(case, t_final=2.0 if quick else 20.0, dt=1e-3, rng=np.random.default_rng(1))
    ns = data["t"].size
    for name, make in (
        ("Example 5.1 least squares (orders 6, 1)", lambda: ModifiedLeastSquares([6, 1], window=0.1, rho0=2400.0,
                                                                                 rho1=0.005)),
        ("Example 5.1 gradient (orders 6, 1)", lambda: ModifiedGradient([6, 1], window=0.1, gamma=2400.0)),
    ):
        sec = best_time(lambda make=make: make().run(data["t"], data["z"], data["phi"]), repeat=repeat)
        rows.append([name, ns, sec, 1e6 * sec / ns, ""])
    return BenchResult(
        title="Chapter 5 offline runs (wall time, best of repeats)",
        columns=["what", "steps", "total [s]", "per step [µs]", f"30-s run <= {TARGET_S:g} s"],
        rows=[[c if c is not None else "-" for c in r] for r in rows],
        summary={"offline_sim": summary, "offline_speed_x_realtime": summary["offline_speed_x_realtime"]},
        notes=["per-tick pieces are measured alone; the loop adds recording and the per-tick order of the contract"],
    )


if __name__ == "__main__":
    print_result(run())
