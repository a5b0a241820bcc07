"""The LMI route to decentralized output feedback (§3.2), for Bᵢ not invertible.

Step 1 (3.28) — or (3.40) with the bounds (3.36)/(3.38) — finds block-diagonal
Y > 0, M̄_D and γᵢ with F_opt < 0 minimizing Σγᵢ; K_D = M̄_D Y⁻¹ (3.30).
Step 2 (3.29) — or (3.41) with (3.37)/(3.39) — fixes K_D and finds
block-diagonal P_o > 0, N_D and the scalings βᵢ; L_D = P_o⁻¹N_D (3.31).
Theorem 3.1 / Remark 3.5: the loop is stable for αᵢ ≤ 1/√(βᵢγᵢ).

Decisions (see the report / docs/decisions.md):

* Strict inequalities are imposed with explicit margins: F_opt ⪯ −m₁I,
  the Step-2 matrix ⪯ −m₂I, Y, P_o ⪰ dI. Without a margin Step 1 is
  homogeneous and its optimum degenerates to the boundary (γᵢ → 0 with
  unbounded gains), after which Step 2 is infeasible.
* "ΛF_opt" of (3.29) is not symmetric when the βᵢ differ. It is implemented
  as F_opt evaluated at the block-scaled Step-1 point (ΛY, ΛM̄_D, Λγ):
  diagonal blocks βᵢW′_Cᵢ and −βᵢγᵢI (exactly ΛF_opt there), off-diagonal
  blocks HᵢYΛ. This is symmetric, linear in β, equals ΛF_opt for equal βᵢ,
  leaves K_D = (ΛM̄_D)(ΛY)⁻¹ unchanged, and makes the Step-2 matrix exactly
  (3.27b) at Y′ = ΛY, γ′ᵢ = βᵢγᵢ — so Remark 3.5's "final gains βᵢγᵢ" is a
  theorem here, re-checked by eigenvalues of the assembled (3.21).
* The H-block of Λ uses identities of the size of Hᵢ's rows (the thesis
  writes Iᵢ = I_{nᵢ}, which coincides in Example 3.1).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from ...errors import InfeasibleError, NumericalError, ValidationError
from ...validation import positive
from .certificate import closed_loop_matrix
from .lmi_structured import step1_reduced, step2_reduced
from .sdp import DEFAULT_SOLVERS, SOLVED, SolveInfo, block_diag_expr, max_eig, solve, sym
from .system import LargeScaleSystem, block_diag_of, split_block_diag

FloatArray = NDArray[np.float64]

FORMULATIONS = ("auto", "cvxpy", "structured")
#: ``formulation="auto"`` switches to the structured form when the Step-2 LMI (3n + r rows) is larger.
STRUCTURED_ABOVE = 100


@dataclass(frozen=True)
class LmiOptions:
    """Options of the two LMI steps.

    Attributes
    ----------
    margin
        m₁ > 0 in F_opt ⪯ −m₁I (Step 1). It sets the scale of the otherwise
        homogeneous Step 1; Example 3.1 needs m₁ ≈ 0.1-1 to certify α = 0.2.
    margin_step2
        m₂ > 0 in the Step-2 matrix ⪯ −m₂I.
    definiteness
        d > 0 in Y, P_o ⪰ dI and in the bound LMIs (3.38)/(3.39).
    bounded
        Use (3.40)/(3.41) with the gain bounds (3.36)-(3.39) (default) or the
        unbounded (3.28)/(3.29).
    alpha_bar, beta_bar
        ᾱᵢ of (3.36) (γᵢ < 1/ᾱᵢ²) and β̄ᵢ of (3.37) (βᵢ > β̄ᵢ).
    solvers
        cvxpy solver names, tried in order (the ``"cvxpy"`` formulation).
    formulation
        ``"cvxpy"``: (3.28)/(3.29) or (3.40)/(3.41) as written, one LMI of size n + r and one of
        size 3n + r, solved through cvxpy by ``solvers``. ``"structured"``: the exactly
        equivalent per-subsystem form of :mod:`.lmi_structured` (blocks of size ≤ 4nᵢ and one
        r × r block) solved by the interior-point method of :mod:`.structured_sdp`.
        ``"auto"`` (default): ``"structured"`` once the Step-2 LMI has more than
        ``STRUCTURED_ABOVE`` rows, else ``"cvxpy"``.
    """

    margin: float = 0.5
    margin_step2: float = 1e-3
    definiteness: float = 1e-6
    bounded: bool = True
    alpha_bar: float = 1e-3
    beta_bar: float = 1e-4
    solvers: tuple[str, ...] = DEFAULT_SOLVERS
    formulation: str = "auto"

    def validated(self) -> LmiOptions:
        """A checked copy."""
        for name in ("margin", "margin_step2", "definiteness", "alpha_bar", "beta_bar"):
            positive(name, getattr(self, name))
        if not self.solvers:
            raise ValidationError("solvers must name at least one cvxpy solver")
        if self.formulation not in FORMULATIONS:
            raise ValidationError(f"formulation must be one of {FORMULATIONS}, got {self.formulation!r}")
        return self

    def resolved_formulation(self, system: LargeScaleSystem) -> str:
        """``"cvxpy"`` or ``"structured"`` for this system (``"auto"`` decided by the Step-2 size 3n + r)."""
        if self.formulation != "auto":
            return self.formulation
        r = sum(s.H.shape[0] for s in system.subsystems)
        return "structured" if 3 * system.n + r > STRUCTURED_ABOVE else "cvxpy"


@dataclass(frozen=True)
class LmiDesign:
    """Result of the two-step LMI design (3.28)-(3.31) / (3.40)-(3.41).

    Attributes
    ----------
    K_blocks, L_blocks
        Kᵢ and Lᵢ; ``K_D``/``L_D`` are their block diagonals (3.12)/(3.13).
    Y, M_bar, P_o, N_D
        Step-1 and Step-2 variables (block diagonal).
    gamma, beta
        γᵢ of Step 1 and βᵢ of Step 2.
    alpha_certified_i
        1/√(βᵢγᵢ) (Remark 3.5), verified by the eigenvalues of (3.21).
    alpha_theorem_3_1_i
        min(1/√γᵢ, 1/√(βᵢγᵢ)) of (3.42).
    step1, step2
        Solver reports.
    max_eig_step1, max_eig_step2, max_eig_closed_loop
        Largest eigenvalues of F_opt (3.28), of the Step-2 matrix (3.29) and
        of (3.21) assembled at αᵢ = alpha_certified_i with P_c = (ΛY)⁻¹ — all
        negative for a valid certificate.
    """

    K_blocks: tuple[FloatArray, ...]
    L_blocks: tuple[FloatArray, ...]
    Y: FloatArray
    M_bar: FloatArray
    P_o: FloatArray
    N_D: FloatArray
    gamma: FloatArray
    beta: FloatArray
    alpha_certified_i: FloatArray
    alpha_theorem_3_1_i: FloatArray
    step1: SolveInfo
    step2: SolveInfo
    max_eig_step1: float
    max_eig_step2: float
    max_eig_closed_loop: float
    options: LmiOptions

    @property
    def K_D(self) -> FloatArray:
        """K_D = M̄_D Y⁻¹ (3.30), block diagonal (3.12)."""
        return block_diag_of(list(self.K_blocks))

    @property
    def L_D(self) -> FloatArray:
        """L_D = P_o⁻¹ N_D (3.31), block diagonal (3.13)."""
        return block_diag_of(list(self.L_blocks))

    @property
    def alpha_certified(self) -> float:
        """Largest uniform α certified: minᵢ 1/√(βᵢγᵢ)."""
        return float(np.min(self.alpha_certified_i))

    @property
    def status(self) -> str:
        """``"optimal"`` if both steps were solved to optimality, else the worse status."""
        return self.step1.status if self.step1.status != "optimal" else self.step2.status

    def as_dict(self) -> dict[str, Any]:
        """JSON-able summary (``K_D``, ``L_D``, ``gamma_i``, ``beta_i``, ``alpha_certified``, ``status``, …)."""
        return {
            "K_D": self.K_D,
            "L_D": self.L_D,
            "gamma_i": self.gamma,
            "beta_i": self.beta,
            "alpha_certified": self.alpha_certified,
            "alpha_certified_i": self.alpha_certified_i,
            "alpha_theorem_3_1_i": self.alpha_theorem_3_1_i,
            "status": self.status,
            "status_step1": self.step1.status,
            "status_step2": self.step2.status,
            "solver_step1": self.step1.solver,
            "solver_step2": self.step2.solver,
            "seconds_step1": self.step1.seconds,
            "seconds_step2": self.step2.seconds,
            "margins": {
                "requested_step1": self.options.margin,
                "requested_step2": self.options.margin_step2,
                "max_eig_step1": self.max_eig_step1,
                "max_eig_step2": self.max_eig_step2,
                "max_eig_closed_loop_3_21": self.max_eig_closed_loop,
            },
            "bounded": self.options.bounded,
            "Y": self.Y,
            "M_bar_D": self.M_bar,
            "P_o": self.P_o,
            "N_D": self.N_D,
        }


def _step1(
    system: LargeScaleSystem, opts: LmiOptions
) -> tuple[FloatArray, FloatArray, FloatArray, SolveInfo, float]:
    """Step 1 (3.28) or Step 1′ (3.40): Y, M̄_D, γ."""
    subs = system.subsystems
    ns = [s.n for s in subs]
    ms = [s.m for s in subs]
    rs = [s.H.shape[0] for s in subs]
    N, n, r = system.N, system.n, int(sum(rs))
    d = opts.definiteness
    Ys = [cp.Variable((k, k), symmetric=True, name=f"Y{i + 1}") for i, k in enumerate(ns)]
    Ms = [cp.Variable((mi, k), name=f"Mbar{i + 1}") for i, (mi, k) in enumerate(zip(ms, ns, strict=True))]
    g = cp.Variable(N, name="gamma")
    Y = block_diag_expr(Ys, ns, ns)
    M = block_diag_expr(Ms, ms, ns)
    AD, BD, Hs = system.A_D, system.B_D, system.H_stack
    W = Y @ AD.T + AD @ Y + (BD @ M).T + BD @ M  # W'_C of (3.27b)
    Gr = np.vstack([np.repeat(np.eye(N)[i : i + 1], k, axis=0) for i, k in enumerate(rs)])  # r×N
    F = cp.bmat([[W, Y @ Hs.T], [Hs @ Y, -cp.diag(Gr @ g)]])
    cons = [sym(F) << -opts.margin * np.eye(n + r)]
    cons += [Yi >> d * np.eye(Yi.shape[0]) for Yi in Ys]
    objective: cp.Expression = cp.sum(g)
    if opts.bounded:
        kY = cp.Variable(N, name="kappa_Y")
        kM = cp.Variable(N, name="kappa_Mbar")
        cons.append(g <= 1.0 / opts.alpha_bar**2)  # (3.36)
        for i, (k, mi) in enumerate(zip(ns, ms, strict=True)):
            cons.append(sym(cp.bmat([[-Ys[i], -np.eye(k)], [-np.eye(k), -kY[i] * np.eye(k)]])) << -d * np.eye(2 * k))
            cons.append(sym(cp.bmat([[-kM[i] * np.eye(mi), Ms[i]], [Ms[i].T, -np.eye(k)]])) << -d * np.eye(mi + k))
        objective = objective + cp.sum(kY) + cp.sum(kM)
    prob = cp.Problem(cp.Minimize(objective), cons)
    info = solve(prob, what="LMI Step 1 (3.40)" if opts.bounded else "LMI Step 1 (3.28)", solvers=opts.solvers)
    Yv = np.asarray(Y.value, dtype=float)
    Mv = np.asarray(M.value, dtype=float)
    gv = np.asarray(g.value, dtype=float)
    Fv = np.asarray(F.value, dtype=float)
    return 0.5 * (Yv + Yv.T), Mv, gv, info, max_eig(Fv)


def _structured_info(status: str, solver: str, attempts: tuple[tuple[str, str], ...], seconds: float,
                     what: str) -> SolveInfo:
    """SolveInfo of the structured form; raises InfeasibleError unless a solver solved it."""
    if status not in SOLVED:
        summary = ", ".join(f"{s}: {st}" for s, st in attempts)
        raise InfeasibleError(f"{what} was not solved ({summary})", status=attempts[-1][1])
    return SolveInfo(status, solver, seconds, attempts)


def _step1_structured(
    system: LargeScaleSystem, opts: LmiOptions
) -> tuple[FloatArray, FloatArray, FloatArray, SolveInfo, float]:
    """Step 1 (3.28)/(3.40) in the per-subsystem form (:mod:`.lmi_structured`), re-checked on F_opt."""
    t0 = time.perf_counter()
    res = step1_reduced(system, margin=opts.margin, definiteness=opts.definiteness, bounded=opts.bounded,
                        alpha_bar=opts.alpha_bar)
    what = "LMI Step 1 (3.40)" if opts.bounded else "LMI Step 1 (3.28)"
    info = _structured_info(res.sdp.status, res.solver, res.attempts, time.perf_counter() - t0, what)
    Yv = block_diag_of(list(res.Y))
    Mv = block_diag_of(list(res.M_bar))
    return Yv, Mv, res.gamma, info, max_eig(step1_matrix(system, Yv, Mv, res.gamma))


def step1_matrix(system: LargeScaleSystem, Y: FloatArray, M_bar: FloatArray, gamma: FloatArray) -> FloatArray:
    """F_opt of (3.28) at given Y, M̄_D, γ (numbers), for re-checks."""
    AD, BD, Hs = system.A_D, system.B_D, system.H_stack
    W = Y @ AD.T + AD @ Y + (BD @ M_bar).T + BD @ M_bar
    diag = np.concatenate([np.full(s.H.shape[0], gi) for s, gi in zip(system.subsystems, gamma, strict=True)])
    return np.block([[W, Y @ Hs.T], [Hs @ Y, -np.diag(diag)]])


def design_lmi(system: LargeScaleSystem, options: LmiOptions | None = None) -> LmiDesign:
    """Decentralized K_D, L_D by the two-step LMI route (3.28)-(3.31) or (3.40)/(3.41).

    Returns a design whose certificate has been re-checked by eigenvalues:
    F_opt ≺ 0 (3.28), the Step-2 matrix ≺ 0 (3.29), and the closed-loop LMI
    (3.21) ≺ 0 at αᵢ = 1/√(βᵢγᵢ) with P_c = (ΛY)⁻¹ (Theorem 3.1, Remark 3.5).

    Raises
    ------
    InfeasibleError
        A step was not solved (message and ``status`` give the solver's status).
    NumericalError
        A solver returned a point that fails the eigenvalue re-check.
    """
    opts = (options or LmiOptions()).validated()
    formulation = opts.resolved_formulation(system)
    subs = system.subsystems
    ns = [s.n for s in subs]
    ms = [s.m for s in subs]
    step1 = _step1_structured if formulation == "structured" else _step1
    Yv, Mv, gv, info1, eig1 = step1(system, opts)
    if eig1 >= 0 or np.min(np.linalg.eigvalsh(Yv)) <= 0 or np.any(gv <= 0):
        raise NumericalError(
            f"LMI Step 1 returned an invalid point (status {info1.status}): λ_max(F_opt) = {eig1:.3g}, "
            f"λ_min(Y) = {np.min(np.linalg.eigvalsh(Yv)):.3g}, γ = {gv.tolist()}"
        )
    Kblocks: list[FloatArray] = [
        np.asarray(Mb @ np.linalg.inv(Yb), dtype=float)
        for Mb, Yb in zip(split_block_diag(Mv, ms, ns, name="M_bar_D"), split_block_diag(Yv, ns, ns, name="Y"),
                          strict=True)
    ]
    K_D = block_diag_of(Kblocks)  # (3.30)
    if formulation == "structured":
        bv, Pov, NDv, info2, eig2 = _step2_structured(system, opts, Yv, Mv, gv, Kblocks, K_D)
    else:
        bv, Pov, NDv, info2, eig2 = _step2(system, opts, Yv, Mv, gv, K_D)
    if eig2 >= 0 or np.min(np.linalg.eigvalsh(Pov)) <= 0 or np.any(bv <= 0):
        raise NumericalError(
            f"LMI Step 2 returned an invalid point (status {info2.status}): λ_max = {eig2:.3g}, "
            f"λ_min(P_o) = {np.min(np.linalg.eigvalsh(Pov)):.3g}, β = {bv.tolist()}"
        )
    return _finish(system, opts, Yv, Mv, gv, info1, eig1, Kblocks, K_D, bv, Pov, NDv, info2, eig2)


def _step2(
    system: LargeScaleSystem, opts: LmiOptions, Yv: FloatArray, Mv: FloatArray, gv: FloatArray, K_D: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, SolveInfo, float]:
    """Step 2 (3.29)/(3.41) through cvxpy: P_o, N_D, β at the fixed Step-1 point."""
    subs = system.subsystems
    ns = [s.n for s in subs]
    ps = [s.p for s in subs]
    rs = [s.H.shape[0] for s in subs]
    N, n, r = system.N, system.n, int(sum(rs))
    d = opts.definiteness
    AD, BD, CD, Hs = system.A_D, system.B_D, system.C_D, system.H_stack
    b = cp.Variable(N, name="beta")
    Pos = [cp.Variable((k, k), symmetric=True, name=f"Po{i + 1}") for i, k in enumerate(ns)]
    Nds = [cp.Variable((k, pi), name=f"ND{i + 1}") for i, (k, pi) in enumerate(zip(ns, ps, strict=True))]
    Po = block_diag_expr(Pos, ns, ns)
    ND = block_diag_expr(Nds, ns, ps)
    Ex = np.vstack([np.repeat(np.eye(N)[i : i + 1], k, axis=0) for i, k in enumerate(ns)])  # n×N
    Gr = np.vstack([np.repeat(np.eye(N)[i : i + 1], k, axis=0) for i, k in enumerate(rs)])  # r×N
    W1 = Yv @ AD.T + AD @ Yv + (BD @ Mv).T + BD @ Mv
    lam_x = cp.diag(Ex @ b)
    HY = Hs @ Yv
    LF = cp.bmat([[lam_x @ W1, (HY @ lam_x).T], [HY @ lam_x, -cp.diag(Gr @ cp.multiply(gv, b))]])
    S1 = np.vstack([-BD @ K_D, np.zeros((r, n))])
    S2 = np.vstack([np.eye(n), np.zeros((r, n))])
    WO = AD.T @ Po + Po @ AD - ND @ CD - (ND @ CD).T
    big = cp.bmat([[LF, S1, S2], [S1.T, WO, Po], [S2.T, Po, -np.eye(n)]])
    dim = n + r + 2 * n
    cons = [sym(big) << -opts.margin_step2 * np.eye(dim), b >= opts.beta_bar]
    cons += [P >> d * np.eye(P.shape[0]) for P in Pos]
    objective: cp.Expression = cp.sum(b)
    if opts.bounded:
        kP = cp.Variable(N, name="kappa_Po")
        kN = cp.Variable(N, name="kappa_ND")
        for i, (k, pi) in enumerate(zip(ns, ps, strict=True)):
            cons.append(sym(cp.bmat([[-Pos[i], -np.eye(k)], [-np.eye(k), -kP[i] * np.eye(k)]])) << -d * np.eye(2 * k))
            cons.append(sym(cp.bmat([[-kN[i] * np.eye(pi), Nds[i].T], [Nds[i], -np.eye(k)]])) << -d * np.eye(pi + k))
        objective = objective + cp.sum(kP) + cp.sum(kN)
    prob = cp.Problem(cp.Minimize(objective), cons)
    info2 = solve(prob, what="LMI Step 2 (3.41)" if opts.bounded else "LMI Step 2 (3.29)", solvers=opts.solvers)
    bv = np.asarray(b.value, dtype=float)
    Pov = np.asarray(Po.value, dtype=float)
    Pov = 0.5 * (Pov + Pov.T)
    NDv = np.asarray(ND.value, dtype=float)
    eig2 = max_eig(np.asarray(big.value, dtype=float))
    return bv, Pov, NDv, info2, eig2


def _step2_structured(
    system: LargeScaleSystem, opts: LmiOptions, Yv: FloatArray, Mv: FloatArray, gv: FloatArray,
    Kblocks: list[FloatArray], K_D: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, SolveInfo, float]:
    """Step 2 (3.29)/(3.41) in the per-subsystem form (:mod:`.lmi_structured`), re-checked on (3.29)."""
    ns = [s.n for s in system.subsystems]
    ms = [s.m for s in system.subsystems]
    t0 = time.perf_counter()
    res = step2_reduced(system, split_block_diag(Yv, ns, ns, name="Y"), split_block_diag(Mv, ms, ns, name="M_bar_D"),
                        gv, Kblocks, margin=opts.margin_step2, definiteness=opts.definiteness,
                        bounded=opts.bounded, beta_bar=opts.beta_bar)
    what = "LMI Step 2 (3.41)" if opts.bounded else "LMI Step 2 (3.29)"
    info = _structured_info(res.sdp.status, res.solver, res.attempts, time.perf_counter() - t0, what)
    Pov = block_diag_of(list(res.P_o))
    NDv = block_diag_of(list(res.N_D))
    big = step2_matrix(system, Yv, Mv, gv, K_D, res.beta, Pov, NDv)
    return res.beta, Pov, NDv, info, max_eig(big)


def step2_matrix(system: LargeScaleSystem, Y: FloatArray, M_bar: FloatArray, gamma: FloatArray, K_D: FloatArray,
                 beta: FloatArray, P_o: FloatArray, N_D: FloatArray) -> FloatArray:
    """The Step-2 matrix of (3.29) (with "ΛF_opt" as in the module notes) at given numbers, for re-checks."""
    AD, BD, CD, Hs = system.A_D, system.B_D, system.C_D, system.H_stack
    n, r = system.n, Hs.shape[0]
    lam_x = np.concatenate([np.full(s.n, bi) for s, bi in zip(system.subsystems, beta, strict=True)])
    lam_r = np.concatenate([np.full(s.H.shape[0], bi * gi)
                            for s, bi, gi in zip(system.subsystems, beta, gamma, strict=True)])
    W1 = Y @ AD.T + AD @ Y + (BD @ M_bar).T + BD @ M_bar
    HYl = (Hs @ Y) * lam_x[None, :]
    LF = np.block([[lam_x[:, None] * W1, HYl.T], [HYl, -np.diag(lam_r)]])
    S1 = np.vstack([-BD @ K_D, np.zeros((r, n))])
    S2 = np.vstack([np.eye(n), np.zeros((r, n))])
    WO = AD.T @ P_o + P_o @ AD - N_D @ CD - (N_D @ CD).T
    return np.block([[LF, S1, S2], [S1.T, WO, P_o], [S2.T, P_o, -np.eye(n)]])


def _finish(system: LargeScaleSystem, opts: LmiOptions, Yv: FloatArray, Mv: FloatArray, gv: FloatArray,
            info1: SolveInfo, eig1: float, Kblocks: list[FloatArray], K_D: FloatArray, bv: FloatArray,
            Pov: FloatArray, NDv: FloatArray, info2: SolveInfo, eig2: float) -> LmiDesign:
    """(3.31) L_D = P_o⁻¹N_D, Remark 3.5's α and the independent (3.21) re-check."""
    subs = system.subsystems
    ns = [s.n for s in subs]
    ps = [s.p for s in subs]
    N = system.N
    Ex = np.vstack([np.repeat(np.eye(N)[i : i + 1], k, axis=0) for i, k in enumerate(ns)])  # n×N
    Lblocks: list[FloatArray] = [
        np.asarray(np.linalg.solve(Pb, Nb), dtype=float)
        for Pb, Nb in zip(split_block_diag(Pov, ns, ns, name="P_o"), split_block_diag(NDv, ns, ps, name="N_D"),
                          strict=True)
    ]
    L_D = block_diag_of(Lblocks)  # (3.31)
    alpha_i = 1.0 / np.sqrt(bv * gv)
    alpha_thm = np.minimum(1.0 / np.sqrt(gv), alpha_i)
    # Independent re-check: (3.21) at α_i = 1/√(β_i γ_i), P_c = (ΛY)⁻¹.
    Ybig = np.diag(Ex @ bv) @ Yv
    Pc = np.linalg.inv(0.5 * (Ybig + Ybig.T))
    M321 = closed_loop_matrix(system, K_D, L_D, 0.5 * (Pc + Pc.T), Pov, system.gamma_sq_matrix(alpha_i))
    eig_cl = max_eig(M321)
    if eig_cl >= 0:
        raise NumericalError(
            f"LMI certificate re-check failed: λ_max of (3.21) at α_i = {alpha_i.tolist()} is {eig_cl:.3g} >= 0 "
            f"(solver statuses {info1.status}/{info2.status})"
        )
    return LmiDesign(
        K_blocks=tuple(Kblocks),
        L_blocks=tuple(Lblocks),
        Y=Yv,
        M_bar=Mv,
        P_o=Pov,
        N_D=NDv,
        gamma=gv,
        beta=bv,
        alpha_certified_i=alpha_i,
        alpha_theorem_3_1_i=alpha_thm,
        step1=info1,
        step2=info2,
        max_eig_step1=eig1,
        max_eig_step2=eig2,
        max_eig_closed_loop=eig_cl,
        options=opts,
    )
