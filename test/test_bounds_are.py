"""Theorem 6.10 (6.89a/b) and Corollary 6.2 (6.96) checked against actual ARE solutions.

Two independent sources of solutions P ≥ 0 of AᵀP + PA + PRP + Q = 0:
constructed ones (pick P > 0, R ≥ 0, Q ≥ 0, skew K, then A = P⁻¹(K − (Q + PRP)/2)
solves the ARE exactly; every ARE with a solution P > 0 has this form, A need
not be Hurwitz), and solve_are's stabilizing / anti-stabilizing solutions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lipschitz_ctl.design.bounds import (
    are_necessary_conditions,
    are_trace_bounds,
    check_are_necessary_conditions,
    mu_min,
)
from lipschitz_ctl.design.riccati import are_residual, solve_are
from lipschitz_ctl.errors import AssumptionError, NumericalError, ValidationError

RTOL = 1e-9  # rounding only


def _spd(rng: np.random.Generator, n: int, decades: float) -> np.ndarray:
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    d = 10.0 ** rng.uniform(-decades / 2, decades / 2, size=n)
    return (U * d) @ U.T


def _psd(rng: np.random.Generator, n: int, rank: int, scale: float = 1.0) -> np.ndarray:
    G = rng.standard_normal((n, rank)) * scale
    return G @ G.T


def _constructed_case(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    n = int(rng.integers(2, 11))
    P = _spd(rng, n, rng.uniform(0, 5))
    r_rank = int(rng.choice([0, int(rng.integers(1, n)), n]))  # R = 0, singular R ≥ 0, R > 0
    R = _psd(rng, n, r_rank, 10.0 ** rng.uniform(-2, 1))
    Q = _psd(rng, n, int(rng.integers(1, n + 1)), 10.0 ** rng.uniform(-2, 2))
    G = rng.standard_normal((n, n))
    K = (G - G.T) * 10.0 ** rng.uniform(-2, 1)
    A = np.linalg.solve(P, K - 0.5 * (Q + P @ R @ P))
    return A, R, Q, P


def test_bounds_hold_on_constructed_solutions() -> None:
    rng = np.random.default_rng(689)
    n_positive_R = 0
    for _ in range(200):
        A, R, Q, P = _constructed_case(rng)
        assert are_residual(A, R, Q, P) < 1e-10
        tr = float(np.trace(P))
        b = are_trace_bounds(A, R, Q)
        assert b.lower * (1 - RTOL) <= tr <= b.upper * (1 + RTOL), (b, tr)
        c = are_necessary_conditions(A, R, Q)
        assert c.hold and c.printed_6_96b
        if np.linalg.eigvalsh(R)[0] > 1e-12 * np.linalg.norm(R, 2):
            n_positive_R += 1
            assert math.isfinite(b.upper)
    assert n_positive_R > 40


def test_bounds_hold_on_solve_are_solutions() -> None:
    """Random A (Hurwitz or not), R ≥ 0, Q ≥ 0: every p.s.d. solution found lies in the bounds."""
    rng = np.random.default_rng(6089)
    checked = 0
    for _ in range(200):
        n = int(rng.integers(2, 11))
        A = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-1, 1) - rng.uniform(-0.5, 3) * np.eye(n)
        R = _psd(rng, n, int(rng.integers(1, n + 1)), 10.0 ** rng.uniform(-2, 0))
        Q = _psd(rng, n, int(rng.integers(1, n + 1)), 10.0 ** rng.uniform(-2, 1))
        c = are_necessary_conditions(A, R, Q)
        for which in ("stabilizing", "antistabilizing"):
            try:
                P = solve_are(A, R, Q, solution=which)
            except NumericalError:
                continue
            w = np.linalg.eigvalsh(P)
            if w[0] < -1e-10 * np.max(np.abs(w)):
                continue  # indefinite solution: Theorem 6.10 says nothing
            assert c.hold, "a p.s.d. solution exists, so (6.96) must hold"
            b = are_trace_bounds(A, R, Q)
            tr = float(np.trace(P))
            assert b.lower * (1 - RTOL) <= tr <= b.upper * (1 + RTOL), (which, b, tr)
            checked += 1
    assert checked > 100


def test_no_psd_solution_found_when_necessary_conditions_fail() -> None:
    """Contrapositive of Corollary 6.2 on random data with large Q: failing (6.96) => no p.s.d. solution."""
    rng = np.random.default_rng(96)
    failing = 0
    for _ in range(100):
        n = int(rng.integers(2, 8))
        A = rng.standard_normal((n, n)) - np.eye(n)
        R = _spd(rng, n, 1.0)
        Q = _spd(rng, n, 1.0) * 10.0 ** rng.uniform(-1, 2)
        c = are_necessary_conditions(A, R, Q)
        if c.hold:
            continue
        failing += 1
        with pytest.raises(AssumptionError, match=r"\(6\.96[ab]\)"):
            are_trace_bounds(A, R, Q)
        for which in ("stabilizing", "antistabilizing"):
            try:
                P = solve_are(A, R, Q, solution=which)
            except NumericalError:
                continue
            assert np.linalg.eigvalsh(P)[0] < 0
    assert failing > 20


def test_scalar_case_is_exact_at_both_ends() -> None:
    """n = 1: the two roots p = (−a ± √(a² − rq))/r are the two bounds."""
    rng = np.random.default_rng(1)
    for _ in range(50):
        a = -(10.0 ** rng.uniform(-2, 2))
        r = 10.0 ** rng.uniform(-2, 2)
        q = rng.uniform(0, 1) * a * a / r
        b = are_trace_bounds([[a]], [[r]], [[q]])
        for which, end in (("stabilizing", b.lower), ("antistabilizing", b.upper)):
            p = float(solve_are([[a]], [[r]], [[q]], solution=which)[0, 0])
            assert p == pytest.approx(end, rel=1e-9)
            assert 2 * a * end + r * end * end + q == pytest.approx(0.0, abs=1e-9 * (a * a / r))


def test_example_6_1_equal_diagonal_attains_both_ends() -> None:
    """Example 6.1 with a₁ = a₂ = a: the solutions pI of (6.103) attain (6.89a) and its lower root."""
    for a, eps in ((-1.0, 0.5), (-3.0, 1.0), (-0.2, 0.039)):
        A, R, Q = a * np.eye(2), np.eye(2), eps * np.eye(2)
        b = are_trace_bounds(A, R, Q)
        p_plus, p_minus = -a + math.sqrt(a * a - eps), -a - math.sqrt(a * a - eps)
        assert b.upper == pytest.approx(2 * p_plus, rel=1e-12)
        assert b.lower == pytest.approx(2 * p_minus, rel=1e-12)
        anti = solve_are(A, R, Q, solution="antistabilizing")
        stab = solve_are(A, R, Q, solution="stabilizing")
        assert np.trace(anti) == pytest.approx(2 * p_plus, rel=1e-9)
        assert np.trace(stab) == pytest.approx(2 * p_minus, rel=1e-9)
        # (6.104): p₂ arbitrary with a² − ε − p₂² >= 0 gives more p.d. solutions, all inside the bounds
        for p2 in np.linspace(0, math.sqrt(a * a - eps), 5):
            s = math.sqrt(max(a * a - eps - p2 * p2, 0.0))
            P = np.array([[-a + s, p2], [p2, -a - s]])
            assert are_residual(A, R, Q, P) < 1e-12
            assert b.lower * (1 - RTOL) <= np.trace(P) <= b.upper * (1 + RTOL)


def test_example_6_1_conditions_6_107() -> None:
    """(6.96) for Example 6.1 reads ε < a_min², a_min < 0 (6.107), a_min = min(a₁, a₂)."""
    for a1, a2, eps, expected in ((-1, -2, 0.5, True), (-1, -2, 5.0, False), (1, -2, 0.5, True), (1, 2, 0.5, False)):
        c = are_necessary_conditions(np.diag([a1, a2]), np.eye(2), eps * np.eye(2))
        assert c.printed_6_96a == (eps - min(a1, a2) ** 2 < 0)
        assert c.hold == expected


def test_printed_6_89b_is_false_and_is_a_lower_bound() -> None:
    """Erratum: R = 0, A = diag(−1, −10), Q = I: tr(P) = 0.55 > −tr(Q)/(2μ_m(A)) = 0.1."""
    A, R, Q = np.diag([-1.0, -10.0]), np.zeros((2, 2)), np.eye(2)
    P = solve_are(A, R, Q)
    tr = float(np.trace(P))
    printed_upper = -np.trace(Q) / (2 * mu_min(A))
    assert printed_upper == pytest.approx(0.1)
    assert tr == pytest.approx(0.55, rel=1e-10)
    assert tr > printed_upper
    b = are_trace_bounds(A, R, Q)
    assert b.lower == pytest.approx(0.1) and b.upper == math.inf


def test_lower_bound_with_singular_r_is_attained() -> None:
    """λ_min(R) = 0: lower end −tr(Q)/(2μ_m) is attained by symmetric A, R on the slow mode, Q on the fast mode."""
    A = np.diag([-4.0, -1.0])
    R = np.diag([0.0, 1.0])
    Q = np.diag([2.0, 0.0])
    P = solve_are(A, R, Q)
    b = are_trace_bounds(A, R, Q)
    assert np.trace(P) == pytest.approx(b.lower, rel=1e-10)
    assert b.lower == pytest.approx(0.25)


def test_printed_strict_6_96a_fails_at_equality() -> None:
    """Erratum: n = 1, A = −1, R = 1, Q = 1 has P = 1 ≥ 0 but λ_min(R)tr(Q) − nμ_m² = 0 is not < 0."""
    A, R, Q = [[-1.0]], [[1.0]], [[1.0]]
    P = np.array([[1.0]])
    assert are_residual(np.array(A), np.array(R), np.array(Q), P) == 0.0
    c = are_necessary_conditions(A, R, Q)
    assert c.lhs_6_96a == 0.0
    assert not c.printed_6_96a
    assert c.corrected_6_96a and c.hold
    b = are_trace_bounds(A, R, Q)
    assert b.lower == pytest.approx(1.0) and b.upper == pytest.approx(1.0)


def test_printed_6_96b_fails_for_zero_q() -> None:
    """Erratum: Q = 0 has the solution P = 0 ≥ 0 for every A, also with μ_m(A) > 0."""
    A, R, Q = np.eye(2), np.eye(2), np.zeros((2, 2))
    assert are_residual(A, R, Q, np.zeros((2, 2))) == 0.0
    c = are_necessary_conditions(A, R, Q)
    assert not c.printed_6_96b and c.corrected_6_96b
    b = are_trace_bounds(A, R, Q)
    assert (b.lower, b.upper) == (0.0, 0.0)


def test_violated_conditions_raise_with_numbers() -> None:
    with pytest.raises(AssumptionError, match=r"\(6\.96a\) violated: .* = 1·4 − 2·\(-1\)² = 2 > 0") as exc:
        check_are_necessary_conditions(-np.eye(2), np.eye(2), 2 * np.eye(2))
    assert exc.value.values["lhs"] == pytest.approx(2.0)
    with pytest.raises(AssumptionError, match=r"\(6\.96b\) violated: μ_m\(A\) = .* = 0\.5 >= 0 with tr\(Q\) = 2"):
        are_trace_bounds(0.5 * np.eye(2), np.zeros((2, 2)), np.eye(2))


def test_hypotheses_on_r_and_q() -> None:
    A = -np.eye(2)
    with pytest.raises(AssumptionError, match=r"Theorem 6\.10 \(R = Rᵀ ≥ 0\).*λ_min\(R\) = -1"):
        are_trace_bounds(A, np.diag([1.0, -1.0]), np.eye(2))
    with pytest.raises(AssumptionError, match=r"Theorem 6\.10 \(Q = Qᵀ ≥ 0\).*symmetric"):
        are_trace_bounds(A, np.eye(2), np.array([[1.0, 0.5], [0.0, 1.0]]))
    with pytest.raises(ValidationError, match=r"R must be 2x2"):
        are_trace_bounds(A, np.eye(3), np.eye(2))
    with pytest.raises(ValidationError, match=r"non-finite"):
        are_necessary_conditions(A, np.eye(2), np.full((2, 2), np.inf))
