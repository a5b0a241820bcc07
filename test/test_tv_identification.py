"""Modified least squares (5.50)-(5.53), modified gradient (5.69), the filters and (5.15)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import cont2discrete, dlsim

from lipschitz_ctl.errors import AssumptionError, ValidationError
from lipschitz_ctl.estimation.tv_identification import (
    FirstOrderFilter,
    ModifiedGradient,
    ModifiedLeastSquares,
    RegressorGenerator,
)


def _excited_data(rng: np.random.Generator, n: int = 4000, dt: float = 1e-3):
    t = np.arange(n) * dt
    phi = np.column_stack([np.sin(7 * t) + 0.5 * rng.normal(size=n), 1.0 + 0.3 * np.cos(3 * t)])
    return t, phi


@pytest.mark.parametrize("algo", ["ls", "gradient"])
def test_constant_parameters_converge(algo: str, rng: np.random.Generator) -> None:
    t, phi = _excited_data(rng)
    theta = np.array([1.5, -0.7])
    z = phi @ theta
    est = (
        ModifiedLeastSquares([0, 0], window=0.1, rho0=50.0, rho1=0.005)
        if algo == "ls"
        else ModifiedGradient([0, 0], window=0.1, gamma=50.0)
    )
    out = est.run(t, z, phi)
    np.testing.assert_allclose(out["theta_star"][-1], theta, atol=2e-3)
    # the normalized error decays
    assert np.max(np.abs(out["error"][-500:])) < 1e-2 * np.max(np.abs(out["error"][:50]))


@pytest.mark.parametrize("algo", ["ls", "gradient"])
def test_theta_star_continuous_at_every_reset(algo: str, rng: np.random.Generator) -> None:
    t, phi = _excited_data(rng, n=1500)
    z = phi @ np.array([1.0, 0.5]) + np.sin(np.pi * t) * phi[:, 0]
    est = (
        ModifiedLeastSquares([6, 1], window=0.1, rho0=2400.0, rho1=0.005)
        if algo == "ls"
        else ModifiedGradient([6, 1], window=0.1, gamma=2400.0)
    )
    prev_hat = None
    prev_t0 = None
    jumps = []
    for k in range(t.size):
        e = est.step(float(t[k]), 1e-3, float(z[k]), phi[k])
        if e.reset:
            assert prev_hat is not None and prev_t0 is not None
            # theta^*_hat(t_r^-) from the coefficients held just before the reset (5.54) ...
            before = est.basis.Lambda(e.t0, prev_t0) @ prev_hat
            jumps.append(np.max(np.abs(e.theta_star - before)))
            assert e.reset_jump < 1e-12
        prev_t0 = e.t0
        prev_hat = est.theta.copy()  # coefficients after this step's update: theta_hat(t_{k+1}^-)
    assert len(jumps) == 14
    assert max(jumps) < 1e-10  # ... equals theta^*_hat(t_r) (5.55): continuity


def test_least_squares_covariance_reset_5_52(rng: np.random.Generator) -> None:
    t, phi = _excited_data(rng, n=3000)
    z = phi @ np.array([1.0, 2.0])
    ls = ModifiedLeastSquares([0, 0], window=10.0, rho0=10.0, rho1=1.0, reset_covariance_at_window=False)
    lam_min = []
    for k in range(t.size):
        ls.step(float(t[k]), 1e-3, float(z[k]), phi[k])
        lam_min.append(float(np.linalg.eigvalsh(ls.P)[0]))
        np.testing.assert_allclose(ls.P, ls.P.T)
    assert ls.covariance_resets >= 1
    assert min(lam_min) > 1.0  # every time lambda_min reached rho1 the reset put P back to rho0 I
    assert max(lam_min) <= 10.0 + 1e-9


def test_covariance_reset_at_window_start() -> None:
    ls = ModifiedLeastSquares([1], window=0.1, rho0=100.0, rho1=0.01)
    for k in range(60):
        ls.step(k * 1e-3 * 2, 2e-3, 1.0, [1.0])
        if k == 49:
            assert ls.P[0, 0] < 100.0
    # the 50th step started a new window: P was reset to rho0 I there, then updated 10 times
    assert ls.window_resets == 1
    fresh = ModifiedLeastSquares([1], window=0.1, rho0=100.0, rho1=0.01, t_start=0.1)
    for k in range(50, 60):
        fresh.step(k * 2e-3, 2e-3, 1.0, [1.0])
    np.testing.assert_allclose(ls.P, fresh.P, rtol=1e-12)


def test_bad_inputs_raise_before_state_changes() -> None:
    with pytest.raises(AssumptionError, match=r"\(5.49b\).*rho0 > rho1 > 0"):
        ModifiedLeastSquares([1], window=0.1, rho0=0.005, rho1=0.005)
    with pytest.raises(AssumptionError, match=r"\(5.49b\)"):
        ModifiedLeastSquares([1], window=0.1, rho0=1.0, rho1=-1.0)
    with pytest.raises(ValidationError, match="window length T"):
        ModifiedGradient([1], window=0.0, gamma=1.0)
    with pytest.raises(ValidationError, match="order of parameter 1 must be >= 0"):
        ModifiedGradient([1, -2], window=0.1, gamma=1.0)
    with pytest.raises(ValidationError, match="positive definite"):
        ModifiedGradient([1], window=0.1, gamma=[[1.0, 0.0], [0.0, -1.0]])
    gr = ModifiedGradient([1, 0], window=0.1, gamma=10.0)
    gr.step(0.0, 1e-3, 1.0, [1.0, 1.0])
    before = gr.theta.copy()
    with pytest.raises(ValidationError, match="z must be finite"):
        gr.step(1e-3, 1e-3, float("nan"), [1.0, 1.0])
    with pytest.raises(ValidationError, match="non-finite"):
        gr.step(1e-3, 1e-3, 1.0, [np.inf, 1.0])
    with pytest.raises(ValidationError, match="length 2"):
        gr.step(1e-3, 1e-3, 1.0, [1.0])
    with pytest.raises(ValidationError, match="dt must be > 0"):
        gr.step(1e-3, 0.0, 1.0, [1.0, 1.0])
    np.testing.assert_array_equal(gr.theta, before)
    gr.step(0.35, 1e-3, 1.0, [1.0, 1.0])
    with pytest.raises(ValidationError, match="non-decreasing"):
        gr.step(0.1, 1e-3, 1.0, [1.0, 1.0])


def test_first_order_filter_exact_step_response() -> None:
    f = FirstOrderFilter(300.0)
    out = [f.step(1e-3, 1.0) for _ in range(10)]
    np.testing.assert_allclose(out, 1.0 - np.exp(-300.0 * 1e-3 * np.arange(1, 11)), rtol=1e-12)
    g = FirstOrderFilter(300.0)
    seq = g.filter(1e-3, np.ones(10))
    np.testing.assert_allclose(seq[1:], out[:-1], rtol=1e-12)  # out[k] is the state before input k
    assert seq[0] == 0.0 and g.x == pytest.approx(out[-1], rel=1e-12)


def _max_residuals(dt: float, t_final: float = 3.0) -> tuple[float, float, float]:
    # y'' + a1 y' + a0 y = b1 u' + b0 u, theta* = [b1, b0, a1, a0] (5.4); u held over 10 ms.
    a1, a0, b1, b0 = 3.0, 2.0, 0.5, 4.0
    n = round(t_final / dt)
    tk = np.arange(n) * dt
    u = np.sin(5.0 * np.floor(tk / 0.01) * 0.01) + 0.5
    Ad, Bd, Cd, Dd, _ = cont2discrete(
        (np.array([[-a1, -a0], [1.0, 0.0]]), np.array([[1.0], [0.0]]), np.array([[b1, b0]]), np.zeros((1, 1))),
        dt,
        method="zoh",
    )
    _, y, _ = dlsim((Ad, Bd, Cd, Dd, dt), u)  # exact samples of the continuous plant
    y = y.reshape(-1)
    lam = [10.0, 25.0]  # Lambda(s) = (s + 5)^2
    gen = RegressorGenerator(lam)
    theta_star = np.array([b1, b0, a1, a0])
    theta_lambda = np.array([b1, b0, a1 - lam[0], a0 - lam[1]])  # (5.11)
    res_z, res_y = [], []
    for k in range(n):
        phi = gen.phi
        res_z.append(gen.z(y[k]) - theta_star @ phi)  # (5.15d)
        res_y.append(y[k] - theta_lambda @ phi)  # (5.15c)
        gen.step(dt, u[k], y[k])
    return float(np.max(np.abs(res_z))), float(np.max(np.abs(res_y))), float(np.max(np.abs(y)))


def test_regressor_generator_5_15_on_a_second_order_plant() -> None:
    # The generator holds y over a step (ZOH), so the identities hold up to O(dt): check size and order.
    rz1, ry1, scale = _max_residuals(1e-3)
    rz2, ry2, _ = _max_residuals(5e-4)
    assert rz1 < 5e-3 * scale and ry1 < 5e-3 * scale
    assert 1.8 < rz1 / rz2 < 2.2 and 1.8 < ry1 / ry2 < 2.2


def test_regressor_generator_needs_hurwitz_filter() -> None:
    with pytest.raises(AssumptionError, match=r"\(5.8\).*Hurwitz"):
        RegressorGenerator([-1.0, 2.0])
