"""Certificate of given decentralized gains: the closed-loop LMI (3.21).

For fixed K_D, L_D the matrix of (3.21)

    [[A_cᵀP_c + P_cA_c + ΓᵀΓ,  −P_cB_DK_D,          P_c],
     [−K_DᵀB_DᵀP_c,             A_oᵀP_o + P_oA_o,    P_o],
     [P_c,                      P_o,                 −I ]]  ≺ 0,   P_c, P_o ≻ 0,

with A_c = A_D + B_DK_D, A_o = A_D − L_DC_D (3.15) and ΓᵀΓ = Σαᵢ²HᵢᵀHᵢ (3.9),
is affine in (P_c, P_o, s) when αᵢ² = s·wᵢ² — so the largest uniform α = √s
it certifies is one SDP (τ of (3.20) is absorbed in P_c, P_o). The answer is
re-verified by eigenvalues at the fixed P_c, P_o, backing s off if the
solver's point is not strictly feasible.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from ...errors import InfeasibleError, ValidationError
from ...validation import as_matrix, positive
from .sdp import DEFAULT_SOLVERS, SolveInfo, block_diag_expr, max_eig, solve, sym
from .system import LargeScaleSystem, split_block_diag

FloatArray = NDArray[np.float64]


def closed_loop_matrix(
    system: LargeScaleSystem,
    K_D: FloatArray,
    L_D: FloatArray,
    P_c: FloatArray,
    P_o: FloatArray,
    gamma_sq: FloatArray,
) -> FloatArray:
    """The left-hand side of (3.21) for numbers K_D, L_D, P_c, P_o and ΓᵀΓ (3.9)."""
    AD, BD, CD = system.A_D, system.B_D, system.C_D
    Ac = AD + BD @ K_D
    Ao = AD - L_D @ CD
    n = system.n
    top = Ac.T @ P_c + P_c @ Ac + gamma_sq
    cross = -P_c @ BD @ K_D
    obs = Ao.T @ P_o + P_o @ Ao
    return np.block([[top, cross, P_c], [cross.T, obs, P_o], [P_c, P_o, -np.eye(n)]])


@dataclass(frozen=True)
class GainCertificate:
    """Largest uniform α the closed-loop LMI (3.21) certifies for fixed gains.

    Attributes
    ----------
    alpha_max
        Largest α with αᵢ = α·wᵢ for which (3.21) was verified (0.0 if none).
    P_c, P_o
        The Lyapunov matrices of (3.16) (scaled by τ).
    max_eig
        λ_max of (3.21) at ``alpha_max`` with these P_c, P_o (negative).
    weights
        wᵢ (αᵢ = α·wᵢ).
    solve
        Solver report.
    closed_loop_stable
        Whether the linear part [[A_c, −B_DK_D], [0, A_o]] is Hurwitz.
    """

    alpha_max: float
    P_c: FloatArray
    P_o: FloatArray
    max_eig: float
    weights: FloatArray
    solve: SolveInfo
    closed_loop_stable: bool

    def certifies(self, alphas: Sequence[float] | FloatArray | float) -> bool:
        """Whether the given αᵢ lie within the certified ones (αᵢ ≤ α_max·wᵢ)."""
        al = np.broadcast_to(np.asarray(alphas, dtype=float), self.weights.shape)
        return bool(np.all(al <= self.alpha_max * self.weights))

    def as_dict(self) -> dict[str, Any]:
        """JSON-able summary."""
        return {
            "alpha_max": self.alpha_max,
            "max_eig_3_21": self.max_eig,
            "weights": self.weights,
            "status": self.solve.status,
            "solver": self.solve.solver,
            "seconds": self.solve.seconds,
            "closed_loop_linear_part_hurwitz": self.closed_loop_stable,
        }


def certify_gains(
    system: LargeScaleSystem,
    K_D: Any,
    L_D: Any,
    *,
    weights: Sequence[float] | None = None,
    structure: Literal["full", "block"] = "full",
    margin: float = 1e-7,
    definiteness: float = 1e-8,
    solvers: Sequence[str] = DEFAULT_SOLVERS,
) -> GainCertificate:
    """Largest uniform α certified by (3.21) for fixed decentralized K_D, L_D (Theorem 3.1's LMI).

    Solves: maximize s subject to (3.21) ⪯ −margin·I with ΓᵀΓ = s·Σwᵢ²HᵢᵀHᵢ,
    P_c, P_o ⪰ definiteness·I; then α = √s is re-checked by eigenvalues at the
    solver's P_c, P_o and reduced (bisection on s, where λ_max is monotone)
    until λ_max < 0 holds.

    Parameters
    ----------
    K_D, L_D
        Block-diagonal gains (3.12)/(3.13); an off-diagonal (non-decentralized)
        entry is refused.
    weights
        wᵢ with αᵢ = α·wᵢ (default all 1: uniform α).
    structure
        Search P_c, P_o full (default, least conservative) or block diagonal.

    Raises
    ------
    ValidationError
        Wrong shapes, non-decentralized gains, bad weights.
    InfeasibleError
        If (3.21) is infeasible even at α = 0 (the linear loop itself is not
        certified), with the solver's status.
    """
    n = system.n
    ns = [s.n for s in system.subsystems]
    ms = [s.m for s in system.subsystems]
    ps = [s.p for s in system.subsystems]
    Km = as_matrix("K_D", K_D, rows=int(sum(ms)), cols=n)
    Lm = as_matrix("L_D", L_D, rows=n, cols=int(sum(ps)))
    split_block_diag(Km, ms, ns, name="K_D")
    split_block_diag(Lm, ns, ps, name="L_D")
    w = np.ones(system.N) if weights is None else np.array([positive("weight", x) for x in weights])
    if w.shape != (system.N,):
        raise ValidationError(f"weights must have one entry per subsystem ({system.N}), got {w.shape}")
    positive("margin", margin)
    positive("definiteness", definiteness)
    G = system.gamma_sq_matrix(w)  # Σ wᵢ² HᵢᵀHᵢ
    AD, BD, CD = system.A_D, system.B_D, system.C_D
    Ac = AD + BD @ Km
    Ao = AD - Lm @ CD
    if structure == "full":
        Pc: cp.Expression = cp.Variable((n, n), symmetric=True, name="P_c")
        Po: cp.Expression = cp.Variable((n, n), symmetric=True, name="P_o")
        pos = [Pc >> definiteness * np.eye(n), Po >> definiteness * np.eye(n)]
    elif structure == "block":
        Pcs = [cp.Variable((k, k), symmetric=True) for k in ns]
        Pos = [cp.Variable((k, k), symmetric=True) for k in ns]
        Pc, Po = block_diag_expr(Pcs, ns, ns), block_diag_expr(Pos, ns, ns)
        pos = [X >> definiteness * np.eye(X.shape[0]) for X in Pcs + Pos]
    else:
        raise ValidationError(f"structure must be 'full' or 'block', got {structure!r}")
    s = cp.Variable(nonneg=True, name="alpha_sq")
    top = Ac.T @ Pc + Pc @ Ac + s * G
    cross = -Pc @ BD @ Km
    M = cp.bmat([[top, cross, Pc], [cross.T, Ao.T @ Po + Po @ Ao, Po], [Pc, Po, -np.eye(n)]])
    prob = cp.Problem(cp.Maximize(s), [sym(M) << -margin * np.eye(3 * n), *pos])
    try:
        info = solve(prob, what="fixed-gain certificate (3.21)", solvers=solvers)
    except InfeasibleError:
        raise
    if prob.status == "unbounded":  # pragma: no cover - ΓᵀΓ ≠ 0 bounds s
        raise InfeasibleError("fixed-gain certificate (3.21) unbounded", status="unbounded")
    Pcv = np.asarray(Pc.value, dtype=float)
    Pov = np.asarray(Po.value, dtype=float)
    Pcv, Pov = 0.5 * (Pcv + Pcv.T), 0.5 * (Pov + Pov.T)
    sv = max(float(np.asarray(s.value, dtype=float)), 0.0)

    def lam(sq: float) -> float:
        return max_eig(closed_loop_matrix(system, Km, Lm, Pcv, Pov, sq * G))

    pd = min(np.min(np.linalg.eigvalsh(Pcv)), np.min(np.linalg.eigvalsh(Pov))) > 0
    if not pd or lam(0.0) >= 0:
        raise InfeasibleError(
            f"fixed-gain certificate (3.21): the solver's P_c, P_o do not verify even α = 0 "
            f"(λ_max = {lam(0.0):.3g}, P_c, P_o positive definite: {pd})",
            status=info.status,
        )
    if lam(sv) >= 0:
        lo, hi = 0.0, sv
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if lam(mid) < 0:
                lo = mid
            else:
                hi = mid
        sv = lo
    lin = np.block([[Ac, -BD @ Km], [np.zeros((n, n)), Ao]])
    return GainCertificate(
        alpha_max=float(np.sqrt(sv)),
        P_c=Pcv,
        P_o=Pov,
        max_eig=lam(sv),
        weights=w,
        solve=info,
        closed_loop_stable=bool(np.max(np.linalg.eigvals(lin).real) < 0),
    )
