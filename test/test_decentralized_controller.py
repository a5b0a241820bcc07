"""Runtime classes (3.43)/(3.44): explicit time, own output only, validation before state changes."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from lipschitz_ctl.controllers.decentralized import DecentralizedController, LocalController
from lipschitz_ctl.errors import ValidationError
from lipschitz_ctl.models.large_scale import example_3_1

A = np.array([[0.0, 1.0], [-2.0, -3.0]])
B = np.array([[0.0], [1.0]])
C = np.array([[1.0, 0.0]])
K = np.array([[-1.0, -0.5]])
L = np.array([[2.0], [1.0]])


def test_observer_step_matches_the_exact_zoh_solution() -> None:
    rng = np.random.default_rng(3)
    x0 = rng.normal(size=2)
    c = LocalController(A, B, C, K, L, xhat0=x0)
    y, dt = 0.7, 0.001  # RK4 local error ~ (dt·‖A − LC‖)⁵/5! ≈ 1e-14
    u = c.step(0.0, dt, [y])
    np.testing.assert_allclose(u, K @ x0)  # (3.43) at the start of the period
    # (3.44) with u and y held: x̂' = (A - LC)x̂ + Bu + Ly, solved exactly by the matrix exponential.
    F = A - L @ C
    g = B @ u + L[:, 0] * y
    Phi = sla.expm(F * dt)
    exact = Phi @ x0 + np.linalg.solve(F, (Phi - np.eye(2)) @ g)
    np.testing.assert_allclose(c.xhat, exact, rtol=0, atol=1e-12)


def test_estimate_converges_to_the_plant_state() -> None:
    # Linear plant under (3.43)/(3.44): the error obeys (3.46) with h = 0 and decays like e^{(A-LC)t}.
    c = LocalController(A, B, C, K, L)
    x = np.array([1.0, -1.0])
    dt = 1e-3
    for k in range(5000):
        u = c.step(k * dt, dt, C @ x)
        Bu = B @ u
        x = x + dt / 6 * sum(  # RK4 of the plant with u held
            w * v for w, v in zip((1, 2, 2, 1), _rk4_stages(lambda z, Bu=Bu: A @ z + Bu, x, dt), strict=True)
        )
    err = np.linalg.norm(x - c.xhat)
    decay = np.exp(np.max(np.linalg.eigvals(A - L @ C).real) * 5.0)
    assert err < 5 * decay * np.sqrt(2)
    assert np.linalg.norm(x) < 1e-2


def _rk4_stages(f, x, dt):  # type: ignore[no-untyped-def]
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return k1, k2, k3, k4


def test_each_subsystem_uses_only_its_own_output() -> None:
    p = example_3_1()
    Ks = [np.array([[-1.0, -0.1]]), np.array([[-0.1, -0.2, -0.3]])]
    Ls = [np.array([[1.0], [2.0]]), np.array([[1.0], [0.5], [0.2]])]
    a = DecentralizedController.from_gains(p.A, p.B, p.C, Ks, Ls)
    b = DecentralizedController.from_gains(p.A, p.B, p.C, Ks, Ls)
    for k in range(20):
        ua = a.step(0.01 * k, 0.01, [[1.0], [np.sin(k)]])
        ub = b.step(0.01 * k, 0.01, [[1.0], [5.0 * np.cos(3 * k)]])
        np.testing.assert_array_equal(ua[0], ub[0])  # subsystem 1 does not see y_2
    assert not np.allclose(a.xhat()[2:], b.xhat()[2:])


def test_bad_input_raises_before_any_state_change() -> None:
    c = LocalController(A, B, C, K, L, xhat0=[1.0, 2.0])
    c.step(1.0, 0.01, [0.0])
    before = c.xhat
    with pytest.raises(ValidationError, match=r"dt must be > 0"):
        c.step(1.01, 0.0, [0.0])
    with pytest.raises(ValidationError, match=r"y must have length 1"):
        c.step(1.01, 0.01, [0.0, 1.0])
    with pytest.raises(ValidationError, match=r"time went backwards"):
        c.step(0.5, 0.01, [0.0])
    with pytest.raises(ValidationError, match=r"K must have 2 columns"):
        LocalController(A, B, C, np.ones((1, 3)), L)
    np.testing.assert_array_equal(c.xhat, before)
    p = example_3_1()
    d = DecentralizedController.from_gains(p.A, p.B, p.C, [np.zeros((1, 2)), np.zeros((1, 3))],
                                           [np.zeros((2, 1)), np.zeros((3, 1))])
    x_before = d.xhat()
    with pytest.raises(ValidationError, match=r"y_2 must have length 1"):
        d.step(0.0, 0.01, [[1.0], [1.0, 2.0]])
    with pytest.raises(ValidationError, match=r"need one output per subsystem \(2\), got 1"):
        d.step(0.0, 0.01, [[1.0]])
    np.testing.assert_array_equal(d.xhat(), x_before)
