"""Chapter 4 over ROS: Example 4.2 and the LuGre link (Example 4.3) in lockstep equal their sampled
offline loops bit for bit, and ``replay`` reproduces the recorded estimates exactly."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lipschitz_ctl.config import get, load_scenario_config
from lipschitz_ctl.controllers.adaptive_observer import AdaptiveObserverController, simulate_sampled
from lipschitz_ctl.harness import Loop, LoopOptions
from lipschitz_ctl.harness.results import run_logs
from lipschitz_ctl.models import example_4_2 as ex42
from lipschitz_ctl.replay import replay_offline
from lipschitz_ctl.scenarios.adaptive import run_example_4_2, run_lugre
from lipschitz_ctl.scenarios.adaptive_runtime import trace_from_logs


def _lockstep(name: str, cfg: dict, tmp_path: Path, seconds: float) -> tuple:
    opts = LoopOptions(mode="lockstep", seconds=seconds, bag_dir=tmp_path, bag_name=name)
    with Loop(name, cfg, opts) as loop:
        assert sorted(loop.nodes) == ["controller", "estimator", "plant", "recorder"]  # no observer node
        loop.run()
        loop.nodes["recorder"].close()
        layout = loop.setup.estimate_layout
        logs = run_logs(loop)
        bag = loop.bag
        assert loop.setup.design_computations == 1
    return logs, layout, bag


def _assert_same(tr, off, n: int) -> None:
    assert tr.t.size == n
    for field in ("x", "z", "u", "theta_hat", "z_hat"):
        assert np.array_equal(getattr(tr, field), getattr(off, field)[:n]), field


def test_lugre_link_lockstep_equals_the_offline_sampled_loop_and_replays_exactly(tmp_path: Path) -> None:
    seconds = 0.4
    cfg = load_scenario_config("lugre-link", overrides=[f"sim.t_final={seconds}", "sim.record_every=1",
                                                        "sim.transient=0.1"])
    logs, layout, bag = _lockstep("lugre-link", cfg, tmp_path, seconds)
    assert layout.labels == ("Theta_hat[1]", "Theta_hat[2]", "Theta_hat[3]", "Z_hat[1]", "Z_hat[2]")
    tr = trace_from_logs(logs, layout, "zeta", 1)
    _, off, _ = run_lugre(cfg)  # the scenario's own offline run (simulate_sampled, 2 ms, 2 plant sub-steps)
    _assert_same(tr, off, round(seconds / 0.002))
    assert np.max(np.abs(tr.theta_hat[-1])) > 0  # the estimate moved: the comparison is not of constants
    rep = replay_offline(bag)
    assert rep["scenario"] == "lugre-link" and rep["samples"] == 200
    assert rep["estimate_vs_live"]["matched"] == 200 and rep["estimate_vs_live"]["identical"] is True


def test_example_4_2_lockstep_equals_the_sampled_loop_and_stays_near_the_continuous_one(tmp_path: Path) -> None:
    seconds = 2.0
    cfg = load_scenario_config("example-4-2", overrides=[f"sim.t_final={seconds}", "sim.record_every=1"])
    logs, layout, bag = _lockstep("example-4-2", cfg, tmp_path, seconds)
    tr = trace_from_logs(logs, layout, "x", 2)
    ctl, cont, theta = run_example_4_2(cfg)  # offline: the continuous-time loop (RK4 on plant + law)
    sc = get(cfg, "sim")
    sampled = simulate_sampled(
        AdaptiveObserverController(ctl.design, theta_hat0=sc["theta_hat0"], z_hat0=sc["z_hat0"]),
        lambda t, x, z, u: ex42.plant_rhs(x, z, u, theta), sc["x0"], sc["z0"], t_final=seconds,
        dt=float(sc["dt"]))
    n = round(seconds / float(sc["dt"]))
    _assert_same(tr, sampled, n)
    # vs the continuous loop: the zero-order hold of u over 5 ms. Measured: max abs(x_ros - x_cont) =
    # 0.0377 at t = 0.095 s, 1.6 % of max abs(x) = 2.37 (the same over the full 20 s; final norms
    # 3.5e-12 vs 4.6e-12). Asserted: below 2.5 % of max abs(x), and not zero (the hold is there)
    diff = float(np.max(np.abs(tr.x - cont.x[:n])))
    scale = float(np.max(np.abs(cont.x[:n])))
    assert 1e-6 < diff < 0.025 * scale, (diff, scale)
    rep = replay_offline(bag)
    assert rep["estimate_vs_live"]["identical"] is True and rep["estimate_vs_live"]["matched"] == n
