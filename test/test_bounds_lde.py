"""Lemma 6.2 (6.36), Theorem 6.5 (6.49) and Remark 6.9 (6.54) against integrated solutions.

Actual transition matrices and LDE solutions come from scipy.linalg.expm /
Van Loan's block exponential (constant coefficients) or from
scipy.integrate.solve_ivp (DOP853, rtol 1e-12) for time-varying ones.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from lipschitz_ctl.design.bounds import (
    lde_trace_bounds,
    lde_trace_bounds_constant,
    lyapunov_trace_bounds,
    transition_trace_bounds,
)
from lipschitz_ctl.errors import AssumptionError, ValidationError

RTOL = 1e-9  # rounding (expm, eigvalsh)
RTOL_ODE = 1e-8  # rounding plus integration error of two rtol=1e-12 integrations

Matrix = np.ndarray


def _mat(rng: np.random.Generator, n: int, complex_: bool = False) -> Matrix:
    return rng.standard_normal((n, n)) + (1j * rng.standard_normal((n, n)) if complex_ else 0)


def _psd(rng: np.random.Generator, n: int, complex_: bool = False) -> Matrix:
    r = int(rng.integers(1, n + 1))
    G = rng.standard_normal((n, r)) + (1j * rng.standard_normal((n, r)) if complex_ else 0)
    G = G * 10.0 ** rng.uniform(-2, 2, size=r)
    return G @ G.conj().T


def _random_constant_A(rng: np.random.Generator, n: int, complex_: bool = False) -> Matrix:
    """Stable, unstable, stiff (norm up to 1e3) or strongly non-normal."""
    kind = rng.integers(4)
    M = _mat(rng, n, complex_)
    if kind == 0:
        return M
    if kind == 1:
        return M - 3 * np.eye(n)
    if kind == 2:
        U, _ = np.linalg.qr(_mat(rng, n, complex_))
        return (U * -(10.0 ** rng.uniform(-1, 3, size=n))) @ U.conj().T + 0.1 * M
    return np.triu(M, 1) * 20 - np.eye(n)


def _transition(A_of_t: Callable[[float], Matrix], n: int, tau: float, t: float) -> Matrix:
    """Φ(t, τ) of ẋ = A(t)x by DOP853 (rtol 1e-12)."""
    y0 = np.eye(n, dtype=complex).ravel()
    sol = solve_ivp(
        lambda s, y: (A_of_t(s) @ y.reshape(n, n)).ravel(), (tau, t), y0, method="DOP853", rtol=1e-12, atol=1e-14
    )
    assert sol.success
    return sol.y[:, -1].reshape(n, n)


def _lde(A_of_t, Q_of_t, P0: Matrix, t_eval: np.ndarray) -> np.ndarray:
    """tr P(t) for Ṗ = AᴴP + PA + Q by DOP853 (rtol 1e-12)."""
    n = P0.shape[0]

    def rhs(s: float, y: np.ndarray) -> np.ndarray:
        P = y.reshape(n, n)
        A = A_of_t(s)
        return (A.conj().T @ P + P @ A + Q_of_t(s)).ravel()

    sol = solve_ivp(
        rhs, (t_eval[0], t_eval[-1]), P0.astype(complex).ravel(), t_eval=t_eval, method="DOP853", rtol=1e-12,
        atol=1e-14 * max(1.0, float(np.trace(P0).real)),
    )
    assert sol.success
    return np.array([np.trace(sol.y[:, k].reshape(n, n)).real for k in range(len(t_eval))])


def _contains(lower: float, value: float, upper: float, rtol: float, atol: float = 0.0) -> bool:
    slack = rtol * abs(value) + atol
    return lower - slack <= value <= upper + slack


# ---------------------------------------------------------------- Lemma 6.2 (6.36)


def test_lemma_6_2_constant_a_random_cases() -> None:
    rng = np.random.default_rng(636)
    for k in range(200):
        n = int(rng.integers(2, 11))
        complex_ = k % 5 == 0
        A = _random_constant_A(rng, n, complex_)
        X = np.eye(n) if k % 7 == 0 else _psd(rng, n, complex_)  # X = I is Remark 6.5 (6.41)
        s = rng.uniform(0, 2) / max(1.0, np.linalg.norm(A, 2) / 50)
        tau = rng.uniform(-1, 1)
        Phi = sla.expm(A * s)
        actual = float(np.trace(Phi @ X @ Phi.conj().T).real)
        b = transition_trace_bounds(A, X, tau + s, tau)
        assert _contains(b.lower, actual, b.upper, RTOL, atol=1e-13 * np.trace(X).real), (k, b, actual)


def _time_varying_A(rng: np.random.Generator, n: int, complex_: bool = False) -> Callable[[float], Matrix]:
    A0, A1, A2 = _mat(rng, n, complex_), _mat(rng, n, complex_), _mat(rng, n, complex_)
    w = rng.uniform(0.5, 5)
    return lambda t: A0 - np.eye(n) + np.sin(w * t) * A1 + 0.3 * t * A2


def test_lemma_6_2_time_varying_random_cases() -> None:
    rng = np.random.default_rng(6362)
    for k in range(24):
        n = int(rng.integers(2, 7))
        A = _time_varying_A(rng, n, complex_=k % 4 == 0)
        X = _psd(rng, n, complex_=k % 4 == 0)
        tau, t = 0.3, 0.3 + rng.uniform(0.1, 1.5)
        Phi = _transition(A, n, tau, t)
        actual = float(np.trace(Phi @ X @ Phi.conj().T).real)
        b = transition_trace_bounds(A, X, t, tau)
        assert _contains(b.lower, actual, b.upper, RTOL_ODE), (k, b, actual)


def test_lemma_6_2_exact_for_scalar_plus_skew() -> None:
    """A(t) = a(t)I + S(t), S skew-Hermitian: tr(ΦXΦᴴ) = tr(X)e^{2∫a}, both ends attained."""
    rng = np.random.default_rng(3)
    for k in range(10):
        n = int(rng.integers(1, 6))
        G = _mat(rng, n, complex_=k % 2 == 0)
        S = G - G.conj().T

        def A(t: float, S: Matrix = S, n: int = n) -> Matrix:
            return (np.cos(t) - 0.5) * np.eye(n) + (1 + t) * S

        X = _psd(rng, n)
        Phi = _transition(A, n, 0.0, 2.0)
        actual = float(np.trace(Phi @ X @ Phi.conj().T).real)
        exact = float(np.trace(X)) * np.exp(2 * (np.sin(2.0) - 1.0))
        b = transition_trace_bounds(A, X, 2.0, 0.0)
        assert actual == pytest.approx(exact, rel=RTOL_ODE)
        assert b.lower == pytest.approx(exact, rel=1e-10)
        assert b.upper == pytest.approx(exact, rel=1e-10)


def test_lemma_6_2_bad_input() -> None:
    with pytest.raises(AssumptionError, match=r"Lemma 6\.2 \(t ≥ τ\).*t = 0 < τ = 1"):
        transition_trace_bounds(-np.eye(2), np.eye(2), 0.0, 1.0)
    with pytest.raises(AssumptionError, match=r"Lemma 6\.2 \(X = Xᴴ ≥ 0\).*λ_min\(X\) = -2"):
        transition_trace_bounds(-np.eye(2), np.diag([1.0, -2.0]), 1.0)
    with pytest.raises(AssumptionError, match=r"Lemma 6\.2 \(X = Xᴴ ≥ 0\).*symmetric \(Hermitian\)"):
        transition_trace_bounds(-np.eye(2), np.array([[1.0, 1j], [1j, 1.0]]), 1.0)
    with pytest.raises(ValidationError, match=r"A\(0\.5\) must be 2x2"):
        transition_trace_bounds(lambda t: np.eye(2) if t < 0.1 else np.eye(3), np.eye(2), 1.0)
    with pytest.raises(ValidationError, match=r"X must be 2x2"):
        transition_trace_bounds(-np.eye(2), np.eye(3), 1.0)


# ---------------------------------------------------------------- Theorem 6.5 (6.49), Remark 6.9 (6.54)


def _constant_lde_traces(A: Matrix, Q: Matrix, P0: Matrix, h: float, steps: int) -> list[float]:
    """tr P(jh), j = 0..steps, for Ṗ = AᴴP + PA + Q, P(0) = P0, constant A, Q (independent of the code under test).

    P(s) = E(s)ᴴ P0 E(s) + W(s), E = e^{As}, W(s) = ∫_0^s e^{Aᴴr} Q e^{Ar} dr. W for a short step
    h/2^k (‖A‖h/2^k <= 0.05) comes from Van Loan's block exponential expm([[−Aᴴ, Q], [0, A]]·),
    then doubling W(2r) = W(r) + E(r)ᴴ W(r) E(r), E(2r) = E(r)², and stepping
    W(s + h) = W(h) + E(h)ᴴ W(s) E(h): sums of p.s.d. terms, so no cancellation even where e^{±As}
    is huge (Van Loan over the whole step cancels catastrophically there).
    """
    n = A.shape[0]
    k = max(0, int(np.ceil(np.log2(max(np.linalg.norm(A, 2) * h, 1e-300) / 0.05))))
    F = sla.expm(np.block([[-A.conj().T, Q], [np.zeros((n, n)), A]]) * (h / 2**k))
    E = F[n:, n:]
    W = E.conj().T @ F[:n, n:]
    for _ in range(k):
        W = W + E.conj().T @ W @ E
        E = E @ E
    out = [float(np.trace(P0).real)]
    Ws, Es = np.zeros_like(W), np.eye(n)
    for _ in range(steps):
        Ws = W + E.conj().T @ Ws @ E
        Es = Es @ E
        out.append(float(np.trace(Es.conj().T @ P0 @ Es + Ws).real))
    return out


def test_theorem_6_5_constant_coefficients_random_cases() -> None:
    rng = np.random.default_rng(649)
    for k in range(200):
        n = int(rng.integers(2, 11))
        complex_ = k % 5 == 0
        A = _random_constant_A(rng, n, complex_)
        Q, P0 = _psd(rng, n, complex_), (_psd(rng, n, complex_) if k % 3 else np.zeros((n, n)))
        h = rng.uniform(0.03, 0.7) / max(1.0, np.linalg.norm(A, 2) / 50)
        t = 1.0 + h * np.arange(4)
        b = lde_trace_bounds(A, Q, P0, t)
        actual = _constant_lde_traces(A, Q, P0, h, 3)
        for j in range(len(t)):
            scale = 1e-12 * (np.trace(P0).real + np.trace(Q).real * (t[j] - t[0]))
            assert _contains(b.lower[j], actual[j], b.upper[j], RTOL, atol=scale), (k, j, b, actual)


def _time_varying_Q(rng: np.random.Generator, n: int, complex_: bool = False) -> Callable[[float], Matrix]:
    G0, G1 = _mat(rng, n, complex_), _mat(rng, n, complex_)
    w = rng.uniform(0.5, 4)

    def Q(t: float) -> Matrix:
        G = G0 + np.cos(w * t) * G1
        return G @ G.conj().T

    return Q


def test_theorem_6_5_time_varying_random_cases() -> None:
    rng = np.random.default_rng(6495)
    for k in range(24):
        n = int(rng.integers(2, 6))
        complex_ = k % 4 == 0
        A, Q = _time_varying_A(rng, n, complex_), _time_varying_Q(rng, n, complex_)
        P0 = _psd(rng, n, complex_)
        t = np.linspace(0.2, 0.2 + rng.uniform(0.2, 1.5), 5)
        actual = _lde(A, Q, P0, t)
        b = lde_trace_bounds(A, Q, P0, t)
        for j in range(len(t)):
            assert _contains(b.lower[j], actual[j], b.upper[j], RTOL_ODE), (k, j, b, actual)


def test_theorem_6_5_exact_for_scalar_plus_skew() -> None:
    """A(t) = a(t)I + S(t): tr P(t) equals both bounds (computed along the general time-varying path)."""
    rng = np.random.default_rng(5)
    n = 4
    G = _mat(rng, n)
    S = G - G.T
    Qf = _time_varying_Q(rng, n)

    def A(t: float) -> Matrix:
        return (np.sin(3 * t) - 0.7) * np.eye(n) + t * S

    P0 = _psd(rng, n)
    t = np.linspace(0.0, 2.0, 9)
    actual = _lde(A, Qf, P0, t)
    b = lde_trace_bounds(A, Qf, P0, t)
    np.testing.assert_allclose(b.lower, actual, rtol=RTOL_ODE)
    np.testing.assert_allclose(b.upper, actual, rtol=RTOL_ODE)


def test_ode_path_equals_closed_form_6_54() -> None:
    """Constant coefficients passed as callables take the ODE path; it must agree with (6.54)."""
    rng = np.random.default_rng(654)
    for _ in range(8):
        n = int(rng.integers(2, 8))
        A, Q, P0 = _random_constant_A(rng, n), _psd(rng, n), _psd(rng, n)
        A = A / max(1.0, np.linalg.norm(A, 2) / 20)
        t = np.linspace(0.0, 1.0, 6)
        closed = lde_trace_bounds_constant(A, Q, P0, t)
        ode = lde_trace_bounds(lambda s, A=A: A, lambda s, Q=Q: Q, P0, t)
        np.testing.assert_allclose(ode.lower, closed.lower, rtol=1e-9)
        np.testing.assert_allclose(ode.upper, closed.upper, rtol=1e-9)


def test_closed_form_independent_check_and_zero_mu() -> None:
    """(6.54) with μ_M = 0 (A skew): upper bound tr(P0) + tr(Q)t, attained since A is skew (μ_m = μ_M = 0)."""
    A = np.array([[0.0, 2.0], [-2.0, 0.0]])
    Q, P0 = np.diag([1.0, 3.0]), np.diag([2.0, 0.5])
    t = np.array([0.0, 0.5, 4.0])
    b = lde_trace_bounds_constant(A, Q, P0, t)
    np.testing.assert_allclose(b.upper, 2.5 + 4.0 * t, rtol=1e-14)
    np.testing.assert_allclose(b.lower, 2.5 + 4.0 * t, rtol=1e-14)
    for j in range(3):
        assert _constant_lde_traces(A, Q, P0, t[j], 1)[1] == pytest.approx(2.5 + 4.0 * t[j], rel=1e-12)


def test_steady_state_limits_give_corrected_lemma_6_4() -> None:
    """Remark 6.11: as t → ∞ (6.49) tends to [−tr(Q)/(2μ_m), −tr(Q)/(2μ_M)], the corrected (6.68)."""
    rng = np.random.default_rng(611)
    n = 5
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    G = rng.standard_normal((n, n))
    A = (U * -np.array([0.5, 1.0, 2.0, 3.0, 4.0])) @ U.T + (G - G.T)
    Q, P0 = _psd(rng, n), _psd(rng, n)
    far = lde_trace_bounds(A, Q, P0, [0.0, 200.0])
    lyap = lyapunov_trace_bounds(A, Q)
    assert far.lower[-1] == pytest.approx(lyap.lower, rel=1e-12)
    assert far.upper[-1] == pytest.approx(lyap.upper, rel=1e-12)


def test_theorem_6_5_bad_input() -> None:
    def Q_bad(t: float) -> Matrix:
        return np.diag([1.0, np.cos(t)])  # indefinite once t > π/2

    after_half_pi = r"at t = (1\.5[7-9]|1\.[6-9]|2\.|3).*λ_min\(Q\(t\)\) = -"
    with pytest.raises(AssumptionError, match=r"Theorem 6\.5 \(Q\(t\) = Q\(t\)ᴴ ≥ 0\).*" + after_half_pi):
        lde_trace_bounds(-np.eye(2), Q_bad, np.eye(2), [0.0, 3.0])
    with pytest.raises(AssumptionError, match=r"Theorem 6\.5 \(P₀ = P₀ᴴ ≥ 0\).*λ_min\(P0\) = -1"):
        lde_trace_bounds(-np.eye(2), np.eye(2), np.diag([1.0, -1.0]), [0.0, 1.0])
    with pytest.raises(AssumptionError, match=r"Theorem 6\.5 \(Q = Qᴴ ≥ 0\)"):
        lde_trace_bounds_constant(-np.eye(2), -np.eye(2), np.eye(2), [0.0, 1.0])
    with pytest.raises(AssumptionError, match=r"Theorem 6\.5 \(t ≥ t₀\).*t\[0\] = 0 < t₀ = 1"):
        lde_trace_bounds(-np.eye(2), np.eye(2), np.eye(2), [0.0, 1.0], t0=1.0)
    with pytest.raises(ValidationError, match=r"non-decreasing"):
        lde_trace_bounds(-np.eye(2), np.eye(2), np.eye(2), [0.0, 2.0, 1.0])
    with pytest.raises(ValidationError, match=r"Q\(0\) must be 2x2"):
        lde_trace_bounds(-np.eye(2), lambda t: np.eye(3), np.eye(2), [0.0, 1.0])
