"""Speed of the Chapter 4 runtime law: µs per ``AdaptiveObserverController.step``.

Run ``.venv/bin/python benchmarks/adaptive_step.py``; prints a table. The
target is the NSK control period: one step must take well under 2 ms.
"""

from __future__ import annotations

import time

import numpy as np

from lipschitz_ctl.bench import BenchResult, print_result
from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.controllers.adaptive_observer import AdaptiveObserverController
from lipschitz_ctl.scenarios.adaptive import _design_from_cfg, _lugre_parts, example_4_2_system

N = 2000


def _time_steps(ctl: AdaptiveObserverController, x: np.ndarray, dt: float) -> float:
    t0 = time.perf_counter()
    for k in range(N):
        ctl.step(k * dt, dt, x)
    return (time.perf_counter() - t0) / N * 1e6


def run(quick: bool = False) -> BenchResult:
    rows = []
    cfg = load_scenario_config("example-4-2")
    d = _design_from_cfg(example_4_2_system(cfg), cfg["design"])
    ctl = AdaptiveObserverController(d, theta_hat0=cfg["sim"]["theta_hat0"])
    rows.append(("example-4-2 (q=5, regulation)", _time_steps(ctl, np.array([0.1, -0.2]), 5e-3)))
    cfg = load_scenario_config("lugre-link")
    _, system, ref = _lugre_parts(cfg)
    d = _design_from_cfg(system, cfg["design"])
    ctl = AdaptiveObserverController(d, reference=ref)
    rows.append(("lugre-link (q=3, tracking)", _time_steps(ctl, np.array([0.0, 1.0]), 2e-3)))
    return BenchResult(
        title="Chapter 4 adaptive law: µs per AdaptiveObserverController.step",
        columns=["law", "µs/step", "share of the 2 ms period"],
        rows=[[name, us, f"{us / 2000.0:.1%}"] for name, us in rows],
        summary={"adaptive_step_us": {name: us for name, us in rows}},
    )


if __name__ == "__main__":
    print_result(run())
