"""Riccati and Lyapunov equations in the thesis's sign convention.

The thesis writes the algebraic Riccati equation as (2.4)

    AᵀP + PA + PRP + Q = 0,    R = Rᵀ, Q = Qᵀ,

with Hamiltonian (2.5) ``H = [[A, R], [-Q, -Aᵀ]]``. The standard control
CARE ``AᵀX + XA − XBR⁻¹BᵀX + Q = 0`` is the case ``R ← −BR⁻¹Bᵀ``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from ..errors import NumericalError
from ..validation import as_square, symmetrize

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
