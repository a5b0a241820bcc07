"""Lemma 6.4 (6.68, corrected) and Remark 6.12 checked against solved Lyapunov equations."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from lipschitz_ctl.design.bounds import lyapunov_trace_bounds, mu_max, mu_min
from lipschitz_ctl.design.riccati import solve_lyapunov
from lipschitz_ctl.errors import AssumptionError, ValidationError

RTOL = 1e-9  # rounding only


def _orthogonal(rng: np.random.Generator, n: int, *, complex_: bool = False) -> np.ndarray:
    G = rng.standard_normal((n, n)) + (1j * rng.standard_normal((n, n)) if complex_ else 0)
    U, _ = np.linalg.qr(G)
    return U


def _mu_negative_matrix(rng: np.random.Generator, n: int, *, complex_: bool = False) -> np.ndarray:
    """A = S + K, S Hermitian negative definite (eigenvalues log-uniform, up to 6 decades), K skew."""
    decades = rng.uniform(0.0, 6.0)
    d = 10.0 ** rng.uniform(-decades / 2, decades / 2, size=n)
    U = _orthogonal(rng, n, complex_=complex_)
    S = -(U * d) @ U.conj().T
    G = rng.standard_normal((n, n)) + (1j * rng.standard_normal((n, n)) if complex_ else 0)
    K = (G - G.conj().T) * 10.0 ** rng.uniform(-3, 2)
    return S + K


def _psd(rng: np.random.Generator, n: int, *, complex_: bool = False) -> np.ndarray:
    """Random Hermitian p.s.d. matrix of random rank 1..n, eigenvalues spread over up to 6 decades."""
    r = int(rng.integers(1, n + 1))
    G = rng.standard_normal((n, r)) + (1j * rng.standard_normal((n, r)) if complex_ else 0)
    G = G * 10.0 ** rng.uniform(-3, 3, size=r)
    return G @ G.conj().T


def test_bounds_hold_on_random_real_cases() -> None:
    rng = np.random.default_rng(6068)
    ratios_upper, ratios_lower = [], []
    for _ in range(200):
        n = int(rng.integers(2, 11))
        A = _mu_negative_matrix(rng, n)
        Q = _psd(rng, n)
        P = solve_lyapunov(A, Q)
        tr = float(np.trace(P))
        b = lyapunov_trace_bounds(A, Q)
        assert b.lower <= b.upper
        assert b.lower <= tr * (1 + RTOL), (b, tr)
        assert tr <= b.upper * (1 + RTOL), (b, tr)
        ratios_upper.append(b.upper / tr)
        ratios_lower.append(tr / b.lower)
    # the cases span nearly tight to very loose
    assert min(ratios_upper) < 1.5 and max(ratios_upper) > 100
    assert min(ratios_lower) < 1.5


def test_bounds_hold_on_random_complex_cases() -> None:
    rng = np.random.default_rng(6067)
    for _ in range(40):
        n = int(rng.integers(2, 8))
        A = _mu_negative_matrix(rng, n, complex_=True)
        Q = _psd(rng, n, complex_=True)
        # scipy solves A_ X + X A_ᴴ = Q_; with A_ = Aᴴ, Q_ = −Q this is AᴴP + PA + Q = 0
        P = sla.solve_continuous_lyapunov(A.conj().T, -Q)
        assert np.linalg.norm(A.conj().T @ P + P @ A + Q) <= 1e-9 * np.linalg.norm(Q) * max(1, np.linalg.cond(A))
        tr = float(np.trace(P).real)
        b = lyapunov_trace_bounds(A, Q)
        assert b.lower * (1 - RTOL) <= tr <= b.upper * (1 + RTOL)


def test_remark_6_12_negative_semidefinite_q() -> None:
    rng = np.random.default_rng(612)
    for _ in range(50):
        n = int(rng.integers(2, 9))
        A = _mu_negative_matrix(rng, n)
        Q = -_psd(rng, n)
        tr = float(np.trace(solve_lyapunov(A, Q)))
        b = lyapunov_trace_bounds(A, Q)
        assert b.upper < 0
        assert b.lower * (1 + RTOL) <= tr <= b.upper * (1 - RTOL)


def test_both_ends_attained_when_symmetric_part_is_scalar() -> None:
    """A = aI + K, K skew: μ_m = μ_M = a and tr(P) = −tr(Q)/(2a) exactly; also n = 1."""
    rng = np.random.default_rng(1)
    for _ in range(30):
        n = int(rng.integers(1, 9))
        a = -(10.0 ** rng.uniform(-2, 2))
        G = rng.standard_normal((n, n))
        A = a * np.eye(n) + 10.0 * (G - G.T)
        Q = _psd(rng, n)
        tr = float(np.trace(solve_lyapunov(A, Q)))
        b = lyapunov_trace_bounds(A, Q)
        expected = -np.trace(Q) / (2 * a)
        assert b.lower == pytest.approx(expected, rel=1e-12)
        assert b.upper == pytest.approx(expected, rel=1e-12)
        assert tr == pytest.approx(expected, rel=1e-8)


def test_each_end_attained_by_rank_one_q_on_extreme_mode() -> None:
    """For symmetric A, Q = vvᵀ with v the eigenvector of λ_max (λ_min) attains the upper (lower) end."""
    rng = np.random.default_rng(2)
    for _ in range(20):
        n = int(rng.integers(2, 11))
        U = _orthogonal(rng, n)
        lam = -np.sort(10.0 ** rng.uniform(-2, 2, size=n))[::-1]  # ascending: lam[0] most negative
        A = (U * lam) @ U.T
        for k, end in ((int(np.argmax(lam)), "upper"), (int(np.argmin(lam)), "lower")):
            v = U[:, k : k + 1]
            Q = v @ v.T
            tr = float(np.trace(solve_lyapunov(A, Q)))
            b = lyapunov_trace_bounds(A, Q)
            assert tr == pytest.approx(getattr(b, end), rel=1e-9)


def test_printed_6_68_is_swapped() -> None:
    """Erratum: printed (6.68) −tr(Q)/(2μ_M) <= tr(P) <= −tr(Q)/(2μ_m) fails; the proof's order holds."""
    A = np.diag([-1.0, -10.0])
    Q = np.eye(2)
    tr = float(np.trace(solve_lyapunov(A, Q)))
    assert tr == pytest.approx(0.55, rel=1e-12)  # P = diag(1/2, 1/20)
    printed_lower = -np.trace(Q) / (2 * mu_max(A))
    printed_upper = -np.trace(Q) / (2 * mu_min(A))
    assert (printed_lower, printed_upper) == pytest.approx((1.0, 0.1))
    assert not (printed_lower <= tr <= printed_upper)
    b = lyapunov_trace_bounds(A, Q)
    assert (b.lower, b.upper) == pytest.approx((0.1, 1.0))


def test_hurwitz_but_mu_max_nonnegative_is_refused() -> None:
    A = np.array([[-1.0, 10.0], [0.0, -1.0]])  # Hurwitz, μ_M = 4
    with pytest.raises(AssumptionError, match=r"Lemma 6\.4 \(μ_M\(A\) < 0\).*μ_M\(A\) = .* = 4 >= 0") as exc:
        lyapunov_trace_bounds(A, np.eye(2))
    assert exc.value.values["spectral_abscissa"] == pytest.approx(-1.0)
    assert "not Hurwitz" not in str(exc.value)


def test_non_hurwitz_is_refused() -> None:
    with pytest.raises(AssumptionError, match=r"μ_M\(A\) = .*0\.5 >= 0.*A is not Hurwitz"):
        lyapunov_trace_bounds(np.diag([-1.0, 0.5]), np.eye(2))


def test_indefinite_or_asymmetric_q_is_refused() -> None:
    A = -np.eye(2)
    with pytest.raises(AssumptionError, match=r"Lemma 6\.4 \(Q = Qᴴ ≥ 0\).*semi-definite.*\[-1, 1\]"):
        lyapunov_trace_bounds(A, np.diag([1.0, -1.0]))
    with pytest.raises(AssumptionError, match=r"Lemma 6\.4 \(Q = Qᴴ ≥ 0\).*symmetric"):
        lyapunov_trace_bounds(A, np.array([[1.0, 1.0], [0.0, 1.0]]))


def test_bad_shapes_and_values_are_refused() -> None:
    with pytest.raises(ValidationError, match=r"Q must be 2x2"):
        lyapunov_trace_bounds(-np.eye(2), np.eye(3))
    with pytest.raises(ValidationError, match=r"A must be square"):
        lyapunov_trace_bounds(np.ones((2, 3)), np.eye(2))
    with pytest.raises(ValidationError, match=r"non-finite"):
        lyapunov_trace_bounds(np.array([[np.nan, 0.0], [0.0, -1.0]]), np.eye(2))


def test_6_77_ratio_bounds_follow_corrected_order() -> None:
    """(6.77) follows from (6.68): corrected −2μ_M <= tr(Q)/tr(P) <= −2μ_m. The printed (6.77)/(6.78)
    upper end −2μ_M fails: A = [[−1, 1], [0, −1]], Q = I gives tr(Q)/tr(P) = 1.6 and
    λ_min(Q)/λ_max(P) = 1.1056 > −2μ_M(A) = 1."""
    A = np.array([[-1.0, 1.0], [0.0, -1.0]])
    Q = np.eye(2)
    P = solve_lyapunov(A, Q)
    assert mu_max(A) == pytest.approx(-0.5) and mu_min(A) == pytest.approx(-1.5)
    ratio = 2.0 / np.trace(P)
    assert ratio == pytest.approx(1.6, rel=1e-12)
    assert 1.0 / np.linalg.eigvalsh(P)[-1] > -2 * mu_max(A)  # printed (6.78) violated
    b = lyapunov_trace_bounds(A, Q)
    assert np.trace(Q) / b.upper <= ratio <= np.trace(Q) / b.lower
    rng = np.random.default_rng(677)
    for _ in range(50):
        n = int(rng.integers(2, 8))
        A = _mu_negative_matrix(rng, n)
        P = solve_lyapunov(A, np.eye(n))
        assert 1.0 / np.linalg.eigvalsh(P)[-1] <= -2 * mu_min(A) * (1 + RTOL)  # corrected (6.78)
