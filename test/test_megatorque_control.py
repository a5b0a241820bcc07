"""Base-link regressor (5.85)-(5.87), estimator (5.93)/(5.96), controllers (5.79)/(5.97), (5.107)/(5.109)."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.controllers.mechanical import AdaptiveBaseController, IdealBaseController
from lipschitz_ctl.errors import AssumptionError, ConfigError, ValidationError
from lipschitz_ctl.estimation.base_link_estimator import BaseLinkEstimator
from lipschitz_ctl.models.base_link_regressor import base_link_regressor
from lipschitz_ctl.models.megatorque import MegatorqueParams, arm_dynamics, base_link_inertia
from lipschitz_ctl.models.megatorque_reference import DesiredTrajectory, ElbowTorqueSchedule, tracking_signals

CFG = load_scenario_config("megatorque")
VS = float(CFG["adaptive"]["sign_smoothing"])


def test_trajectory_and_elbow_schedule() -> None:
    traj = DesiredTrajectory.from_config(CFG)
    for t in (0.0, 0.3, 1.7):
        q, v, a = traj(t)
        h = 1e-5
        assert q == pytest.approx(0.5 * math.sin(math.pi * t))
        assert v == pytest.approx((traj(t + h)[0] - traj(t - h)[0]) / (2 * h), rel=1e-7, abs=1e-9)
        assert a == pytest.approx((traj(t + h)[1] - traj(t - h)[1]) / (2 * h), rel=1e-6, abs=1e-7)
    elbow = ElbowTorqueSchedule.from_config(CFG)
    assert [elbow(t) for t in (0.0, 15.998, 16.0, 29.9)] == [4.0, 4.0, 3.0, 3.0]
    with pytest.raises(ValidationError, match="len\\(switch_times\\) = len\\(torques\\) - 1"):
        ElbowTorqueSchedule((4.0, 3.0), (1.0, 2.0))


def test_regressor_closed_form_equals_Y1_Lambda_plus_Y2_Lambda_dot(rng: np.random.Generator) -> None:
    est = BaseLinkEstimator.from_config(CFG)
    traj = est.trajectory
    for _ in range(10):
        t0 = 0.1 * rng.integers(0, 100)
        t = t0 + 0.1 * rng.uniform()
        q1, qd1 = rng.normal(), rng.normal()
        sig = tracking_signals(traj, 50.0, t, q1, qd1)
        y_mat = est.regressor(t, t0, sig, qd1)
        y_closed = base_link_regressor(t - t0, qd1, sig.qr_dot, sig.qr_ddot, VS)
        np.testing.assert_allclose(y_closed, y_mat, rtol=1e-13, atol=1e-14)


def test_regressor_reproduces_the_model_with_finite_differences(rng: np.random.Generator) -> None:
    # Y theta must equal I(t) qr_dd + dI/dt (qd + qr_d)/2 - d(t) + fv qd + fc sgn(qd) with I(t), d(t)
    # the window polynomials and dI/dt taken by finite differences of I(t) (Property P5.4).
    for _ in range(10):
        theta = rng.normal(size=6)
        t0, t = 0.3, 0.3 + 0.1 * rng.uniform()
        qd1, qr_d, qr_dd = rng.normal(size=3)
        def inertia(s: float, theta: np.ndarray = theta, t0: float = t0) -> float:
            return float(theta[0] + (s - t0) * theta[1])

        dist = theta[2] + (t - t0) * theta[3]
        h = 1e-6
        idot = (inertia(t + h) - inertia(t - h)) / (2 * h)
        model = inertia(t) * qr_dd + idot * 0.5 * (qd1 + qr_d) - dist + theta[4] * qd1 + theta[5] * math.tanh(qd1 / VS)
        y = base_link_regressor(t - t0, qd1, qr_d, qr_dd, VS)
        assert y @ theta == pytest.approx(model, rel=1e-8, abs=1e-8)


def test_estimator_resets_keep_estimate_continuous(rng: np.random.Generator) -> None:
    est = BaseLinkEstimator.from_config(CFG)
    dt = 0.002
    prev = None
    theta_before = est.theta.copy()
    jumps = []
    for k in range(400):
        t = k * dt
        q1 = 0.5 * math.sin(math.pi * t) + 1e-3 * rng.normal()
        e = est.step(t, dt, q1, 0.5 * math.pi * math.cos(math.pi * t) + 0.02 * rng.normal())
        if e.reset:
            assert prev is not None
            before = est.basis.Lambda(e.t0, prev) @ theta_before  # theta^*_hat(t_r^-) (5.54)
            jumps.append(np.max(np.abs(e.theta_star - before)))
        prev = e.t0
        theta_before = est.theta.copy()
    assert est.resets == 7 and len(jumps) == 7
    assert est.projection.retractions == 0
    assert max(jumps) < 1e-12


def _one_dof(cfg: dict, seconds: float, plant: tuple[float, float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """1-DOF base link with constant I, d, f_v, f_c (Remark 5.8), exact velocity, RK4."""
    inertia, dist, fv, fc = plant
    est = BaseLinkEstimator.from_config(cfg)
    ctl = AdaptiveBaseController.from_config(cfg)
    traj = DesiredTrajectory.from_config(cfg)
    x = [0.0, 0.5 * math.pi]  # start on the trajectory
    dt = 0.002
    err = []
    for k in range(round(seconds / dt)):
        t = k * dt
        e = est.step(t, dt, x[0], x[1])
        tau = min(240.0, max(-240.0, ctl.step(t, dt, x[0], x[1], e)))
        h = dt / 4

        def acc(v: float, tau: float = tau) -> float:
            return (tau + dist - fv * v - fc * math.tanh(v / 0.01)) / inertia

        for _ in range(4):
            k1 = acc(x[1])
            k2 = acc(x[1] + h / 2 * k1)
            k3 = acc(x[1] + h / 2 * k2)
            k4 = acc(x[1] + h * k3)
            x[0] += h * x[1] + h * h / 6 * (k1 + k2 + k3)
            x[1] += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        err.append(x[0] - traj(t + dt)[0])
    return np.array(err), est.theta


def test_adaptation_matters_for_constant_parameters_remark_5_8() -> None:
    plant = (3.0, 15.0, 0.3, 3.0)
    frozen = copy.deepcopy(CFG)
    frozen["estimator"]["gamma1"] = [0.0] * 6
    e_ad, theta = _one_dof(CFG, 8.0, plant)
    e_off, theta_off = _one_dof(frozen, 8.0, plant)
    np.testing.assert_array_equal(theta_off, CFG["estimator"]["theta0"])
    last = slice(-1000, None)  # the last 2 s
    rms_ad = float(np.sqrt(np.mean(e_ad[last] ** 2)))
    rms_off = float(np.sqrt(np.mean(e_off[last] ** 2)))
    assert rms_ad < 0.8 * rms_off  # the estimator removes part of the constant disturbance's effect
    assert abs(theta[2] + 0.1 * theta[3] - plant[1]) < 0.5 * plant[1]  # d_hat moved towards d = 15 N m


def test_robust_term_5_97_is_continuous_at_eps0() -> None:
    ctl = AdaptiveBaseController.from_config(CFG)
    y1 = np.array([2.0, -1.0, 0.5, 1.0])
    y2 = np.array([0.7, 0, 0, 0])
    gain = 0.05 * np.linalg.norm(y1) + 16 * np.linalg.norm(y2) + 20
    assert ctl.robust_term(y1, y2, 0.1) == pytest.approx(-gain)
    assert ctl.robust_term(y1, y2, 0.1 - 1e-12) == pytest.approx(-gain, rel=1e-9)
    assert ctl.robust_term(y1, y2, -0.05) == pytest.approx(0.5 * gain)
    assert ctl.robust_term(y1, y2, 3.0) == pytest.approx(-gain)


def test_ideal_controller_gives_the_error_dynamics_5_108(rng: np.random.Generator) -> None:
    # Without friction the closed loop must satisfy e'' + 2 xi wn e' + wn^2 e = delta / I exactly (5.108)
    # (with e saturated at trajectory.error_limit: the random states reach |e| = 1.5 rad).
    p = MegatorqueParams(fv1=0.0, fc1=0.0, fv2=0.0, fc2=0.0)
    ctl = IdealBaseController.from_config(CFG)
    ctl.params = p
    traj = DesiredTrajectory.from_config(CFG)
    for _ in range(10):
        t = rng.uniform(0, 30)
        x = rng.uniform([-1, -3, -2, -20], [1, 3, 2, 20])
        tau2 = 4.0
        tau1 = ctl.step(t, 0.002, x[0], x[2], x[1], x[3], tau2)
        qdd1 = arm_dynamics(p, x, [tau1, tau2])[2]
        qd, qd_dot, qd_dd = traj(t)
        e, e_dot, e_dd = x[0] - qd, x[2] - qd_dot, qdd1 - qd_dd
        delta = -e_dot / (abs(e_dot) + 0.05) * ctl.mu(x[2], x[3])
        es = min(max(e, -traj.error_limit), traj.error_limit)
        lhs = e_dd + 2 * 1.0 * 35.0 * e_dot + 35.0**2 * es
        assert lhs == pytest.approx(delta / float(base_link_inertia(p, x[1])), rel=1e-8, abs=1e-8)


def test_bad_configuration_and_measurements() -> None:
    cfg = copy.deepcopy(CFG)
    cfg["estimator"]["theta0"] = [12.0, 0, 0, 0, 0, 0]
    with pytest.raises(AssumptionError, match=r"\(5.90\).*outside the box \[1.0, 10.0\]"):
        BaseLinkEstimator.from_config(cfg)
    cfg = copy.deepcopy(CFG)
    cfg["estimator"]["upper"][3] = -2000.0
    with pytest.raises(ValidationError, match="upper > lower: entry 3"):
        BaseLinkEstimator.from_config(cfg)
    cfg = copy.deepcopy(CFG)
    cfg["estimator"]["window"] = 0.0
    with pytest.raises(ValidationError, match="window length T must be > 0"):
        BaseLinkEstimator.from_config(cfg)
    cfg = copy.deepcopy(CFG)
    cfg["estimator"]["gamma1"][0] = -1.0
    with pytest.raises(ValidationError, match="Gamma_1 must be >= 0"):
        BaseLinkEstimator.from_config(cfg)
    with pytest.raises(ConfigError, match="missing section 'adaptive'"):
        AdaptiveBaseController.from_config({"trajectory": CFG["trajectory"]})
    est = BaseLinkEstimator.from_config(CFG)
    est.step(0.0, 0.002, 0.0, 0.0)
    before = est.theta.copy()
    with pytest.raises(ValidationError, match="measurement qd1 must be finite"):
        est.step(0.002, 0.002, 0.0, float("nan"))
    with pytest.raises(ValidationError, match="measurement q1 must be finite"):
        est.step(0.002, 0.002, float("inf"), 0.0)
    np.testing.assert_array_equal(est.theta, before)
    ctl = AdaptiveBaseController.from_config(CFG)
    with pytest.raises(ValidationError, match="measurement q1 must be finite"):
        ctl.step(0.0, 0.002, float("nan"), 0.0, est.step(0.002, 0.002, 0.0, 0.0))
    ideal = IdealBaseController.from_config(CFG)
    with pytest.raises(ValidationError, match="measurement qd2 must be finite"):
        ideal.step(0.0, 0.002, 0.0, 0.0, 0.0, float("nan"), 4.0)


def test_estimator_update_is_the_projected_gradient_of_Y(rng: np.random.Generator) -> None:
    # one step of the estimator equals theta + dt Gamma_1 Proj(theta, -Y^T e_v) with Y from (5.87)
    est = BaseLinkEstimator.from_config(CFG)
    ref = BaseLinkEstimator.from_config(CFG)
    dt = 0.002
    for k in range(120):
        t = k * dt
        q1, qd1 = 0.5 * math.sin(math.pi * t) + 0.02 * rng.normal(), rng.normal()
        e = est.step(t, dt, q1, qd1)
        sig = tracking_signals(ref.trajectory, ref.gamma, t, q1, qd1)
        y = ref.regressor(t, e.t0, sig, qd1)
        theta = e.theta_hat
        expected = ref.projection.retract(theta + dt * ref.gamma1 * ref.projection.project(theta, -y * sig.e_v),
                                          ref.gamma1)
        np.testing.assert_allclose(est.theta, expected, rtol=1e-12, atol=1e-12)


def _one_dof_tv(cfg: dict, seconds: float, inertia, disturbance) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """1-DOF base link I(t) qdd + dI/dt qd = tau + d(t) (5.102) without friction, exact velocity, RK4.

    ``inertia(t)`` returns (I, dI/dt). Starts on the trajectory. Returns (e1, theta_star, t).
    """
    est = BaseLinkEstimator.from_config(cfg)
    ctl = AdaptiveBaseController.from_config(cfg)
    traj = DesiredTrajectory.from_config(cfg)
    x = [0.0, 0.5 * math.pi]
    dt = 0.002
    n = round(seconds / dt)
    err, ts = np.zeros(n), np.zeros((n, 4))
    for k in range(n):
        t = k * dt
        e = est.step(t, dt, x[0], x[1])
        tau = min(240.0, max(-240.0, ctl.step(t, dt, x[0], x[1], e)))
        ts[k] = e.theta_star
        h = dt / 4

        def acc(s: float, v: float, tau: float = tau) -> float:
            i, idot = inertia(s)
            return (tau + disturbance(s) - idot * v) / i

        for j in range(4):
            s = t + j * h
            k1 = acc(s, x[1])
            k2 = acc(s + h / 2, x[1] + h / 2 * k1)
            k3 = acc(s + h / 2, x[1] + h / 2 * k2)
            k4 = acc(s + h, x[1] + h * k3)
            x[0] += h * x[1] + h * h / 6 * (k1 + k2 + k3)
            x[1] += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        err[k] = x[0] - traj(t + dt)[0]
    return err, ts, np.arange(n) * dt


def _cos2_inertia(w: float):
    # I(t) = p1 - p2 - (p3^2/p2) cos^2(w t) of (5.103) for an elbow turning at w rad/s: mean 3.14375, p-p 0.1125
    a = 0.15**2 / 0.2
    return lambda s: (3.2 - a * math.cos(w * s) ** 2, 2 * a * w * math.cos(w * s) * math.sin(w * s))


def test_printed_gains_track_a_time_varying_inertia() -> None:
    # The estimator and the regressor Y = Y1 Lambda + Y2 dLambda/dt are right: with I(t) as the only unknown
    # variation (elbow at 6 rad/s, d = 0) the printed Gamma_1 keeps I_hat at the true mean and halves the error.
    frozen = copy.deepcopy(CFG)
    frozen["estimator"]["gamma1"] = [0.0] * 6
    e_ad, ts, t = _one_dof_tv(CFG, 12.0, _cos2_inertia(6.0), lambda s: 0.0)
    e_off, _, _ = _one_dof_tv(frozen, 12.0, _cos2_inertia(6.0), lambda s: 0.0)
    last = t >= 6.0
    assert np.mean(ts[last, 0]) == pytest.approx(3.14375, abs=0.05)  # I_hat(t) mean (theta0 gives 3.4)
    rms_ad = float(np.sqrt(np.mean(e_ad[last] ** 2)))
    rms_off = float(np.sqrt(np.mean(e_off[last] ** 2)))
    assert rms_ad < 0.6 * rms_off


def test_printed_gains_cannot_follow_a_fast_disturbance() -> None:
    # Why the printed gains give no benefit on the arm: the robust term (5.97) makes the loop stiff
    # (K_eff ~ K_v + k_d/eps0 + ...), so d0, d1 adapt with a bandwidth ~ Gamma_1[d0]/K_eff ~ 0.2 rad/s.
    # A 2 rad/s disturbance of 50 N m is not learnt (d_hat error ~ std(d)); Gamma_1[d0] = 3e4 learns it.
    fast = copy.deepcopy(CFG)
    fast["estimator"]["gamma1"] = CFG["sim"]["documented_gamma1"]

    def dist(s: float) -> float:
        return 50.0 * math.sin(2.0 * s)

    const = _cos2_inertia(0.0)
    for cfg, lo, hi in ((CFG, 0.9, 1.2), (fast, 0.0, 0.2)):
        _, ts, t = _one_dof_tv(cfg, 6.0, const, dist)
        last = t >= 3.0
        d = np.array([dist(s) for s in t[last]])
        ratio = float(np.sqrt(np.mean((ts[last, 1] - d) ** 2)) / np.std(d))
        assert lo < ratio < hi


def test_error_dynamics_5_84_hold_on_the_arm_along_a_closed_loop_run() -> None:
    # With the TRUE theta^* = [I, d, f_v1, f_c1] and dtheta^*/dt = [dI/dt, ...] of the arm (5.100)/(5.103)/(5.104),
    # tau1 - I e_v_dot - (1/2) dI/dt e_v = Y1 theta^* + Y2 dtheta^*/dt must hold exactly at every tick, with
    # Y1, Y2 the estimator's regressors: the estimator's model is the plant's (a wrong 1/2 or sign would show).
    from lipschitz_ctl.models.base_link_regressor import base_link_regressors
    from lipschitz_ctl.models.megatorque import base_link_disturbance, base_link_inertia_rate
    from lipschitz_ctl.scenarios.megatorque import run_closed_loop

    cfg = copy.deepcopy(CFG)
    cfg["sim"]["t_final"] = 3.0
    tr = run_closed_loop(cfg, "adaptive")
    p = MegatorqueParams.from_config(CFG)
    traj = DesiredTrajectory.from_config(CFG)
    gamma = float(CFG["adaptive"]["Gamma"])
    worst, scale = 0.0, 0.0
    for k in range(0, tr.t.size, 7):
        x = np.array([tr.q[k, 0], tr.q[k, 1], tr.qd[k, 0], tr.qd[k, 1]])
        qdd1 = arm_dynamics(p, x, tr.tau_applied[k])[2]
        sig = tracking_signals(traj, gamma, float(tr.t[k]), x[0], x[2])
        e_v_dot = qdd1 - traj(float(tr.t[k]))[2] + gamma * sig.e_dot
        inertia = float(base_link_inertia(p, x[1]))
        idot = float(base_link_inertia_rate(p, x[1], x[3]))
        d = float(base_link_disturbance(p, x[1], x[2], x[3], tr.tau_applied[k, 1]))
        y1, y2 = base_link_regressors(x[2], sig.qr_dot, sig.qr_ddot, p.sign_smoothing)
        rhs = y1 @ np.array([inertia, d, p.fv1, p.fc1]) + y2 @ np.array([idot, 0.0, 0.0, 0.0])
        lhs = tr.tau_applied[k, 0] - inertia * e_v_dot - 0.5 * idot * sig.e_v
        worst, scale = max(worst, abs(lhs - rhs)), max(scale, abs(rhs))
    assert scale > 50.0  # the disturbance is large (|d| ~ 50 N m) ...
    assert worst < 1e-10 * scale  # ... and the identity still holds to rounding


def _noisy_base_inputs(rng: np.random.Generator, n: int, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times on the 2-ms grid and a base position/velocity near q_d1 with noise (resets and retractions occur)."""
    t = np.arange(n) * dt
    q = 0.5 * np.sin(np.pi * t) + 0.05 * rng.normal(size=n)
    v = 0.5 * np.pi * np.cos(np.pi * t) + 0.5 * rng.normal(size=n)
    return t, q, v


def test_estimator_run_equals_step_by_step_bit_for_bit(rng: np.random.Generator) -> None:
    dt = 0.002
    t, q, v = _noisy_base_inputs(rng, 400, dt)  # 0.8 s: 7 window resets (T = 0.1 s)
    one = BaseLinkEstimator.from_config(CFG)
    steps = [one.step(float(t[k]), dt, float(q[k]), float(v[k])) for k in range(t.size)]
    batch = BaseLinkEstimator.from_config(CFG)
    tr = batch.run(t, dt, q, v)
    assert one.resets == batch.resets == 7 and batch.projection.retractions == one.projection.retractions > 0
    np.testing.assert_array_equal(tr.t, t)
    np.testing.assert_array_equal(tr.t0, [e.t0 for e in steps])
    np.testing.assert_array_equal(tr.theta_hat, [e.theta_hat for e in steps])
    np.testing.assert_array_equal(tr.theta_star, [e.theta_star for e in steps])
    np.testing.assert_array_equal(tr.phi_star, [e.phi_star for e in steps])
    np.testing.assert_array_equal(tr.reset, [e.reset for e in steps])
    np.testing.assert_array_equal(batch.theta, one.theta)
    # theta^*_hat = Lambda(t, t0) theta_hat (5.80), phi^*_hat = dLambda/dt theta_hat (5.81)
    for k in (0, 57, 399):
        np.testing.assert_allclose(tr.theta_star[k], batch.basis.Lambda(t[k], tr.t0[k]) @ tr.theta_hat[k], rtol=1e-14)
        np.testing.assert_allclose(tr.phi_star[k], batch.basis.Lambda_dot(t[k], tr.t0[k]) @ tr.theta_hat[k])
    # a second run continues where the first ended, as further step() calls would
    t_more = t[-1] + dt * np.arange(1, 4)
    more = batch.run(t_more, dt, q[:3], v[:3])
    for k in range(3):
        e = one.step(float(t_more[k]), dt, float(q[k]), float(v[k]))
        np.testing.assert_array_equal(more.theta_hat[k], e.theta_hat)
    assert batch.run([], dt, [], []).theta_hat.shape == (0, 6)


def test_estimator_run_rejects_bad_input_before_any_change(rng: np.random.Generator) -> None:
    dt = 0.002
    t, q, v = _noisy_base_inputs(rng, 60, dt)
    est = BaseLinkEstimator.from_config(CFG)
    est.run(t[:30], dt, q[:30], v[:30])
    before, resets = est.theta, est.resets
    bad_q = q.copy()
    bad_q[7] = np.nan
    with pytest.raises(ValidationError, match="q1 holds non-finite"):
        est.run(t, dt, bad_q, v)
    with pytest.raises(ValidationError, match="qd1 must have length 60"):
        est.run(t, dt, q, v[:-1])
    with pytest.raises(ValidationError, match="dt must be > 0"):
        est.run(t, 0.0, q, v)
    back = np.concatenate([t[:40], t[40:] - 0.2])  # sample 40 lies two windows back
    with pytest.raises(ValidationError, match=r"time must be non-decreasing: t\[40\]"):
        est.run(back, dt, q, v)
    with pytest.raises(ValidationError, match=r"t\[0\] = -1.0 is before window start 0.0"):
        est.run(t - 1.0, dt, q, v)
    np.testing.assert_array_equal(est.theta, before)
    assert est.resets == resets
    # within one window step() accepts a sample earlier than the last; so does run()
    est2 = BaseLinkEstimator.from_config(CFG)
    out = est2.run([0.010, 0.004], dt, [0.0, 0.0], [0.1, 0.1])
    assert out.t0.tolist() == [0.0, 0.0]


def test_velocity_observer_run_equals_step_by_step(rng: np.random.Generator) -> None:
    from lipschitz_ctl.estimation.joint_velocity_observer import JointVelocityObserver

    dt, n = 0.002, 300
    t = np.arange(n) * dt
    t[150:] += 2 * dt  # two missed samples: sample 150 covers three periods
    periods = np.ones(n, dtype=int)
    periods[150] = 3
    q = np.column_stack([0.5 * np.sin(np.pi * t), 0.3 * np.cos(2 * t)]) + 1e-4 * rng.normal(size=(n, 2))
    tau = np.column_stack([20.0 * np.sin(3 * t), np.full(n, 4.0)])
    one = JointVelocityObserver.from_config(CFG)
    rows = [one.step(float(t[k]), q[k], tau[k], periods=int(periods[k])) for k in range(n)]
    batch = JointVelocityObserver.from_config(CFG)
    out = batch.run(t, q, tau, periods)
    np.testing.assert_array_equal(out, rows)
    np.testing.assert_array_equal(batch.x, one.x)
    # the first call only takes the positions; x0's velocities stay
    np.testing.assert_array_equal(out[0], [q[0, 0], q[0, 1], *CFG["sim"]["x0"][2:]])
    # kinematic predictor on constant-velocity motion: the estimate converges to that velocity (double
    # error pole r = exp(-60 dt), k r^k ~ 1e-11 after 250 samples), also across the three-period gap
    ramp = np.column_stack([0.3 * t, -0.2 * t])
    kin = JointVelocityObserver.from_config(CFG, use_model=False).run(t, ramp, tau, periods)
    np.testing.assert_allclose(kin[250:, 2:], np.tile([0.3, -0.2], (n - 250, 1)), atol=1e-9)
    np.testing.assert_allclose(kin[250:, :2], ramp[250:], atol=1e-9)


def test_velocity_observer_run_rejects_bad_input() -> None:
    from lipschitz_ctl.estimation.joint_velocity_observer import JointVelocityObserver

    obs = JointVelocityObserver.from_config(CFG)
    t = np.array([0.0, 0.002, 0.004])
    q = np.zeros((3, 2))
    tau = np.zeros((3, 2))
    with pytest.raises(ValidationError, match=r"tau_applied must have shape \(3, 2\)"):
        obs.run(t, q, tau[:2], [1, 1, 1])
    with pytest.raises(ValidationError, match="must be finite"):
        obs.run(t, np.array([[0.0, 0.0], [np.inf, 0.0], [0.0, 0.0]]), tau, [1, 1, 1])
    with pytest.raises(ValidationError, match=r"non-decreasing, got t\[2\]"):
        obs.run(np.array([0.0, 0.004, 0.002]), q, tau, [1, 1, 1])
    with pytest.raises(ValidationError, match=r"periods must be in 1..10000, got periods\[1\] = 0"):
        obs.run(t, q, tau, [1, 0, 1])
    np.testing.assert_array_equal(obs.x, CFG["sim"]["x0"])
    assert obs.run(t, q, tau, [0, 1, 1]).shape == (3, 4)  # the first sample's count is not used
    with pytest.raises(ValidationError, match=r"non-decreasing, got t\[0\]"):
        obs.run(t, q, tau, [1, 1, 1])  # earlier than the last sample already fused


def test_saturated_error_recovers_a_large_offset_gently() -> None:
    # The arm starts 1.5 rad off the reference (a restarted controller, a watchdog trip). With the error
    # saturated at 0.1 rad the base approaches at |qd1| <= Gamma * 0.1 = 5 rad/s (+ the reference's 1.6)
    # and tracks as before; without it, bang-bang at 240 N m overshoots to ~11 rad/s.
    from lipschitz_ctl.scenarios.megatorque import run_closed_loop

    peaks = {}
    for limit in (0.1, math.inf):
        cfg = load_scenario_config("megatorque", overrides=["sim.t_final=6.0"])
        cfg["sim"]["x0"] = [1.5, 0.0, 0.0, 0.0]
        cfg["trajectory"]["error_limit"] = limit
        tr = run_closed_loop(cfg, "adaptive")
        peaks[limit] = float(np.max(np.abs(tr.qd[:, 0])))
        assert np.max(np.abs(tr.e1[tr.t >= 4.0])) < 0.04  # Sec. 5.2.3's bound, both ways
    assert peaks[0.1] < 5.0 + 0.5 * math.pi < peaks[math.inf]
