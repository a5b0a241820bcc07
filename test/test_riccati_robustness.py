"""solve_are on hard data: the CAREX collection against scipy, badly scaled problems, refinement, refusals."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from lipschitz_ctl.bench import data_module
from lipschitz_ctl.design.riccati import (
    EPS,
    are_residual,
    newton_refine,
    solve_are,
    solve_are_details,
    symplectic_scaling,
)
from lipschitz_ctl.errors import NumericalError

carex = data_module("carex_cases")


def test_carex_solves_every_case_scipy_solves_and_at_least_as_many() -> None:
    """CAREX through solve_are(A, −G, Q) vs scipy in the same run; judged by residual, not stored digits."""
    target = carex.RESIDUAL_TARGET
    ours, theirs = set(), set()
    for c in carex.cases():
        G = c.G()
        try:
            X = sla.solve_continuous_are(c.A, c.B, c.Q, c.R)
        except np.linalg.LinAlgError:
            pass
        else:
            if carex.relative_residual(c.A, G, c.Q, X) < target:
                theirs.add(c.index)
        try:
            sol = solve_are_details(c.A, -G, c.Q)
        except NumericalError:
            continue
        assert np.array_equal(sol.P, sol.P.T)
        assert np.max(np.linalg.eigvals(c.A - G @ sol.P).real) < 0, c.index  # stabilizing
        if carex.relative_residual(c.A, G, c.Q, sol.P) < target:
            ours.add(c.index)
    assert theirs - ours == set(), f"scipy solves {sorted(theirs - ours)}, we do not"
    assert len(ours) >= len(theirs)
    assert len(ours) >= 19, sorted(set(range(20)) - ours)


def test_carex_data_is_scipys() -> None:
    """Shapes of the CAREX cases as in the collection (n of each case), G symmetric."""
    sizes = [c.n for c in carex.cases()]
    assert sizes == [2, 2, 4, 8, 9, 30, 2, 2, 2, 2, 2, 3, 4, 4, 39, 64, 21, 100, 60, 421]
    assert [c.carex for c in carex.cases()] == list(range(1, 21))


def test_carex_11_exact_double_eigenvalues_on_the_axis() -> None:
    """CAREX 11: H's characteristic polynomial is (λ² + 1)², so the solution is stabilizing only to working
    precision; it is returned (as scipy does) with an axis distance that says so, and a caller's margin refuses."""
    c = carex.cases()[10]
    G = c.G()
    sol = solve_are_details(c.A, -G, c.Q)
    assert carex.relative_residual(c.A, G, c.Q, sol.P) < 1e-14
    assert sol.axis_distance < np.sqrt(EPS)
    with pytest.raises(NumericalError, match=r"not hyperbolic to the requested margin.*\|Re λ\|/\|\|H\|\| = "):
        solve_are_details(c.A, -G, c.Q, hyperbolic_rtol=1e-6)


def test_carex_12_is_refined_by_newton() -> None:
    """CAREX 12 (case 11): the Schur solution's residual is far from working precision; Newton fixes it."""
    c = carex.cases()[11]
    G = c.G()
    sol = solve_are_details(c.A, -G, c.Q)
    assert sol.schur_residual > 1e-8
    assert 1 <= sol.refinement_steps <= 6
    assert carex.relative_residual(c.A, G, c.Q, sol.P) < 1e-14


def _random_case(rng: np.random.Generator, n: int, kind: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A = rng.standard_normal((n, n))
    if kind == "care":  # R = −BBᵀ
        B = rng.standard_normal((n, max(1, n // 2)))
        F = rng.standard_normal((n, n))
        return A, -B @ B.T, F @ F.T + 0.1 * np.eye(n)
    if kind == "indefinite":  # R = γ⁻²B₁B₁ᵀ − B₂B₂ᵀ, indefinite (an H∞-type ARE)
        B1 = rng.standard_normal((n, max(1, n // 3)))
        B2 = rng.standard_normal((n, max(1, n // 3)))
        F = rng.standard_normal((n, n))
        return A, 0.01 * B1 @ B1.T - B2 @ B2.T, F @ F.T + 0.1 * np.eye(n)
    # Lemma 2.1's setting: A Hurwitz, R >= 0, Q > 0
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
    G = rng.standard_normal((n, n)) * 0.1
    F = rng.standard_normal((n, n)) * 0.1
    return A, G @ G.T, F @ F.T + 0.01 * np.eye(n)


def _residual_of_scaled(t: np.ndarray, As: np.ndarray, Rs: np.ndarray, Qs: np.ndarray, Ps: np.ndarray) -> float:
    """Relative residual of the scaled equation, measured in the original coordinates.

    With T = diag(t): A = T As T⁻¹, R = T Rs T, Q = T⁻¹ Qs T⁻¹, P = T⁻¹ Ps T⁻¹ and F(P) = T⁻¹ F_s(Ps) T⁻¹, so
    this is the residual the original problem's metric gives the scaled solve (without the rounding of
    the scaled data, which is the scaled problem's own).
    """
    tt = np.outer(t, t)
    F = (As.T @ Ps + Ps @ As + Ps @ Rs @ Ps + Qs) / tt
    P, A, R, Q = Ps / tt, As * (t[:, None] / t[None, :]), Rs * tt, Qs / tt
    nP = np.linalg.norm(P)
    return float(np.linalg.norm(F) / (2 * np.linalg.norm(A) * nP + np.linalg.norm(R) * nP**2 + np.linalg.norm(Q)))


@pytest.mark.parametrize(
    ("kind", "solution"),
    [("care", "stabilizing"), ("chapter2", "antistabilizing"), ("chapter2", "stabilizing"),
     ("indefinite", "stabilizing"), ("indefinite", "antistabilizing")],
)
def test_badly_scaled_problems_are_solved_like_their_originals(kind: str, solution: str) -> None:
    """Diagonal similarity T = diag(t), t spanning 1e-6..1e6: (T⁻¹AT, T⁻¹RT⁻¹, TQT) has the solution TPT.

    Solving the scaled problem must give the same relative residual as solving the original: both at
    working precision, n·eps (the level where the solver stops refining; a factor 4 covers the rounding of
    evaluating the residual itself).
    """
    rng = np.random.default_rng({"care": 1, "chapter2": 2, "indefinite": 3}[kind] * 10 + len(solution))
    solved = 0
    for _ in range(12):
        n = int(rng.integers(3, 10))
        A, R, Q = _random_case(rng, n, kind)
        try:
            ref = solve_are_details(A, R, Q, solution=solution)  # type: ignore[arg-type]
        except NumericalError:
            continue  # the original has no such solution: nothing to compare
        t = 10.0 ** rng.permutation(np.linspace(-6.0, 6.0, n))
        As, Rs, Qs = A * (t[None, :] / t[:, None]), R / np.outer(t, t), Q * np.outer(t, t)
        sol = solve_are_details(As, Rs, Qs, solution=solution)  # type: ignore[arg-type]
        scaled = _residual_of_scaled(t, As, Rs, Qs, sol.P)
        assert scaled <= 4 * max(ref.residual, n * EPS), (n, scaled, ref.residual)
        # the same solution: TPT mapped back agrees with P to the problem's conditioning (loosely 1e-8 here)
        back = sol.P / np.outer(t, t)
        assert np.linalg.norm(back - ref.P) <= 1e-8 * np.linalg.norm(ref.P)
        cl = np.linalg.eigvals(As + Rs @ sol.P).real
        assert np.all(cl < 0) if solution == "stabilizing" else np.all(cl > 0)
        solved += 1
    assert solved >= 8


def test_balancing_undoes_a_power_of_two_scaling() -> None:
    """D from symplectic_scaling absorbs a diagonal power-of-2 similarity: the balanced data are the same."""
    rng = np.random.default_rng(4)
    A, R, Q = _random_case(rng, 6, "care")
    t = 2.0 ** np.array([-20, 13, 0, 20, -7, 5])
    As, Rs, Qs = A * (t[None, :] / t[:, None]), R / np.outer(t, t), Q * np.outer(t, t)
    d, ds = symplectic_scaling(A, R, Q), symplectic_scaling(As, Rs, Qs)
    # balanced A's of both: D A D⁻¹ vs Ds As Ds⁻¹ = (Ds T⁻¹) A (Ds T⁻¹)⁻¹; their magnitudes match within 2^2
    ratio = (ds / t) / d
    assert np.ptp(np.log2(ratio)) <= 2


def test_newton_refine_converges_quadratically_with_indefinite_R() -> None:
    """Newton for (2.4) with indefinite R from a perturbed solution: residual to working precision quickly."""
    rng = np.random.default_rng(5)
    A, R, Q = _random_case(rng, 8, "indefinite")
    assert np.linalg.eigvalsh(R)[0] < 0 < np.linalg.eigvalsh(R)[-1]
    for solution in ("stabilizing", "antistabilizing"):
        P = solve_are(A, R, Q, solution=solution)  # type: ignore[arg-type]
        E = rng.standard_normal(P.shape)
        P0 = P + 1e-4 * np.linalg.norm(P) * (E + E.T) / 2
        r0 = are_residual(A, R, Q, P0)
        P1, r1, steps = newton_refine(A, R, Q, P0)
        assert r0 > 1e-6 and r1 <= 8 * EPS and 2 <= steps <= 5
        assert np.linalg.norm(P1 - P) <= 1e-10 * np.linalg.norm(P)


def test_refusal_names_a_singular_subspace() -> None:
    """A = diag(1, −1), B = e₂: the unstable mode is not stabilizable; H is hyperbolic but X₁ is singular."""
    A = np.diag([1.0, -1.0])
    G = np.diag([0.0, 1.0])
    Q = np.diag([0.0, 1.0])
    with pytest.raises(NumericalError, match=r"not a graph \(cond\(X1\) = .* X1 is numerically singular"):
        solve_are(A, -G, Q)


def test_refusal_counts_eigenvalues_on_the_axis() -> None:
    """Eigenvalues ±i (scalar A = 0, R = 1, Q = 1) and a hyperbolic block: the count is off, the message says so."""
    A = np.diag([0.0, -1.0])
    R = np.diag([1.0, 0.5])
    Q = np.diag([1.0, 1.0])
    with pytest.raises(NumericalError, match=r"not hyperbolic: [13] of its 2n = 4 eigenvalues lie in the open left"):
        solve_are(A, R, Q)
