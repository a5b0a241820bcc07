"""The Megatorque arm (5.100), its base-link reduction (5.101)-(5.105) and the drive simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.errors import ConfigError, ValidationError
from lipschitz_ctl.models.megatorque import (
    MegatorqueParams,
    arm_dynamics,
    arm_inertia,
    base_link_disturbance,
    base_link_inertia,
    base_link_inertia_rate,
    friction,
)
from lipschitz_ctl.models.megatorque_sim import ArmSimulator

P = MegatorqueParams()


def test_params_from_config_and_constants() -> None:
    p = MegatorqueParams.from_config(load_scenario_config("megatorque"))
    assert (p.p1, p.p2, p.p3) == (3.4, 0.2, 0.15)
    assert p.tau_max == (240.0, 40.0)
    assert p.control_period == 0.002
    assert p.position_quantum == pytest.approx(2 * math.pi / 156400)
    assert p.max_speed_rad == pytest.approx(6 * math.pi)
    # elbow friction gives exactly 20 and 6 rad/s at 4 and 3 N m in uncoupled steady state
    assert p.fv2 * 20 + p.fc2 == pytest.approx(4.0) and p.fv2 * 6 + p.fc2 == pytest.approx(3.0)
    with pytest.raises(ConfigError, match="missing key 'p3'"):
        MegatorqueParams.from_config({"arm": {"p1": 3.4, "p2": 0.2}, "drive": {}})
    with pytest.raises(ValidationError, match=r"P5\.1"):
        MegatorqueParams(p1=0.25, p2=0.2, p3=0.15)
    with pytest.raises(ValidationError, match="tau_max"):
        MegatorqueParams(tau_max=(240.0, -1.0))


def test_arm_dynamics_against_linear_solve(rng: np.random.Generator) -> None:
    for _ in range(20):
        x = rng.uniform([-3, -3, -5, -20], [3, 3, 5, 20])
        tau = rng.uniform([-240, -40], [240, 40])
        c2, s2 = math.cos(x[1]), math.sin(x[1])
        C = np.array([[-P.p3 * x[3] * s2, -P.p3 * (x[2] + x[3]) * s2], [P.p3 * x[2] * s2, 0.0]])
        qdd = np.linalg.solve(arm_inertia(P, x[1]), tau - friction(P, x[2:]) - C @ x[2:])
        M = np.array([[P.p1 + 2 * P.p3 * c2, P.p2 + P.p3 * c2], [P.p2 + P.p3 * c2, P.p2]])
        np.testing.assert_allclose(arm_inertia(P, x[1]), M)
        np.testing.assert_allclose(arm_dynamics(P, x, tau), np.concatenate([x[2:], qdd]), rtol=1e-12, atol=1e-9)


def test_base_link_reduction_5_102_holds_exactly(rng: np.random.Generator) -> None:
    for _ in range(20):
        x = rng.uniform([-3, -3, -2, -25], [3, 3, 2, 25])
        tau = rng.uniform([-240, -40], [240, 40])
        qdd1 = arm_dynamics(P, x, tau)[2]
        # dI/dt by finite differences along q2(t) (independent of the closed form)
        h = 1e-6
        idot_fd = (base_link_inertia(P, x[1] + h * x[3]) - base_link_inertia(P, x[1] - h * x[3])) / (2 * h)
        assert base_link_inertia_rate(P, x[1], x[3]) == pytest.approx(idot_fd, rel=1e-7, abs=1e-9)
        f1 = friction(P, x[2:])[0]
        lhs = base_link_inertia(P, x[1]) * qdd1 + idot_fd * x[2] + f1
        rhs = tau[0] + base_link_disturbance(P, x[1], x[2], x[3], tau[1])
        assert lhs == pytest.approx(rhs, rel=1e-7, abs=1e-6)


def test_inertia_mean_and_peak_to_peak() -> None:
    q2 = np.linspace(0, 2 * np.pi, 100001)
    inertia = base_link_inertia(P, q2)
    # independent: mean of cos^2 is 1/2 -> p1 - p2 - p3^2 / (2 p2); swing p3^2 / p2
    assert np.mean(inertia) == pytest.approx(3.4 - 0.2 - 0.15**2 / 0.4, rel=1e-6)
    assert np.ptp(inertia) == pytest.approx(0.15**2 / 0.2, rel=1e-9)


def test_simulator_matches_scipy_and_quantizes(rng: np.random.Generator) -> None:
    x0 = np.array([0.1, -0.4, 0.5, 3.0])
    sim = ArmSimulator(P, x0, substeps=4)
    tau = np.array([20.0, 4.0])
    for _ in range(100):
        sim.step(tau, 0.002)
    ref = solve_ivp(lambda t, x: arm_dynamics(P, x, tau), (0, 0.2), x0, rtol=1e-11, atol=1e-12, method="DOP853")
    np.testing.assert_allclose(sim.state, ref.y[:, -1], rtol=1e-7, atol=1e-8)
    q_prev, _ = sim.measure()
    sim.step(tau, 0.002)
    q, v = sim.measure()
    dq = 2 * math.pi / 156400
    np.testing.assert_allclose(q / dq, np.round(q / dq), atol=1e-6)  # whole resolver counts
    assert np.all(np.abs(q - sim.state[:2]) <= dq / 2 + 1e-12)
    np.testing.assert_allclose(v, (q - q_prev) / 0.002, rtol=1e-12)  # drive velocity: counts difference / dt
    assert np.all(np.abs(v - sim.state[2:]) < 0.2)


def test_simulator_saturates_and_reports_truth() -> None:
    sim = ArmSimulator(P, [0, 0, 0, 0])
    sim.step([1000.0, -100.0], 0.002)
    tr = sim.truth()
    np.testing.assert_array_equal(tr["tau_applied"], [240.0, -40.0])
    assert tr["I"] == pytest.approx(float(base_link_inertia(P, tr["q"][1])))
    assert tr["d"] == pytest.approx(float(base_link_disturbance(P, tr["q"][1], tr["qd"][0], tr["qd"][1], -40.0)))
    sim.reset([0.2, 0.0, 0.0, 0.0])
    q, v = sim.measure()
    assert q[0] == pytest.approx(0.2, abs=2e-5) and np.all(v == 0)
    np.testing.assert_array_equal(sim.truth()["tau_applied"], [0.0, 0.0])


def test_velocity_filter_smooths_quantization() -> None:
    raw = ArmSimulator(P, [0, 0, 0.3, 0], velocity_filter_tau=0.0)
    filt = ArmSimulator(P, [0, 0, 0.3, 0], velocity_filter_tau=0.01)
    vr, vf = [], []
    for _ in range(500):
        raw.step([0.0, 0.0], 0.002)
        filt.step([0.0, 0.0], 0.002)
        vr.append(raw.measure()[1][0] - raw.state[2])
        vf.append(filt.measure()[1][0] - filt.state[2])
    assert np.std(vf[100:]) < 0.5 * np.std(vr[100:])


def test_simulator_bad_input_leaves_state_unchanged() -> None:
    sim = ArmSimulator(P, [0, 0, 0, 0])
    sim.step([1.0, 1.0], 0.002)
    before = sim.state
    with pytest.raises(ValidationError, match="tau_cmd must be finite"):
        sim.step([float("nan"), 0.0], 0.002)
    with pytest.raises(ValidationError, match="dt must be > 0"):
        sim.step([0.0, 0.0], 0.0)
    with pytest.raises(ValidationError, match="length 2"):
        sim.step([0.0, 0.0, 1.0], 0.002)
    np.testing.assert_array_equal(sim.state, before)
    with pytest.raises(ValidationError, match="substeps"):
        ArmSimulator(P, [0, 0, 0, 0], substeps=0)
    with pytest.raises(ValidationError, match="x0"):
        ArmSimulator(P, [0, 0, 0])
