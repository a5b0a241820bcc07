"""solve_are for AᵀP + PA + PRP + Q = 0 (2.4): residuals, both solutions, scipy agreement, errors."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from lipschitz_ctl.design.riccati import (
    are_residual,
    hamiltonian,
    is_hyperbolic,
    solve_are,
    solve_are_details,
    solve_lyapunov,
)
from lipschitz_ctl.errors import NumericalError, ValidationError


def random_case(rng: np.random.Generator, n: int, kind: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A = rng.standard_normal((n, n))
    if kind == "chapter2":  # Lemma 2.1's setting: A Hurwitz, R >= 0, Q > 0
        A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
        # small R, Q so that the Hamiltonian is hyperbolic (the ARE is solvable) in most draws
        G = rng.standard_normal((n, n)) * 0.1
        R = G @ G.T
        F = rng.standard_normal((n, n)) * 0.1
        Q = F @ F.T + 0.01 * np.eye(n)
    else:  # control CARE: R = -B Bᵀ
        B = rng.standard_normal((n, max(1, n // 2)))
        R = -B @ B.T
        F = rng.standard_normal((n, n))
        Q = F @ F.T + 0.1 * np.eye(n)
    return A, R, Q


@pytest.mark.parametrize("kind", ["chapter2", "care"])
@pytest.mark.parametrize("solution", ["stabilizing", "antistabilizing"])
def test_residual_and_closed_loop(kind: str, solution: str) -> None:
    # fixed integers: hash() of strings changes from process to process (PYTHONHASHSEED)
    seed = {("chapter2", "stabilizing"): 21, ("chapter2", "antistabilizing"): 22, ("care", "stabilizing"): 31,
            ("care", "antistabilizing"): 32}[kind, solution]
    rng = np.random.default_rng(seed)
    done = 0
    for _ in range(60):
        n = int(rng.integers(2, 12))
        A, R, Q = random_case(rng, n, kind)
        if not is_hyperbolic(hamiltonian(A, R, Q), rtol=1e-6):
            continue
        res = solve_are_details(A, R, Q, solution=solution)  # type: ignore[arg-type]
        P = res.P
        assert np.array_equal(P, P.T)
        assert are_residual(A, R, Q, P) <= 1e-10
        cl = np.linalg.eigvals(A + R @ P).real
        assert np.all(cl < 0) if solution == "stabilizing" else np.all(cl > 0)
        done += 1
    assert done >= 40


def test_both_solutions_positive_definite_in_lemma_2_1_setting(rng: np.random.Generator) -> None:
    """Lemma 2.1's 'unique' is wrong: both solutions are > 0 when A Hurwitz, R >= 0, Q > 0."""
    A, R, Q = random_case(rng, 4, "chapter2")
    P1 = solve_are(A, R, Q, solution="stabilizing")
    P2 = solve_are(A, R, Q, solution="antistabilizing")
    assert np.linalg.eigvalsh(P1).min() > 0
    assert np.linalg.eigvalsh(P2).min() > 0
    assert np.linalg.norm(P1 - P2) > 1e-3 * np.linalg.norm(P2)


def test_agrees_with_scipy_care(rng: np.random.Generator) -> None:
    for _ in range(20):
        n = int(rng.integers(2, 9))
        A = rng.standard_normal((n, n))
        B = rng.standard_normal((n, 2))
        Rw = np.diag(rng.uniform(0.5, 2.0, 2))
        Q = np.eye(n)
        X = sla.solve_continuous_are(A, B, Q, Rw)
        P = solve_are(A, -B @ np.linalg.solve(Rw, B.T), Q)
        assert np.linalg.norm(P - X) <= 1e-9 * np.linalg.norm(X)


def test_non_hyperbolic_reports_distance() -> None:
    # scalar: a² ... H = [[0, 1], [-1, 0]] has eigenvalues ±i
    with pytest.raises(NumericalError, match=r"not hyperbolic.*\|Re λ\|/\|\|H\|\|"):
        solve_are(np.array([[0.0]]), np.array([[1.0]]), np.array([[1.0]]))


def test_asymmetric_R_rejected() -> None:
    with pytest.raises(ValidationError, match="R must be symmetric"):
        solve_are(-np.eye(2), np.array([[0.0, 1.0], [0.0, 0.0]]), np.eye(2))


def test_shape_and_value_errors() -> None:
    with pytest.raises(ValidationError, match="square"):
        solve_are(np.ones((2, 3)), np.eye(2), np.eye(2))
    with pytest.raises(ValidationError, match="non-finite"):
        solve_are(np.array([[np.inf]]), np.eye(1), np.eye(1))
    with pytest.raises(ValidationError, match="solution must be"):
        solve_are(-np.eye(2), np.eye(2), np.eye(2), solution="best")  # type: ignore[arg-type]


def test_lyapunov_residual_and_singular_case(rng: np.random.Generator) -> None:
    for _ in range(20):
        n = int(rng.integers(2, 10))
        A = rng.standard_normal((n, n)) - 3 * np.eye(n)
        F = rng.standard_normal((n, n))
        Q = F @ F.T
        P = solve_lyapunov(A, Q)
        assert np.array_equal(P, P.T)
        assert np.linalg.norm(A.T @ P + P @ A + Q) <= 1e-11 * (np.linalg.norm(A) * np.linalg.norm(P) + 1)
    with pytest.raises(NumericalError, match="singular"):
        solve_lyapunov(np.array([[1.0, 0.0], [0.0, -1.0]]), np.eye(2))
