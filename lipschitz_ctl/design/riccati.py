"""Riccati and Lyapunov equations in the thesis's sign convention.

The thesis writes the algebraic Riccati equation as (2.4)

    AᵀP + PA + PRP + Q = 0,    R = Rᵀ, Q = Qᵀ,

with Hamiltonian (2.5) ``H = [[A, R], [-Q, -Aᵀ]]``. The standard control
CARE ``AᵀX + XA − XBR⁻¹BᵀX + Q = 0`` is the case ``R ← −BR⁻¹Bᵀ``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from ..errors import NumericalError, ValidationError
from ..validation import as_square, as_symmetric, symmetrize

FloatArray = NDArray[np.float64]


def hamiltonian(A: FloatArray, R: FloatArray, Q: FloatArray) -> FloatArray:
    """The Hamiltonian matrix (2.5) ``[[A, R], [-Q, -Aᵀ]]`` of the ARE (2.4)."""
    return np.block([[A, R], [-Q, -A.T]])


def imaginary_axis_distance(H: FloatArray) -> float:
    """Smallest ``|Re λ|`` over the eigenvalues of ``H``."""
    return float(np.min(np.abs(np.linalg.eigvals(H).real)))


def is_hyperbolic(H: FloatArray, *, rtol: float = 1e-9) -> bool:
    """Whether ``H`` has no eigenvalue on the imaginary axis.

    An eigenvalue counts as on the axis when ``|Re λ| <= rtol * max(1, ||H||_2)``
    (a tolerance relative to the data, as eigenvalues are computed to
    ``eps * ||H||`` accuracy at best).
    """
    Hs = as_square("H", H)
    scale = max(1.0, float(np.linalg.norm(Hs, 2)))
    return imaginary_axis_distance(Hs) > rtol * scale


def are_residual(A: FloatArray, R: FloatArray, Q: FloatArray, P: FloatArray) -> float:
    """Relative residual ``||AᵀP + PA + PRP + Q||_F / (2||A||·||P|| + ||R||·||P||² + ||Q||)`` of (2.4)."""
    res = A.T @ P + P @ A + P @ R @ P + Q
    nP = float(np.linalg.norm(P))
    scale = 2 * float(np.linalg.norm(A)) * nP + float(np.linalg.norm(R)) * nP**2 + float(np.linalg.norm(Q))
    return float(np.linalg.norm(res)) / max(scale, np.finfo(float).tiny)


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
    P = sla.solve_continuous_lyapunov(A.T, -Q)
    if np.allclose(Q, Q.T, rtol=0, atol=1e-12 * max(1.0, float(np.linalg.norm(Q)))):
        P = symmetrize(P)
    res = float(np.linalg.norm(A.T @ P + P @ A + Q))
    rel = res / max(2 * float(np.linalg.norm(A)) * float(np.linalg.norm(P)) + float(np.linalg.norm(Q)), 1e-300)
    if rel > 1e-8:
        raise NumericalError(f"Lyapunov solve inaccurate: relative residual {rel:.3g} > 1e-8")
    return np.asarray(P, dtype=float)


Solution = Literal["stabilizing", "antistabilizing"]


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
        Relative residual (see :func:`are_residual`).
    closed_loop_eigenvalues
        Eigenvalues of A + RP.
    axis_distance
        min |Re λ(H)| relative to ||H||_2: how hyperbolic the Hamiltonian (2.5) is.
    subspace_condition
        Condition number of X₁ in P = X₂X₁⁻¹.
    """

    P: FloatArray
    solution: str
    residual: float
    closed_loop_eigenvalues: NDArray[np.complex128]
    axis_distance: float
    subspace_condition: float


def solve_are_details(
    A: object,
    R: object,
    Q: object,
    *,
    solution: Solution = "stabilizing",
    hyperbolic_rtol: float = 1e-9,
    max_condition: float = 1e12,
    max_residual: float = 1e-8,
) -> AreSolution:
    """Solve AᵀP + PA + PRP + Q = 0 (2.4) through its Hamiltonian (2.5).

    ``H = [[A, R], [−Q, −Aᵀ]]``; an n-dimensional invariant subspace
    span[X₁; X₂] for the n eigenvalues in the open left (``"stabilizing"``) or
    right (``"antistabilizing"``) half plane gives P = X₂X₁⁻¹ with
    A + RP = X₁ΛX₁⁻¹. The subspace comes from an ordered real Schur form
    (:func:`scipy.linalg.schur` with ``sort="lhp"``/``"rhp"``).

    R and Q may be any symmetric matrices; the standard control CARE
    AᵀX + XA − XBR₀⁻¹BᵀX + Q = 0 is ``R = −BR₀⁻¹Bᵀ`` here. With R ≥ 0,
    Q > 0 and A Hurwitz (Lemma 2.1's setting) *both* solutions are positive
    definite, so Lemma 2.1's "unique" does not hold and the caller chooses:
    Chapter 2 prints the anti-stabilizing one, Chapter 3 the stabilizing one.

    Parameters
    ----------
    A, R, Q
        n×n real matrices, R and Q symmetric.
    solution
        Which solution.
    hyperbolic_rtol
        An eigenvalue of H with ``|Re λ| <= hyperbolic_rtol·||H||₂`` counts as
        on the imaginary axis.
    max_condition
        Largest acceptable condition number of X₁.
    max_residual
        Largest acceptable relative residual.

    Returns
    -------
    AreSolution

    Raises
    ------
    ValidationError
        Shapes, asymmetric R or Q, NaN/Inf, unknown ``solution``.
    NumericalError
        H not hyperbolic (the message gives the eigenvalue closest to the
        axis), X₁ singular or ill-conditioned, or residual too large.
    """
    Am = as_square("A", A)
    n = Am.shape[0]
    Rm = as_symmetric("R", R, n=n)
    Qm = as_symmetric("Q", Q, n=n)
    if solution not in ("stabilizing", "antistabilizing"):
        raise ValidationError(f"solution must be 'stabilizing' or 'antistabilizing', got {solution!r}")
    H = hamiltonian(Am, Rm, Qm)
    normH = float(np.linalg.norm(H, 2))
    eig = np.linalg.eigvals(H)
    k = int(np.argmin(np.abs(eig.real)))
    dist = float(abs(eig[k].real)) / max(normH, 1.0)
    if dist <= hyperbolic_rtol:
        raise NumericalError(
            f"Hamiltonian (2.5) is not hyperbolic: eigenvalue {complex(eig[k]):.6g} has |Re λ|/||H|| = "
            f"{dist:.3g} <= {hyperbolic_rtol:.1g}; the ARE has no {solution} solution"
        )
    _T, Z, sdim = sla.schur(H, output="real", sort="lhp" if solution == "stabilizing" else "rhp")
    if sdim != n:
        raise NumericalError(
            f"Hamiltonian (2.5) has {sdim} eigenvalues in the {'left' if solution == 'stabilizing' else 'right'} "
            f"half plane, expected n = {n} (H is not Hamiltonian-symmetric: check that R and Q are symmetric)"
        )
    X1, X2 = Z[:n, :n], Z[n:, :n]
    cond = float(np.linalg.cond(X1))
    if not np.isfinite(cond) or cond > max_condition:
        raise NumericalError(
            f"ARE (2.4): the {solution} invariant subspace is ill-conditioned (cond(X1) = {cond:.3g} > "
            f"{max_condition:.1g}); no {solution} solution to working precision"
        )
    P = np.linalg.solve(X1.T, X2.T).T
    P = symmetrize(P)
    res = are_residual(Am, Rm, Qm, P)
    if res > max_residual:
        raise NumericalError(f"ARE (2.4) solution inaccurate: relative residual {res:.3g} > {max_residual:.1g}")
    return AreSolution(
        P=P,
        solution=solution,
        residual=res,
        closed_loop_eigenvalues=np.asarray(np.linalg.eigvals(Am + Rm @ P), dtype=complex),
        axis_distance=dist,
        subspace_condition=cond,
    )


def solve_are(A: object, R: object, Q: object, *, solution: Solution = "stabilizing") -> FloatArray:
    """Solve AᵀP + PA + PRP + Q = 0 (2.4); see :func:`solve_are_details`.

    Returns the symmetric solution P with A + RP Hurwitz (``"stabilizing"``)
    or anti-Hurwitz (``"antistabilizing"``).
    """
    return solve_are_details(A, R, Q, solution=solution).P
