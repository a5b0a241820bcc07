"""Identification mode of the base link: filtered model (5.1), modified LS (5.50)-(5.53), gradient (5.69).

Checks the filtered linear parametric model with the TRUE parameters (residual), the exact
discretization of its filters against scipy's lsim, identification on a constant-parameter link
(I, f_v, f_c), on the arm with the elbow unpowered (rigid arm: I_eff = p1 + 2 p3 cos q2), d(t)
tracking in the Sec. 5.2.3 experiment, input validation, and one in-process harness run of the
estimator node in the new mode (live estimates == the offline identifier on the recorded samples).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from scipy.signal import lsim

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.errors import ConfigError, ValidationError
from lipschitz_ctl.estimation.base_link_identification import BaseLinkIdentifier, filtered_model
from lipschitz_ctl.integrators import rk4_step
from lipschitz_ctl.models.megatorque import MegatorqueParams, base_link_inertia_rate

I_TRUE, FV_TRUE, FC_TRUE = 3.0875, 0.1, 1.557  # (5.103) at q2 = 0; fv1, fc1 of config/megatorque.yaml
VS = 0.01
THETA0 = [3.4, 0.0, 0.0, 0.0, 0.0, 0.0]


def constant_link(seconds: float = 10.0, dt: float = 0.002, substeps: int = 4) -> dict[str, np.ndarray]:
    """(5.102) with constant I, d = 0, tracking 0.5 sin(pi t) by PD + feed-forward (I_nom = 3.4).

    Sampled like the drive: resolver-quantized position, difference velocity, and the torque
    applied over the period that ended at each sample (ZOH).
    """
    dq = 2.0 * math.pi / 156400
    n = round(seconds / dt)
    t = np.arange(n) * dt
    x = np.zeros(2)
    out = {k: np.zeros(n) for k in ("q", "v", "tau", "q_true")}
    q_last, u_prev = 0.0, 0.0
    for k in range(n):
        qk = round(x[0] / dq) * dq
        vk = (qk - q_last) / dt if k else 0.0
        out["q"][k], out["v"][k], out["tau"][k], out["q_true"][k] = qk, vk, u_prev, x[0]
        q_last = qk
        tk = float(t[k])
        qd, qd_dot, qd_ddot = 0.5 * math.sin(math.pi * tk), 0.5 * math.pi * math.cos(math.pi * tk), \
            -0.5 * math.pi**2 * math.sin(math.pi * tk)
        u = 3.4 * (qd_ddot - 1225.0 * (qk - qd) - 70.0 * (vk - qd_dot)) + 1.557 * math.tanh(qd_dot / VS)

        def f(_s: float, y: np.ndarray, u: float = u) -> np.ndarray:
            return np.array([y[1], (u - FV_TRUE * y[1] - FC_TRUE * math.tanh(y[1] / VS)) / I_TRUE])

        for i in range(substeps):
            x = rk4_step(f, tk + i * dt / substeps, x, dt / substeps)
        u_prev = u
    out["t"] = t
    return out


@pytest.fixture(scope="module")
def link() -> dict[str, np.ndarray]:
    return constant_link()


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def test_filtered_model_with_true_parameters_has_small_residual(link):
    idf = BaseLinkIdentifier(filter_pole=50.0, window=0.1, theta0=THETA0)
    out = idf.run(link["t"], link["q"], link["v"], link["tau"])
    m = link["t"] > 0.5
    true_star = np.tile([I_TRUE, 0.0, FV_TRUE, FC_TRUE], (m.sum(), 1))
    resid = out.z[m] - filtered_model(true_star, out.phi[m])
    # resolver quantization (2 pi / 156400 rad) through lambda^2 s^2/(s+lambda)^2 dominates: ~1 % of z
    assert rms(resid) < 0.02 * rms(out.z[m])
    # independent of the recursive laws: batch least squares on (z, phi) recovers the parameters
    sol = np.linalg.lstsq(out.phi[m], out.z[m], rcond=None)[0]
    assert sol[0] == pytest.approx(I_TRUE, rel=5e-3)
    assert abs(sol[1]) < 0.01
    assert sol[2] == pytest.approx(FV_TRUE, abs=0.01)
    assert sol[3] == pytest.approx(FC_TRUE, rel=5e-3)


def test_filters_are_exact_holds_of_the_samples(link):
    """phi from the position (first-order hold) and z from the torque (zero-order hold) equal scipy's lsim."""
    lam = 50.0
    t, q, tau = link["t"][:1500], link["q"][:1500], link["tau"][:1500]
    idf = BaseLinkIdentifier(filter_pole=lam, window=0.1, theta0=THETA0)
    out = idf.run(t, q, link["v"][:1500], tau)
    den = [1.0, 2 * lam, lam * lam]
    # the identifier starts at rest at q[0] = 0; lsim interpolates linearly between samples (FOH)
    _, acc, _ = lsim(([lam * lam, 0.0, 0.0], den), q, t, interp=True)
    _, vel, _ = lsim(([lam * lam, 0.0], den), q, t, interp=True)
    # the torque sample k was held over [t_{k-1}, t_k]: a ZOH sequence shifted by one sample
    held = np.concatenate([tau[1:], [tau[-1]]])
    _, z, _ = lsim(([lam * lam], den), held, t, interp=False)
    assert np.allclose(out.phi[:, 0], acc, atol=1e-6 * np.abs(acc).max())
    assert np.allclose(out.phi[:, 2], vel, atol=1e-6 * np.abs(vel).max())
    assert np.allclose(out.z, z, atol=1e-6 * np.abs(z).max())


def test_ls_identifies_a_constant_parameter_link(link):
    idf = BaseLinkIdentifier(algorithm="ls", filter_pole=50.0, window=0.1, rho0=500.0, rho1=1e-4,
                             theta0=THETA0, scales=[0.2, 1.0, 1.0, 1.0])
    out = idf.run(link["t"], link["q"], link["v"], link["tau"])
    m = link["t"] > 8.0
    est = out.theta_star[m]
    assert np.all(np.abs(est[:, 0] / I_TRUE - 1.0) < 0.01)  # measured 3.075 .. 3.091
    assert np.all(np.abs(est[:, 1]) < 0.2)  # d = 0
    assert abs(float(est[:, 2].mean()) - FV_TRUE) < 0.05  # measured 0.068
    assert np.all(np.abs(est[:, 3] / FC_TRUE - 1.0) < 0.05)  # measured 1.507 .. 1.594
    # the colleague's failure mode for comparison: unscaled LS (P(t0) = rho0 I with phi_I ~ 5 dominating
    # m^2) is still far off after 8 s -- the scaling is what makes it converge
    bad = BaseLinkIdentifier(algorithm="ls", filter_pole=50.0, window=0.1, rho0=10.0, rho1=1e-6, theta0=THETA0)
    bo = bad.run(link["t"], link["q"], link["v"], link["tau"])
    assert abs(float(bo.theta_star[m, 2].mean()) - FV_TRUE) > 0.3


def arm_run(seconds: float, elbow: list[float]):
    from lipschitz_ctl.scenarios.megatorque import run_closed_loop

    cfg = load_scenario_config("megatorque", overrides=[f"sim.t_final={seconds}", f"elbow.torques={elbow}"])
    return cfg, run_closed_loop(cfg, "adaptive")


def tau_before(tr) -> np.ndarray:
    """The torque applied over [t_{k-1}, t_k] (what joint state k reports)."""
    return np.concatenate([[0.0], tr.tau_applied[:-1, 0]])


def test_elbow_unpowered_identifies_the_rigid_arm_inertia():
    """tau2 = 0: the elbow is held by its Coulomb friction, so the base sees I_eff = p1 + 2 p3 cos q2 and
    the d of (5.104) is -(p2 + p3 c2)^2 / p2 q1'' -- perfectly correlated with q1'' and absorbed by I."""
    cfg, tr = arm_run(6.0, [0.0, 0.0])
    p = MegatorqueParams.from_config(cfg)
    idf = BaseLinkIdentifier(algorithm="ls", filter_pole=50.0, window=0.1, rho0=500.0, rho1=1e-4,
                             theta0=THETA0, scales=[0.2, 1.0, 1.0, 1.0])
    out = idf.run(tr.t, tr.q_meas[:, 0], tr.qd_meas[:, 0], tau_before(tr))
    m = tr.t > 4.0
    i_eff = p.p1 + 2 * p.p3 * np.cos(tr.q[m, 1])
    assert np.all(np.abs(out.theta_star[m, 0] / i_eff - 1.0) < 0.02)
    assert abs(float(out.theta_star[m, 2].mean()) - p.fv1) < 0.1
    assert abs(float(out.theta_star[m, 3].mean()) / p.fc1 - 1.0) < 0.1


def test_sec_5_2_3_disturbance_tracking_and_model_residual():
    cfg, tr = arm_run(8.0, [4.0, 3.0])
    p = MegatorqueParams.from_config(cfg)
    m = tr.t > 2.0
    # the model with the true I(t), d'(t) = d - I' q1' (shifted by the filter lag 2/lambda), fv, fc
    idf = BaseLinkIdentifier.from_config(cfg, algorithm="gradient")
    out = idf.run(tr.t, tr.q_meas[:, 0], tr.qd_meas[:, 0], tau_before(tr))
    d_prime = tr.d_true - base_link_inertia_rate(p, tr.q[:, 1], tr.qd[:, 1]) * tr.qd[:, 0]
    lagged = tr.t - idf.lag
    true_star = np.column_stack([np.interp(lagged, tr.t, tr.I_true), np.interp(lagged, tr.t, d_prime),
                                 np.full(tr.t.size, p.fv1), np.full(tr.t.size, p.fc1)])
    resid = out.z - filtered_model(true_star, out.phi)
    assert rms(resid[m]) < 0.06 * rms(out.z[m])  # measured 4.3 % (quantization through lambda^2 = 4e4)
    # d(t) at ~20 rad/s from 0.1-s lines: the gradient removes ~3/4 of it (measured rms error 9.5 vs std 37)
    err = out.theta_star[m, 1] - tr.d_true[m]
    assert rms(err) < 0.35 * float(np.std(tr.d_true[m]))
    # LS with covariance reset at every window start tracks worse (its gain decays within each window)
    ls = BaseLinkIdentifier.from_config(cfg, algorithm="ls").run(tr.t, tr.q_meas[:, 0], tr.qd_meas[:, 0],
                                                                 tau_before(tr))
    err_ls = ls.theta_star[m, 1] - tr.d_true[m]
    assert rms(err) < rms(err_ls) < float(np.std(tr.d_true[m]))


def test_bad_input_is_rejected_before_state_changes():
    with pytest.raises(ValidationError, match="algorithm must be 'ls' or 'gradient'"):
        BaseLinkIdentifier(algorithm="rls", filter_pole=50.0, window=0.1, theta0=THETA0)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="scales must be > 0"):
        BaseLinkIdentifier(filter_pole=50.0, window=0.1, theta0=THETA0, scales=[1, 0, 1, 1])
    with pytest.raises(ValidationError, match="filter_pole"):
        BaseLinkIdentifier(filter_pole=-1.0, window=0.1, theta0=THETA0)
    idf = BaseLinkIdentifier(filter_pole=50.0, window=0.1, theta0=THETA0)
    idf.step(0.0, 0.002, 0.0, 0.0, 0.0)
    first = idf.step(0.002, 0.002, 1e-4, 0.05, 2.0)
    state = copy.deepcopy((idf._X, idf._prev, idf.inner.theta))
    with pytest.raises(ValidationError, match="tau1 must be finite"):
        idf.step(0.004, 0.002, 2e-4, 0.05, float("nan"))
    with pytest.raises(ValidationError, match="time must increase"):
        idf.step(0.002, 0.002, 2e-4, 0.05, 1.0)
    assert np.array_equal(state[0], idf._X) and state[1] == idf._prev
    assert np.array_equal(state[2], idf.inner.theta)
    assert first.theta_hat.shape == (6,)
    cfg = load_scenario_config("megatorque")
    del cfg["identification"]["scales"]
    with pytest.raises(ConfigError, match="missing key 'scales'"):
        BaseLinkIdentifier.from_config(cfg)


def test_harness_run_in_identification_mode(tmp_path):
    """The estimator node with method=gradient in the lockstep loop publishes the identifier's estimates."""
    from lipschitz_ctl.harness import Loop, LoopOptions
    from lipschitz_ctl.harness.results import run_logs
    from lipschitz_ctl.runtime.registry import get_runtime
    from lipschitz_ctl.scenarios.megatorque import trace_from_logs

    seconds = 2.0
    cfg = load_scenario_config("megatorque", overrides=[f"sim.t_final={seconds}"])
    opts = LoopOptions(mode="lockstep", seconds=seconds, bag_dir=tmp_path, bag_name="ident",
                       node_overrides={"estimator": {"method": "gradient"}})
    with Loop("megatorque", cfg, opts) as loop:
        loop.run()
        assert loop.nodes["estimator"].method == "gradient"
        tr = trace_from_logs(run_logs(loop), cfg)
    assert tr.theta_hat is not None and tr.theta_star is not None
    n = tr.t.size
    assert n == round(seconds / 0.002)
    offline = BaseLinkIdentifier.from_config(cfg, algorithm="gradient").run(
        tr.t, tr.q_meas[:, 0], tr.qd_meas[:, 0], tau_before(tr))
    assert np.allclose(tr.theta_hat, offline.theta_hat, rtol=1e-12, atol=1e-9)
    assert np.allclose(tr.theta_star, offline.theta_star, rtol=1e-12, atol=1e-9)
    # the adaptive controller ran on these estimates and still tracks
    assert float(np.max(np.abs(tr.e1[tr.t > 1.0]))) < 0.04  # the acceptance bound; measured 0.0011 over 4-16 s
    with pytest.raises(ConfigError, match="estimator method must be one of"):
        get_runtime("megatorque").setup(cfg).estimator("kalman")
