"""Runtime law (4.36)-(4.38), (4.46): Lyapunov function (4.42), sampled step, σ-modification."""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.controllers.adaptive_observer import (
    AdaptiveObserverController,
    simulate_continuous,
    simulate_sampled,
)
from lipschitz_ctl.design.adaptive import AdaptiveSystem, design_adaptive
from lipschitz_ctl.errors import ValidationError
from lipschitz_ctl.models import example_4_2 as ex42
from lipschitz_ctl.scenarios.adaptive import lyapunov_trace

THETA = ex42.THETA_TRUE


def _ex42_controller(*, sign=(1.0, 1.0), sigma=0.0, keep=("1*z2",), Q=1.0):
    sys_ = AdaptiveSystem(M=ex42.M, h=ex42.h, d=ex42.d, f_theta=ex42.f_theta, f_z=ex42.f_z, G_z=ex42.G_z,
                          a_z=ex42.a_z, B_z=ex42.B_z, p=2, m=2, theta_sign=list(sign))
    design = design_adaptive(sys_, Q=Q * np.eye(2), P_z=10.0 * np.eye(2), Gamma=0.1, c=[25.0, 10.0],
                             sigma=sigma, keep=keep)
    th0 = [0.0, 0.0, 0.0, 1.0, 1.0] if keep else None
    return AdaptiveObserverController(design, theta_hat0=th0)


def _plant(t, x, z, u):
    return ex42.plant_rhs(x, z, u, THETA)


@pytest.fixture(scope="module")
def ex42_run():
    ctl = _ex42_controller()
    tr = simulate_continuous(ctl, _plant, [1.0, 1.0], [-1.0, -1.0], t_final=8.0, dt=5e-3)
    V, Vdot = lyapunov_trace(ctl, tr, THETA)
    return ctl, tr, V, Vdot


def test_lyapunov_function_is_non_increasing(ex42_run):
    _, tr, V, _ = ex42_run
    dV = np.diff(V)
    assert np.max(dV) <= 1e-9 * V[0]  # non-increasing up to integration error
    assert V[-1] < 0.6 * V[0]
    assert np.linalg.norm(tr.x[-1]) < 1e-3 < np.linalg.norm(tr.x[0])


def test_lyapunov_rate_matches_the_change_of_v(ex42_run):
    # (4.45): V̇ = -xᵀQx + Z̃ᵀ(BᵀΛP_Z + ΛP_Z B)Z̃, checked against V's own increments (trapezoid).
    _, tr, V, Vdot = ex42_run
    dt = np.diff(tr.t)
    trap = 0.5 * (Vdot[1:] + Vdot[:-1]) * dt
    dV = np.diff(V)
    assert np.max(np.abs(dV - trap)) < 2e-3 * np.max(np.abs(dV))
    assert np.all(Vdot <= 1e-12)


@pytest.mark.parametrize(("sign", "increases"), [((1.0, 1.0), False), ((-1.0, 1.0), True)])
def test_wrong_parameter_sign_breaks_the_lyapunov_decrease(sign, increases):
    # Q = 100 I (a larger P, a stronger coupling hᵀPx): with sgn(θ1) declared negative the
    # observer correction (4.38) has the wrong sign and V of (4.42) rises; with the right sign it does not.
    ctl = _ex42_controller(sign=sign, Q=100.0)
    tr = simulate_continuous(ctl, _plant, [1.0, 1.0], [-1.0, -1.0], t_final=2.0, dt=5e-3)
    V, _ = lyapunov_trace(ctl, tr, THETA)
    assert bool(np.max(np.diff(V)) > 0.1) == increases
    if not increases:
        assert np.max(np.diff(V)) <= 1e-9 * V[0]


def test_sigma_modification_rate_includes_minus_sigma_theta_tilde_theta_hat():
    # (4.47) with V of (4.42): the σ term is -σΘ̃ᵀΘ̂ (not -2σΘ̃ᵀΘ̂); compare with V's increments.
    ctl = _ex42_controller(sigma=2.0)
    ctl2 = AdaptiveObserverController(ctl.design, theta_hat0=[1.5, -1.0, 3.0, 1.0, 1.0])
    tr = simulate_continuous(ctl2, _plant, [0.5, -0.2], [-1.0, 0.5], t_final=1.0, dt=2e-3)
    V, Vdot = lyapunov_trace(ctl2, tr, THETA)
    trap = 0.5 * (Vdot[1:] + Vdot[:-1]) * np.diff(tr.t)
    assert np.max(np.abs(np.diff(V) - trap)) < 2e-3 * np.max(np.abs(np.diff(V)))


def test_sampled_step_converges_to_the_continuous_loop(ex42_run):
    _, tr_c, _, _ = ex42_run
    ctl = _ex42_controller()
    tr = simulate_sampled(ctl, _plant, [1.0, 1.0], [-1.0, -1.0], t_final=1.01, dt=1e-3, plant_substeps=2)
    k = np.searchsorted(tr_c.t, 1.0)
    j = np.searchsorted(tr.t, 1.0)
    # zero-order hold at 1 ms: O(dt) distance from the continuous loop
    assert np.linalg.norm(tr.x[j] - tr_c.x[k]) < 5e-3 * np.linalg.norm(tr_c.x[0])
    assert np.linalg.norm(tr.z_hat[j] - tr_c.z_hat[k]) < 5e-3


def test_step_rejects_bad_input_without_changing_state():
    ctl = _ex42_controller()
    before = ctl.estimator_state()
    with pytest.raises(ValidationError, match=r"dt must be > 0"):
        ctl.step(0.0, 0.0, [1.0, 1.0])
    with pytest.raises(ValidationError, match=r"x must have length 2, got 3"):
        ctl.step(0.0, 0.01, [1.0, 1.0, 0.0])
    with pytest.raises(ValidationError, match=r"x holds non-finite entries"):
        ctl.step(0.0, 0.01, [np.nan, 1.0])
    assert np.array_equal(ctl.estimator_state(), before)
    ctl.step(1.0, 0.01, [1.0, 1.0])
    with pytest.raises(ValidationError, match=r"time went backwards: t = 0.5 < last step time 1.0"):
        ctl.step(0.5, 0.01, [1.0, 1.0])
    with pytest.raises(ValidationError, match=r"theta_hat0 entries \[5\] are known 1s"):
        AdaptiveObserverController(ctl.design, theta_hat0=[0.0, 0.0, 0.0, 1.0, 0.0])
    with pytest.raises(ValidationError, match=r"z_hat0 must have length 5"):
        AdaptiveObserverController(ctl.design, z_hat0=[0.0, 0.0])


def _drift_system():
    # ẋ = u + θx + θz, ż = -z: with noisy x the regressor x·hᵀPx has a positive mean (drift).
    return AdaptiveSystem(
        M=np.zeros((1, 1)), h=np.ones(1), d=lambda x: 0.0, f_theta=lambda x: np.array([x[0]]),
        f_z=lambda x: np.zeros(1), G_z=lambda x: np.ones((1, 1)), a_z=lambda x: np.zeros(1),
        B_z=lambda x: -np.ones((1, 1)), p=1, m=1, theta_sign=[1.0],
        sample_low=[-2.0], sample_high=[2.0],
    )


def _noisy_run(sigma: float, seed: int):
    design = design_adaptive(_drift_system(), Q=np.eye(1), P_z=np.eye(1), Gamma=1.0, c=[2.0], sigma=sigma)
    ctl = AdaptiveObserverController(design)
    rng = np.random.default_rng(seed)
    x, z, dt = np.array([0.5]), np.array([0.3]), 0.01
    th, reg = [], []
    for k in range(2000):
        xm = x + 0.5 * rng.standard_normal(1)
        e, T, _ = ctl.error_and_terms(k * dt, xm)
        reg.append(2.0 * float((T.g[0] * ctl.z_hat[0] + T.f[0]) * (design.feedback.P[0, 0] * e[0])))
        u = ctl.step(k * dt, dt, xm)
        x = x + dt * (u + x + z)  # θ = 1
        z = z - dt * z
        th.append(ctl.theta_hat[0])
    return np.array(th), np.array(reg)


def test_sigma_modification_keeps_the_estimate_bounded_under_noise():
    th0, _ = _noisy_run(0.0, seed=3)
    th1, reg = _noisy_run(0.5, seed=3)
    # Without σ the estimate keeps growing (parameter drift) ...
    assert th0[-1] > th0[len(th0) // 2] + 0.5
    # ... with σ it stays below the comparison bound sup|2(GẐ + f)hᵀPx| / σ of (4.46).
    assert np.max(np.abs(th1)) <= np.max(np.abs(reg)) / 0.5
    assert np.max(np.abs(th1)) < 0.5 * th0[-1]


def test_held_linear_estimator_equals_the_update_and_observer_laws(rng):
    # step() integrates [Θ̂; Ẑ]' = A v + b; it must equal (4.37)/(4.46) and (4.38) evaluated directly.
    from lipschitz_ctl.config import load_scenario_config
    from lipschitz_ctl.scenarios.adaptive import _design_from_cfg, _lugre_parts

    cfg = load_scenario_config("lugre-link")
    _, system, ref = _lugre_parts(cfg)
    for sigma in (0.0, 0.3):
        ctl = AdaptiveObserverController(_design_from_cfg(system, cfg["design"], sigma=sigma), reference=ref)
        for _ in range(5):
            t = float(rng.uniform(0, 5))
            x = rng.normal(size=2)
            th, zh = rng.normal(size=3), rng.normal(size=2)
            e, T, _ = ctl.error_and_terms(t, x)
            A, b = ctl._held_estimator(e, T)
            dth, dz = ctl.estimator_rhs(t, x, th, zh)
            assert A @ ctl.pack(th, zh) + b == pytest.approx(ctl.pack(dth, dz), rel=1e-12, abs=1e-12)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning", "ignore:invalid value:RuntimeWarning")
def test_diverging_loop_raises_numerical_error():
    from lipschitz_ctl.errors import NumericalError

    ctl = _ex42_controller()
    # 0.5 s steps with poles at -5 and B_z ≈ -2.5: the explicit RK4 loop is unstable.
    with pytest.raises(NumericalError, match=r"diverged.* at t = "):
        simulate_sampled(ctl, _plant, [1.0, 1.0], [-1.0, -1.0], t_final=400.0, dt=0.5)
