"""Riccati and Lyapunov equations in the thesis's sign convention.

The thesis writes the algebraic Riccati equation as (2.4)

    AᵀP + PA + PRP + Q = 0,    R = Rᵀ, Q = Qᵀ,

with Hamiltonian (2.5) ``H = [[A, R], [-Q, -Aᵀ]]``. The standard control
CARE ``AᵀX + XA − XBR⁻¹BᵀX + Q = 0`` is the case ``R ← −BR⁻¹Bᵀ``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import NumericalError, ValidationError
from ..validation import as_square, as_symmetric, symmetrize


def _sla() -> Any:
    """``scipy.linalg``, imported on first use (it costs ~0.2-0.4 s of imports, e.g. in a replay that only
    looks the scenario up)."""
    import scipy.linalg

    return scipy.linalg

FloatArray = NDArray[np.float64]


def hamiltonian(A: FloatArray, R: FloatArray, Q: FloatArray) -> FloatArray:
    """The Hamiltonian matrix (2.5) ``[[A, R], [-Q, -Aᵀ]]`` of the ARE (2.4)."""
    return np.block([[A, R], [-Q, -A.T]])


def imaginary_axis_distance(H: FloatArray) -> float:
    """Smallest ``|Re λ|`` over the eigenvalues of ``H``."""
    return float(np.min(np.abs(np.linalg.eigvals(H).real)))


def is_hyperbolic(H: FloatArray, *, rtol: float = 1e-9) -> bool:
    """Whether ``H`` has no eigenvalue on the imaginary axis.

    An eigenvalue counts as on the axis when ``|Re λ| <= rtol * ||H_b||_1``,
    ``H_b`` the balanced H (LAPACK xGEBAL, scaling only): a tolerance relative
    to the data that does not change when the problem is rescaled by a
    diagonal similarity (eigenvalues are computed to about ``eps * ||H_b||``).
    """
    Hs = as_square("H", H)
    Hb = _sla().matrix_balance(Hs, permute=False)[0]
    return imaginary_axis_distance(Hs) > rtol * float(np.linalg.norm(Hb, 1))


def are_residual(A: FloatArray, R: FloatArray, Q: FloatArray, P: FloatArray) -> float:
    """Relative residual ``||AᵀP + PA + PRP + Q||_F / (2||A||·||P|| + ||R||·||P||² + ||Q||)`` of (2.4)."""
    return _relative_residual(A, R, Q, P)[0]


def solve_lyapunov(A: FloatArray, Q: FloatArray) -> FloatArray:
    """Solve the Lyapunov equation ``AᵀP + PA + Q = 0`` (thesis sign, cf. (4.39), (6.50)).

    Uses :func:`scipy.linalg.solve_continuous_lyapunov` (Bartels-Stewart); the
    result is symmetrized when ``Q`` is symmetric.

    Raises
    ------
    ValidationError
        Shapes or non-finite entries.
    NumericalError
        If ``A`` and ``-Aᵀ`` share an eigenvalue (singular equation) or the
        relative residual exceeds ``1e-8``.
    """
    A = as_square("A", A)
    Q = as_square("Q", Q, n=A.shape[0])
    eig = np.linalg.eigvals(A)
    gap = float(np.min(np.abs(eig[:, None] + eig[None, :])))
    scale = max(1.0, float(np.linalg.norm(A, 2)))
    if gap <= 1e-12 * scale:
        raise NumericalError(
            f"Lyapunov equation is singular: A has eigenvalues λi + λj = 0 (min |λi + λj| = {gap:.3g})"
        )
    P = _sla().solve_continuous_lyapunov(A.T, -Q)
    if np.allclose(Q, Q.T, rtol=0, atol=1e-12 * max(1.0, float(np.linalg.norm(Q)))):
        P = symmetrize(P)
    res = float(np.linalg.norm(A.T @ P + P @ A + Q))
    rel = res / max(2 * float(np.linalg.norm(A)) * float(np.linalg.norm(P)) + float(np.linalg.norm(Q)), 1e-300)
    if rel > 1e-8:
        raise NumericalError(f"Lyapunov solve inaccurate: relative residual {rel:.3g} > 1e-8")
    return np.asarray(P, dtype=float)


Solution = Literal["stabilizing", "antistabilizing"]

EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class AreSolution:
    """A solution of the ARE (2.4) with its diagnostics.

    Attributes
    ----------
    P
        The symmetric solution.
    solution
        ``"stabilizing"`` (A + RP Hurwitz) or ``"antistabilizing"`` (A + RP anti-Hurwitz).
    residual
        Relative residual (see :func:`are_residual`) of the returned P.
    closed_loop_eigenvalues
        Eigenvalues of A + RP.
    axis_distance
        min ``|Re λ|`` over the eigenvalues of the balanced Hamiltonian (2.5), relative
        to its 1-norm: how hyperbolic H is, independent of the problem's scaling.
        Below about √eps ≈ 1.5e-8 the solution is stabilizing (anti-stabilizing)
        only to working precision: H is within rounding of a Hamiltonian with
        eigenvalues on the imaginary axis (e.g. CAREX 11, whose exact H has
        double eigenvalues ±i).
    subspace_condition
        Condition number of X₁ in P = X₂X₁⁻¹ (balanced coordinates).
    schur_residual
        Relative residual of the Schur solution before refinement.
    refinement_steps
        Newton steps taken (0 when the Schur solution was at working precision).
    scaling
        The diagonal D (powers of 2) of the symplectic balancing: P = D P_b D.
    """

    P: FloatArray
    solution: str
    residual: float
    closed_loop_eigenvalues: NDArray[np.complex128]
    axis_distance: float
    subspace_condition: float
    schur_residual: float = float("nan")
    refinement_steps: int = 0
    scaling: FloatArray | None = None


def symplectic_scaling(A: FloatArray, R: FloatArray, Q: FloatArray) -> FloatArray:
    """Diagonal D (powers of 2) such that diag(D, D⁻¹) balances the Hamiltonian (2.5).

    The similarity S = diag(D, D⁻¹) is symplectic, so SHS⁻¹ is again a
    Hamiltonian, of the ARE with data (DAD⁻¹, DRD, D⁻¹QD⁻¹) whose solution is
    D⁻¹PD⁻¹ (see :func:`solve_are_details`). As in scipy's
    ``solve_continuous_are(balanced=True)`` (after Benner, "Symplectic balancing
    of Hamiltonian matrices", SIAM J. Sci. Comput. 22(5), 2001): LAPACK's
    xGEBAL balances ``|H|`` with its diagonal removed (the diagonal does not change
    under a diagonal similarity) as T⁻¹|H|T, T = diag(t), and the 2n scalings are
    projected on the symplectic form, dᵢ = 2^round(log₂(t_{n+i}/tᵢ)/2) (S ≈ T⁻¹
    in the geometric mean of both halves). The projection is
    repeated on the scaled matrix until it no longer changes (at most 8 rounds),
    since one round of a non-structured balancing followed by a projection can
    leave the result unbalanced.
    """
    n = A.shape[0]
    log_d = np.zeros(n)
    for _ in range(8):
        d = 2.0**log_d
        M = np.abs(hamiltonian(A * (d[:, None] / d[None, :]), R * np.outer(d, d), Q / np.outer(d, d)))
        np.fill_diagonal(M, 0.0)
        _, (t, _) = _sla().matrix_balance(M, permute=False, separate=True)
        step = np.round((np.log2(t[:n]) - np.log2(t[n:])) / 2)
        if not np.any(step):
            break
        log_d -= step
    return np.asarray(2.0**log_d, dtype=float)


def quasi_triangular_eigenvalues(T: FloatArray) -> NDArray[np.complex128]:
    """Eigenvalues of a real quasi-triangular (real Schur) matrix from its 1×1 and 2×2 diagonal blocks."""
    m = T.shape[0]
    out = np.empty(m, dtype=complex)
    i = 0
    while i < m:
        if i + 1 < m and T[i + 1, i] != 0.0:
            a, b, c, d = T[i, i], T[i, i + 1], T[i + 1, i], T[i + 1, i + 1]
            mid = (a + d) / 2
            root = np.sqrt(complex(((a - d) / 2) ** 2 + b * c))
            out[i], out[i + 1] = mid + root, mid - root
            i += 2
        else:
            out[i] = T[i, i]
            i += 1
    return out


def _relative_residual(A: FloatArray, R: FloatArray, Q: FloatArray, P: FloatArray) -> tuple[float, FloatArray]:
    res = A.T @ P + P @ A + P @ R @ P + Q
    nP = float(np.linalg.norm(P))
    scale = 2 * float(np.linalg.norm(A)) * nP + float(np.linalg.norm(R)) * nP**2 + float(np.linalg.norm(Q))
    return float(np.linalg.norm(res)) / max(scale, np.finfo(float).tiny), res


def _line_search(F: FloatArray, V: FloatArray) -> float:
    """argmin over t ∈ [0, 2] of ‖(1 − t)F + t²V‖_F (Benner & Byers' exact line search for Newton's method)."""
    a, b, c = float(np.sum(F * F)), float(np.sum(F * V)), float(np.sum(V * V))
    # f(t) = a(1-t)² + 2b(1-t)t² + ct⁴;  f'(t)/2 = 2c t³ - 3b t² + (2b + a) t - a
    roots = np.roots([2 * c, -3 * b, 2 * b + a, -a])
    cand = [1.0, 2.0, *(float(r.real) for r in roots if abs(r.imag) <= 1e-12 and 0 < r.real < 2)]
    return min(cand, key=lambda t: a * (1 - t) ** 2 + 2 * b * (1 - t) * t**2 + c * t**4)


def newton_refine(
    A: FloatArray, R: FloatArray, Q: FloatArray, P: FloatArray, *, max_steps: int = 10
) -> tuple[FloatArray, float, int]:
    """Refine a solution of (2.4) by Newton's method with exact line search.

    Newton's method for F(P) = AᵀP + PA + PRP + Q = 0 (Kleinman's iteration
    in the CARE case, written for any symmetric R): solve the Lyapunov
    equation (A + RP)ᵀΔ + Δ(A + RP) = −F(P) and step P ← P + tΔ, t minimizing
    ‖F(P + tΔ)‖_F = ‖(1 − t)F(P) + t²ΔRΔ‖_F (Benner & Byers, IEEE TAC 43(1),
    1998). A + RP stays (anti-)stable near a (anti-)stabilizing solution, so
    the Lyapunov equation is regular. Stops at working precision (relative
    residual ≤ n·eps), when a step no longer halves the residual, or after
    ``max_steps``; the best iterate is returned.

    Returns
    -------
    (P, relative residual, steps taken)
    """
    n = A.shape[0]
    res, F = _relative_residual(A, R, Q, P)
    steps = 0
    while res > n * EPS and steps < max_steps:
        # Near-singular Lyapunov equations (λᵢ + λⱼ ≈ 0 in A + RP) warn and return a poor step; the
        # residual test below rejects it, so the warning says nothing the caller needs.
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            D = _sla().solve_continuous_lyapunov((A + R @ P).T, -F)
        if not np.all(np.isfinite(D)):
            break
        D = symmetrize(D)
        t = _line_search(F, D @ R @ D)
        P_new = symmetrize(P + t * D)
        res_new, F_new = _relative_residual(A, R, Q, P_new)
        if not res_new < res:
            break
        P, F, steps = P_new, F_new, steps + 1
        done = res_new > 0.5 * res
        res = res_new
        if done:
            break
    return P, res, steps


def solve_are_details(
    A: object,
    R: object,
    Q: object,
    *,
    solution: Solution = "stabilizing",
    hyperbolic_rtol: float = 0.0,
    max_condition: float = 1.0 / EPS,
    max_residual: float = 1e-8,
) -> AreSolution:
    """Solve AᵀP + PA + PRP + Q = 0 (2.4) through its Hamiltonian (2.5).

    ``H = [[A, R], [−Q, −Aᵀ]]``; an n-dimensional invariant subspace
    span[X₁; X₂] for the n eigenvalues in the open left (``"stabilizing"``) or
    right (``"antistabilizing"``) half plane gives P = X₂X₁⁻¹ with
    A + RP = X₁ΛX₁⁻¹. Three steps:

    1. **Symplectic balancing** (:func:`symplectic_scaling`): H is replaced by
       the Hamiltonian of (DAD⁻¹, DRD, D⁻¹QD⁻¹), D diagonal with powers of 2
       (exact), so badly scaled data (units, states of different magnitudes)
       is solved as accurately as well-scaled data; P = D P_b D.
    2. **Ordered real Schur form** of the balanced H
       (:func:`scipy.linalg.schur` with ``sort="lhp"``/``"rhp"``). The
       hyperbolicity decision is made there: the number of eigenvalues in the
       requested open half plane must be n. It does not depend on the scaling
       of the problem (the balanced matrix is nearly invariant to diagonal
       similarity scaling, and so are eigenvalue counts).
    3. **Newton refinement** (:func:`newton_refine`) when the Schur solution's
       residual is above working precision.

    The result is accepted when P is symmetric (symmetrized), its relative
    residual is at most ``max_residual`` and A + RP has all its eigenvalues
    in the requested open half plane; the stabilizing (anti-stabilizing)
    solution is unique, so these checks certify it whatever the path. If any
    fails, no such solution exists to working precision and the error says
    which check failed, with its numbers.

    R and Q may be any symmetric matrices (R indefinite included); the
    standard control CARE AᵀX + XA − XBR₀⁻¹BᵀX + Q = 0 is ``R = −BR₀⁻¹Bᵀ``
    here. With R ≥ 0, Q > 0 and A Hurwitz (Lemma 2.1's setting) *both*
    solutions are positive definite, so Lemma 2.1's "unique" does not hold and
    the caller chooses: Chapter 2 prints the anti-stabilizing one, Chapter 3
    the stabilizing one.

    Parameters
    ----------
    A, R, Q
        n×n real matrices, R and Q symmetric.
    solution
        Which solution.
    hyperbolic_rtol
        Also refuse when an eigenvalue of the balanced H has
        ``|Re λ| <= hyperbolic_rtol·||H_b||₁`` (a margin the caller wants). The
        default 0 accepts any separation that yields a solution passing the
        checks; see ``AreSolution.axis_distance``.
    max_condition
        Largest acceptable condition number of X₁ (default 1/eps: X₁
        numerically singular).
    max_residual
        Largest acceptable relative residual (:func:`are_residual`).

    Returns
    -------
    AreSolution

    Raises
    ------
    ValidationError
        Shapes, asymmetric R or Q, NaN/Inf, unknown ``solution``.
    NumericalError
        H not hyperbolic (the message gives the count and the eigenvalue
        closest to the axis), X₁ numerically singular, residual too large
        after refinement, or A + RP not in the requested half plane.
    """
    Am = as_square("A", A)
    n = Am.shape[0]
    Rm = as_symmetric("R", R, n=n)
    Qm = as_symmetric("Q", Q, n=n)
    if solution not in ("stabilizing", "antistabilizing"):
        raise ValidationError(f"solution must be 'stabilizing' or 'antistabilizing', got {solution!r}")
    stabilizing = solution == "stabilizing"
    side = "left" if stabilizing else "right"

    d = symplectic_scaling(Am, Rm, Qm)
    dd = np.outer(d, d)
    Ab, Rb, Qb = Am * (d[:, None] / d[None, :]), Rm * dd, Qm / dd
    Hb = hamiltonian(Ab, Rb, Qb)
    normH = max(float(np.linalg.norm(Hb, 1)), np.finfo(float).tiny)
    try:
        T, Z, sdim = _sla().schur(Hb, output="real", sort="lhp" if stabilizing else "rhp")
    except np.linalg.LinAlgError as exc:  # reordering moved an eigenvalue across the axis (xTRSEN info n+2)
        eig = np.linalg.eigvals(Hb)
        k = int(np.argmin(np.abs(eig.real)))
        raise NumericalError(
            f"Hamiltonian (2.5) is not hyperbolic to working precision: eigenvalue {complex(eig[k]):.6g} has "
            f"|Re λ|/||H|| = {abs(eig[k].real) / normH:.3g} (H balanced) and changes half plane under the "
            f"rounding of the ordered Schur form ({exc}); the ARE has no {solution} solution"
        ) from exc
    eig = quasi_triangular_eigenvalues(T)
    k = int(np.argmin(np.abs(eig.real)))
    dist = float(abs(eig[k].real)) / normH
    closest = f"eigenvalue {complex(eig[k]):.6g} has |Re λ|/||H|| = {dist:.3g} (H balanced)"
    if sdim != n:
        raise NumericalError(
            f"Hamiltonian (2.5) is not hyperbolic: {sdim} of its 2n = {2 * n} eigenvalues lie in the open {side} "
            f"half plane, expected n = {n}; {closest}; the ARE has no {solution} solution"
        )
    if dist <= hyperbolic_rtol:
        raise NumericalError(
            f"Hamiltonian (2.5) is not hyperbolic to the requested margin: {closest} <= {hyperbolic_rtol:.1g}; "
            f"the ARE has no {solution} solution with that margin"
        )
    X1, X2 = Z[:n, :n], Z[n:, :n]
    cond = float(np.linalg.cond(X1))
    if not np.isfinite(cond) or cond > max_condition:
        raise NumericalError(
            f"ARE (2.4): the {solution} invariant subspace is not a graph (cond(X1) = {cond:.3g} > "
            f"{max_condition:.3g}: X1 is numerically singular); no {solution} solution to working precision"
        )
    Pb = symmetrize(np.linalg.solve(X1.T, X2.T).T)
    Pb, schur_res, steps = _refine_if_needed(Ab, Rb, Qb, Pb)
    P = symmetrize(Pb * dd)
    cl = np.asarray(np.linalg.eigvals(Ab + Rb @ Pb), dtype=complex)
    worst = float(np.max(cl.real)) if stabilizing else float(np.min(cl.real))
    if (worst >= 0) if stabilizing else (worst <= 0):
        raise NumericalError(
            f"ARE (2.4): the computed solution is not {solution}: {'max' if stabilizing else 'min'} Re λ(A + RP) "
            f"= {worst:.3g} (the {side} half plane was requested); {closest}; no {solution} solution to working "
            "precision"
        )
    res = are_residual(Am, Rm, Qm, P)
    if res > max_residual:
        raise NumericalError(
            f"ARE (2.4) solution inaccurate: relative residual {res:.3g} > {max_residual:.1g} after {steps} "
            f"Newton step(s) (Schur solution: {schur_res:.3g}); {closest}"
        )
    return AreSolution(
        P=P,
        solution=solution,
        residual=res,
        closed_loop_eigenvalues=cl,
        axis_distance=dist,
        subspace_condition=cond,
        schur_residual=schur_res,
        refinement_steps=steps,
        scaling=d,
    )


def _refine_if_needed(A: FloatArray, R: FloatArray, Q: FloatArray, P: FloatArray) -> tuple[FloatArray, float, int]:
    """Newton refinement of the Schur solution when its residual is above working precision (n·eps)."""
    res, _ = _relative_residual(A, R, Q, P)
    if res <= A.shape[0] * EPS:
        return P, res, 0
    P_new, _, steps = newton_refine(A, R, Q, P)
    return P_new, res, steps


def solve_are(A: object, R: object, Q: object, *, solution: Solution = "stabilizing") -> FloatArray:
    """Solve AᵀP + PA + PRP + Q = 0 (2.4); see :func:`solve_are_details`.

    Returns the symmetric solution P with A + RP Hurwitz (``"stabilizing"``)
    or anti-Hurwitz (``"antistabilizing"``).
    """
    return solve_are_details(A, R, Q, solution=solution).P
