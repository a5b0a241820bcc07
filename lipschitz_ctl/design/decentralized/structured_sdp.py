"""A primal-dual interior-point solver for the block-structured SDPs of the reduced LMI route.

The reduced form of (3.40)/(3.41) (:mod:`.lmi_structured`) is, in the
variables y ∈ ℝᵐ,

    minimize cᵀy   subject to   Z_b(y) = C_b − Σₖ yₖ A_{b,k} ⪰ 0   for every block b,

with three kinds of blocks: many small dense blocks (one per subsystem and
kind, each touching a few variables of its own subsystem), one *coupling*
block of the size r of the stacked bounding rows, whose matrices are
H E_{ab} Hᵀ (an entry of a per-subsystem Qᵢ seen through the fixed H) or a
group indicator D_j (γⱼ, βⱼ), and one linear (diagonal) block.

The method is the infeasible-start primal-dual path-following method with the
HKM search direction and Mehrotra's predictor-corrector (Helmberg, Rendl,
Vanderbei and Wolkowicz 1996; the algorithm of CSDP/SDPT3), on the pair

    (P)  min ⟨C, X⟩  s.t. 𝒜(X) = b, X ⪰ 0;      (D)  max bᵀy  s.t. Z = C − 𝒜ᵀ(y) ⪰ 0,

with b = −c. What makes it fast is the Schur complement
M_kl = Σ_b tr(A_{b,k} X_b A_{b,l} Z_b⁻¹): for the coupling block it is
computed from HᵀXH and HᵀZ⁻¹H (n × n) instead of from m dense r × r
matrices, and M is factored by eliminating each subsystem's own variables
first (they meet only their own blocks), leaving a dense system in the
coupling variables alone.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from ...errors import ValidationError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Stopping tolerance on the relative primal/dual residuals and the relative duality gap.
TOLERANCE = 1e-8
#: Accepted as ``optimal_inaccurate`` when the iterations run out below these.
INACCURATE_TOLERANCE = 1e-5
MAX_ITERATIONS = 100
#: Largest coupling block handed to Clarabel when this method fails.
CLARABEL_FALLBACK_MAX_R = 40
#: The name this method reports under.
STRUCTURED_NAME = "STRUCTURED-IPM"
#: Fraction of the step to the boundary of the cone that is taken.
STEP_FRACTION = 0.95
#: Below this step length after the corrector, a pure centering step (σ ≥ 1/2) is taken instead.
CENTERING_SAFEGUARD = 0.1


@dataclass
class _DenseGroup:
    """Same-shaped dense blocks, stacked: ``C`` (B, n, n), ``A`` (B, mb, n, n), ``idx`` (B, mb)."""

    C: FloatArray
    A: FloatArray
    idx: IntArray


@dataclass
class CouplingBlock:
    """The r × r block C − Σ_q y_q H E_q Hᵀ − Σ_d y_d c_d D_{g(d)}.

    Attributes
    ----------
    C
        Constant r × r matrix.
    H
        r × n matrix through which the Q-entries act.
    q_var, q_a, q_b
        For each Q-entry: its variable index and its position (a, b) in n-space;
        E_q = w(e_a e_bᵀ + e_b e_aᵀ) with w = 1 for a ≠ b and 1/2 for a = b.
    d_var, d_group, d_coef
        For each diagonal variable: its index, its row group and its coefficient.
    row_group
        Group index of each of the r rows (D_j is the indicator of group j's rows).
    """

    C: FloatArray
    H: FloatArray
    q_var: IntArray
    q_a: IntArray
    q_b: IntArray
    d_var: IntArray
    d_group: IntArray
    d_coef: FloatArray
    row_group: IntArray

    @property
    def q_w(self) -> FloatArray:
        """w of E_q: 1 off the diagonal, 1/2 on it."""
        return np.where(self.q_a == self.q_b, 0.5, 1.0)

    @property
    def G(self) -> FloatArray:
        """r × (groups) indicator of the row groups."""
        g = np.zeros((self.C.shape[0], int(self.row_group.max()) + 1))
        g[np.arange(self.C.shape[0]), self.row_group] = 1.0
        return g


@dataclass
class LinearBlock:
    """The linear constraints c − A y ≥ 0 (``A`` dense, p × m)."""

    c: FloatArray
    A: FloatArray


@dataclass
class SdpResult:
    """What :meth:`StructuredSdp.solve` returns."""

    status: str
    y: FloatArray
    iterations: int
    seconds: float
    primal_objective: float
    dual_objective: float
    residuals: tuple[float, float, float]


@dataclass
class StructuredSdp:
    """The problem min cᵀy s.t. the blocks ⪰ 0; build it with the ``add_*`` methods, then :meth:`solve`."""

    m: int
    c: FloatArray
    dense: list[tuple[IntArray, FloatArray, FloatArray]] = field(default_factory=list)
    coupling: CouplingBlock | None = None
    linear: LinearBlock | None = None

    def add_dense(self, idx: Sequence[int] | IntArray, fn: Callable[[FloatArray], FloatArray]) -> None:
        """Add the block Z = fn(y[idx]) ⪰ 0 for an affine matrix-valued ``fn`` of the local variables.

        ``fn`` is evaluated at 0 and at the unit vectors: C = fn(0), A_k = C − fn(e_k);
        the symmetric part is used.
        """
        ix = np.asarray(idx, dtype=np.int64)
        z0 = np.asarray(fn(np.zeros(ix.size)), dtype=float)
        C = 0.5 * (z0 + z0.T)
        A = np.empty((ix.size, *C.shape))
        e = np.zeros(ix.size)
        for k in range(ix.size):
            e[k] = 1.0
            zk = np.asarray(fn(e), dtype=float)
            A[k] = C - 0.5 * (zk + zk.T)
            e[k] = 0.0
        # Z ⪰ 0 ⟺ sZ ⪰ 0: scale the block to unit data norm (the same problem, better conditioned).
        scale = max(float(np.linalg.norm(C)), float(np.max(np.linalg.norm(A, axis=(1, 2)))) if ix.size else 0.0)
        if scale > 0:
            C, A = C / scale, A / scale
        self.dense.append((ix, C, A))

    # ---- the operators ---------------------------------------------------------------------------
    def _groups(self) -> list[_DenseGroup]:
        by_shape: dict[tuple[int, int], list[tuple[IntArray, FloatArray, FloatArray]]] = {}
        for ix, C, A in self.dense:
            by_shape.setdefault((C.shape[0], ix.size), []).append((ix, C, A))
        return [
            _DenseGroup(np.stack([b[1] for b in bl]), np.stack([b[2] for b in bl]), np.stack([b[0] for b in bl]))
            for bl in by_shape.values()
        ]

    def solve(self, *, tol: float = TOLERANCE, max_iterations: int = MAX_ITERATIONS) -> SdpResult:
        """Solve by the HKM primal-dual interior-point method with Mehrotra's predictor-corrector.

        Returns status ``"optimal"`` (relative residuals and gap below ``tol``),
        ``"optimal_inaccurate"`` (below 1e-5 when the iterations run out or the
        steps stall), ``"infeasible"`` (the LMI has no solution: the primal X
        diverges along a ray with ⟨C, X⟩ < 0) or ``"not_converged"``.
        """
        return _Ipm(self).run(tol, max_iterations)

    def solve_with_fallback(self) -> tuple[SdpResult, tuple[tuple[str, str], ...]]:
        """:meth:`solve`; if it did not solve the problem and the coupling block is small, Clarabel on it.

        ``"optimal_inaccurate"`` is kept (the callers re-check by eigenvalues, as for Clarabel's).
        Clarabel is tried only up to a coupling block of ``CLARABEL_FALLBACK_MAX_R`` rows (beyond, its
        dense KKT block is the problem this method avoids). Returns the better answer and every
        attempt as (solver, status).
        """
        first = self.solve()
        attempts = [(STRUCTURED_NAME, first.status)]
        r = 0 if self.coupling is None else self.coupling.C.shape[0]
        if first.status in ("optimal", "optimal_inaccurate") or r > CLARABEL_FALLBACK_MAX_R:
            return first, tuple(attempts)
        second = solve_with_clarabel(self)
        attempts.append(("CLARABEL", second.status))
        rank = {"optimal": 0, "optimal_inaccurate": 1}
        best = min((first, second), key=lambda r: rank.get(r.status, 2))
        return best, tuple(attempts)

    def solved_by(self, result: SdpResult, attempts: Sequence[tuple[str, str]]) -> str:
        """Name of the solver whose answer ``result`` is (the last attempt with its status)."""
        names = [n for n, st in attempts if st == result.status]
        return names[-1] if names else attempts[-1][0]


def _chol_inv(X: FloatArray) -> FloatArray:
    """Inverse of a batch of symmetric positive definite matrices, symmetrized."""
    L = np.linalg.cholesky(X)
    Li = np.linalg.inv(L)
    Xi = np.swapaxes(Li, -1, -2) @ Li
    return 0.5 * (Xi + np.swapaxes(Xi, -1, -2))


def _max_step(X: FloatArray, dX: FloatArray) -> float:
    """Largest α with X + α dX ⪰ 0 (inf if dX ⪰ 0), for a batch."""
    L = np.linalg.cholesky(X)
    Li = np.linalg.inv(L)
    T = Li @ dX @ np.swapaxes(Li, -1, -2)
    lam = float(np.min(np.linalg.eigvalsh(0.5 * (T + np.swapaxes(T, -1, -2)))))
    return np.inf if lam >= 0 else -1.0 / lam


def _sym(X: FloatArray) -> FloatArray:
    return 0.5 * (X + np.swapaxes(X, -1, -2))


class _Ipm:
    """State and linear algebra of one solve."""

    def __init__(self, sdp: StructuredSdp) -> None:
        self.m = sdp.m
        self.b = -np.asarray(sdp.c, dtype=float)
        if self.b.shape != (self.m,):
            raise ValidationError(f"objective has {self.b.size} entries, expected m = {self.m}")
        self.groups = sdp._groups()
        self.cp = sdp.coupling
        self.lin = sdp.linear
        if self.lin is not None:  # row scaling: c_j − A_j y ≥ 0 ⟺ s_j(c_j − A_j y) ≥ 0
            sc = np.maximum(np.abs(self.lin.c), np.max(np.abs(self.lin.A), axis=1))
            sc[sc == 0] = 1.0
            self.lin = LinearBlock(self.lin.c / sc, self.lin.A / sc[:, None])
        if self.cp is not None:
            cp = self.cp
            sc = max(float(np.linalg.norm(cp.C)), float(np.linalg.norm(cp.H, 2)) ** 2,
                     float(np.max(np.abs(cp.d_coef), initial=0.0)))
            if sc > 0:
                self.cp = CouplingBlock(cp.C / sc, cp.H / np.sqrt(sc), cp.q_var, cp.q_a, cp.q_b, cp.d_var,
                                        cp.d_group, cp.d_coef / sc, cp.row_group)
        if self.cp is not None:
            self.Gc = self.cp.G
            self.qw = self.cp.q_w
        self.nu = sum(g.C.shape[0] * g.C.shape[1] for g in self.groups)
        self.nu += 0 if self.cp is None else self.cp.C.shape[0]
        self.nu += 0 if self.lin is None else self.lin.c.size
        self.gram: Callable[[FloatArray], FloatArray] = lambda h: h  # (𝒜𝒜ᵀ)⁻¹, set by run()
        self._partition()

    # Variables of one subsystem meet only that subsystem's dense blocks: eliminate them first.
    def _partition(self) -> None:
        glob = np.zeros(self.m, dtype=bool)
        if self.cp is not None:
            glob[self.cp.q_var] = True
            glob[self.cp.d_var] = True
        parent = np.arange(self.m)

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = int(parent[i])
            return i

        def union(ix: IntArray) -> None:
            loc = [int(v) for v in ix if not glob[v]]
            for v in loc[1:]:
                a, b = find(loc[0]), find(v)
                if a != b:
                    parent[b] = a

        for g in self.groups:
            for row in g.idx:
                union(row)
        if self.lin is not None:
            for row in self.lin.A:
                union(np.flatnonzero(row))
        comps: dict[int, list[int]] = {}
        for v in np.flatnonzero(~glob):
            comps.setdefault(find(int(v)), []).append(int(v))
        # The global variables each component shares a block (or a linear row) with: the only
        # nonzero columns of its rows of M outside the component.
        touch: dict[int, set[int]] = {root: set() for root in comps}
        rows = [row for g in self.groups for row in g.idx]
        if self.lin is not None:
            rows += [np.flatnonzero(r) for r in self.lin.A]
        for row in rows:
            loc = [int(v) for v in row if not glob[v]]
            if loc:
                touch[find(loc[0])].update(int(v) for v in row if glob[v])
        self.glob = np.flatnonzero(glob)
        pos = np.full(self.m, -1, dtype=np.int64)
        pos[self.glob] = np.arange(self.glob.size)
        batches: dict[tuple[int, int], list[tuple[list[int], list[int]]]] = {}
        for root, c in comps.items():
            t = sorted(touch[root])
            batches.setdefault((len(c), len(t)), []).append((c, t))
        # (LOC (B, a) variable indices, NZ (B, c) positions in glob) per batch of same-shaped components
        self.local = [(np.asarray([c for c, _ in bl], dtype=np.int64),
                       np.asarray([pos[t] for _, t in bl], dtype=np.int64).reshape(len(bl), -1))
                      for bl in batches.values()]

    # Every block is held as a batch (B, n, n): the dense groups, then the coupling block as (1, r, r),
    # then the linear block as (p, 1, 1); lists of such batches are the "matrices" of the method.
    # ---- 𝒜ᵀ(y) and 𝒜(G) -------------------------------------------------------------------------
    def slack(self, y: FloatArray, with_C: bool = True) -> list[FloatArray]:
        """Z = C − 𝒜ᵀ(y) (or −𝒜ᵀ(y) without C), per block."""
        out = []
        for g in self.groups:
            Z = -np.einsum("bk,bkij->bij", y[g.idx], g.A)
            out.append(Z + g.C if with_C else Z)
        if self.cp is not None:
            cp = self.cp
            n = cp.H.shape[1]
            E = np.zeros((n, n))
            np.add.at(E, (cp.q_a, cp.q_b), self.qw * y[cp.q_var])
            np.add.at(E, (cp.q_b, cp.q_a), self.qw * y[cp.q_var])
            dg = np.zeros(self.Gc.shape[1])
            np.add.at(dg, cp.d_group, cp.d_coef * y[cp.d_var])
            Zc = -(cp.H @ E @ cp.H.T) - np.diag(self.Gc @ dg)
            out.append((Zc + cp.C if with_C else Zc)[None])
        if self.lin is not None:
            zl = -(self.lin.A @ y) + (self.lin.c if with_C else 0.0)
            out.append(zl[:, None, None])
        return out

    def op(self, G: list[FloatArray]) -> FloatArray:
        """𝒜(G): the m-vector of tr(A_k G) summed over the blocks."""
        out = np.zeros(self.m)
        for g, Gb in zip(self.groups, G, strict=False):
            np.add.at(out, g.idx.ravel(), np.einsum("bkij,bji->bk", g.A, Gb).ravel())
        k = len(self.groups)
        if self.cp is not None:
            cp, Gc = self.cp, G[k][0]
            Gh = cp.H.T @ Gc @ cp.H
            np.add.at(out, cp.q_var, self.qw * (Gh[cp.q_a, cp.q_b] + Gh[cp.q_b, cp.q_a]))
            dsum = self.Gc.T @ np.diag(Gc)
            np.add.at(out, cp.d_var, cp.d_coef * dsum[cp.d_group])
            k += 1
        if self.lin is not None:
            out += self.lin.A.T @ G[k][:, 0, 0]
        return out

    # ---- the Schur complement M_kl = Σ tr(A_k X A_l Z⁻¹) ----------------------------------------
    def schur(self, X: list[FloatArray], Zi: list[FloatArray]) -> FloatArray:
        """M of the HKM direction for the primal X and the inverse dual slack Z⁻¹."""
        M = np.zeros((self.m, self.m))
        for g, Xb, Zb in zip(self.groups, X, Zi, strict=False):
            Ml = np.einsum("bkij,blji->bkl", g.A @ Xb[:, None], g.A @ Zb[:, None])
            np.add.at(M, (g.idx[:, :, None], g.idx[:, None, :]), Ml)
        k = len(self.groups)
        if self.cp is not None:
            cp, Xc, Zic = self.cp, X[k][0], Zi[k][0]
            a, bq, w = cp.q_a, cp.q_b, self.qw
            # tr(E_k X̂ E_l Ŝ) with X̂ = HᵀXH, Ŝ = HᵀZ⁻¹H and E = w(e_a e_bᵀ + e_b e_aᵀ)
            Xh = cp.H.T @ Xc @ cp.H
            Sh = cp.H.T @ Zic @ cp.H
            qq = (Xh[np.ix_(bq, a)] * Sh[np.ix_(bq, a)].T + Xh[np.ix_(bq, bq)] * Sh[np.ix_(a, a)].T
                  + Xh[np.ix_(a, a)] * Sh[np.ix_(bq, bq)].T + Xh[np.ix_(a, bq)] * Sh[np.ix_(a, bq)].T)
            M[np.ix_(cp.q_var, cp.q_var)] += qq * np.outer(w, w)
            U = Xc @ cp.H
            V = Zic @ cp.H
            R = U[:, bq] * V[:, a] + U[:, a] * V[:, bq]  # r × m_q
            qd = (w[:, None] * (self.Gc.T @ R)[cp.d_group, :].T) * cp.d_coef[None, :]
            M[np.ix_(cp.q_var, cp.d_var)] += qd
            M[np.ix_(cp.d_var, cp.q_var)] += qd.T
            dd = self.Gc.T @ (Xc * Zic) @ self.Gc
            M[np.ix_(cp.d_var, cp.d_var)] += np.outer(cp.d_coef, cp.d_coef) * dd[np.ix_(cp.d_group, cp.d_group)]
            k += 1
        if self.lin is not None:
            A = self.lin.A
            nz = np.flatnonzero(np.any(A != 0, axis=0))
            An = A[:, nz]
            M[np.ix_(nz, nz)] += An.T @ ((X[k][:, 0, 0] * Zi[k][:, 0, 0])[:, None] * An)
        return 0.5 * (M + M.T)

    def factor(self, M: FloatArray) -> Callable[[FloatArray], FloatArray]:
        """A solver for M Δy = h; near the optimum M is ill-conditioned: regularize more until it factors."""
        for rel in (1e-14, 1e-12, 1e-10):
            try:
                return self._factor(M, rel * max(1.0, float(np.max(np.abs(np.diag(M))))))
            except np.linalg.LinAlgError:
                continue
        raise np.linalg.LinAlgError("Schur complement is not positive definite")

    def _factor(self, M: FloatArray, reg: float) -> Callable[[FloatArray], FloatArray]:
        """The subsystems' own variables eliminated first (batched), then the coupling ones."""
        glob = self.glob
        S = M[np.ix_(glob, glob)].copy()
        parts = []
        for LOC, NZ in self.local:
            Mll = M[LOC[:, :, None], LOC[:, None, :]] + reg * np.eye(LOC.shape[1])
            Minv = _chol_inv(Mll)
            Bn = M[LOC[:, :, None], glob[NZ][:, None, :]]  # (B, a, c)
            W = Minv @ Bn
            np.add.at(S, (NZ[:, :, None], NZ[:, None, :]), -(np.swapaxes(Bn, 1, 2) @ W))
            parts.append((LOC, NZ, Minv, Bn))
        Fs = sla.cho_factor(S + reg * np.eye(glob.size), lower=True, check_finite=False) if glob.size else None

        def solve_once(h: FloatArray) -> FloatArray:
            hg = h[glob].copy()
            for LOC, NZ, Minv, Bn in parts:
                u = (Minv @ h[LOC][:, :, None])  # (B, a, 1)
                np.add.at(hg, NZ, -(np.swapaxes(Bn, 1, 2) @ u)[:, :, 0])
            dyg = sla.cho_solve(Fs, hg, check_finite=False) if Fs is not None else hg
            dy = np.zeros(self.m)
            dy[glob] = dyg
            for LOC, NZ, Minv, Bn in parts:
                rhs = h[LOC] - (Bn @ dyg[NZ][:, :, None])[:, :, 0]
                dy[LOC] = (Minv @ rhs[:, :, None])[:, :, 0]
            return dy

        def solve(h: FloatArray) -> FloatArray:
            # Two steps of iterative refinement against the unregularized M.
            dy = solve_once(h)
            for _ in range(2):
                dy = dy + solve_once(h - M @ dy)
            return dy

        return solve

    # ---- the iteration -----------------------------------------------------------------------------
    def _start(self) -> tuple[list[FloatArray], list[FloatArray]]:
        """X = ξI, Z = ηI per block (SDPT3's choice of ξ, η)."""
        C = self.slack(np.zeros(self.m))
        norms = [np.max(np.linalg.norm(g.A, axis=(2, 3))) for g in self.groups]
        if self.cp is not None:
            norms.append(max(float(np.linalg.norm(self.cp.H, 2)) ** 2, float(np.max(np.abs(self.cp.d_coef),
                                                                                     initial=0.0))))
        if self.lin is not None:
            norms.append(float(np.max(np.abs(self.lin.A))))
        bmax = float(np.max(np.abs(self.b), initial=0.0))
        X, Z = [], []
        for Cb, an in zip(C, norms, strict=True):
            n = Cb.shape[1]
            xi = max(10.0, np.sqrt(n), np.sqrt(n) * (1 + bmax) / (1 + an))
            eta = max(10.0, np.sqrt(n), an, float(np.max(np.linalg.norm(Cb, axis=(1, 2)))))
            X.append(np.broadcast_to(xi * np.eye(n), Cb.shape).copy())
            Z.append(np.broadcast_to(eta * np.eye(n), Cb.shape).copy())
        return X, Z

    def _direction(self, it: _Iterate, sigma_mu: float, corr: list[FloatArray] | None
                   ) -> tuple[FloatArray, list[FloatArray], list[FloatArray]]:
        """(Δy, ΔX, ΔZ) of the HKM direction, with Mehrotra's corrector ``corr`` = ΔX_aΔZ_a.

        T = σμZ⁻¹ − X R_d Z⁻¹ − ΔX_aΔZ_aZ⁻¹ − X;  M Δy = r_p − 𝒜(T);  ΔZ = R_d − 𝒜ᵀ(Δy);
        ΔX = sym(T + X 𝒜ᵀ(Δy) Z⁻¹)  (so that 𝒜(ΔX) = r_p and X ΔZ + ΔX Z = σμI − XZ − ΔX_aΔZ_a).
        """
        T = [sigma_mu * Zi - xrz - X for Zi, xrz, X in zip(it.Zi, it.XRZ, it.X, strict=True)]
        if corr is not None:
            T = [Tb - P @ Zi for Tb, P, Zi in zip(T, corr, it.Zi, strict=True)]
        dy = it.solve(it.rp - self.op(T))
        A = self.slack(dy, with_C=False)  # −𝒜ᵀ(Δy)
        dZ = [R + Ab for R, Ab in zip(it.Rd, A, strict=True)]
        dX = [_sym(Tb - X @ Ab @ Zi) for Tb, X, Ab, Zi in zip(T, it.X, A, it.Zi, strict=True)]
        # Near the optimum M is ill-conditioned and 𝒜(ΔX) = r_p holds only to ε‖M‖‖Δy‖, which
        # stalls the primal residual; remove the defect e = 𝒜(ΔX) − r_p by the least-norm
        # correction −𝒜ᵀ((𝒜𝒜ᵀ)⁻¹e) (𝒜𝒜ᵀ is fixed and well conditioned, factored once).
        E = self.slack(self.gram(self.op(dX) - it.rp), with_C=False)
        dX = [d + e for d, e in zip(dX, E, strict=True)]
        return dy, dX, dZ

    def run(self, tol: float, max_iterations: int) -> SdpResult:
        t0 = time.perf_counter()
        b = self.b
        C = self.slack(np.zeros(self.m))
        normC = np.sqrt(_inner(C, C))
        normb = float(np.linalg.norm(b))
        X, Z = self._start()
        ones = [np.broadcast_to(np.eye(x.shape[1]), x.shape) for x in X]
        self.gram = self.factor(self.schur(ones, ones))  # 𝒜𝒜ᵀ
        y = np.zeros(self.m)
        status = "not_converged"
        res = (np.inf, np.inf, np.inf)
        pobj = dobj = np.nan
        x0norm = np.sqrt(_inner(X, X))
        iterations = 0
        while iterations < max_iterations:
            iterations += 1
            Rd = [S - Zb for S, Zb in zip(self.slack(y), Z, strict=True)]
            rp = b - self.op(X)
            mu = _inner(X, Z) / self.nu
            pobj = _inner(X, C)
            dobj = float(b @ y)
            res = (float(np.linalg.norm(rp)) / (1 + normb), np.sqrt(_inner(Rd, Rd)) / (1 + normC),
                   abs(pobj - dobj) / (1 + abs(pobj) + abs(dobj)))
            if max(res) < tol:
                status = "optimal"
                break
            if np.sqrt(_inner(X, X)) > 1e10 * x0norm and pobj < 0 and res[1] > tol:
                status = "infeasible"  # X runs along a ray with 𝒜(X) = 0, ⟨C, X⟩ < 0: the LMI has no solution
                break
            try:
                Zi = [_chol_inv(Zb) for Zb in Z]
                it = _Iterate(X, Zi, Rd, rp, [Xb @ R @ Zb for Xb, R, Zb in zip(X, Rd, Zi, strict=True)],
                              self.factor(self.schur(X, Zi)))
                # predictor (σ = 0), then Mehrotra's σ = (μ_aff/μ)³ and the corrector
                _dy, aX, aZ = self._direction(it, 0.0, None)
                ap, ad = min(1.0, _steps(X, aX)), min(1.0, _steps(Z, aZ))
                mu_aff = _inner([Xb + ap * d for Xb, d in zip(X, aX, strict=True)],
                                [Zb + ad * d for Zb, d in zip(Z, aZ, strict=True)]) / self.nu
                sigma = min(1.0, max(0.0, (mu_aff / mu) ** 3))
                dy, dX, dZ = self._direction(it, sigma * mu, [p @ q for p, q in zip(aX, aZ, strict=True)])
                ap, ad = _steps(X, dX), _steps(Z, dZ)
                if min(ap, ad) < CENTERING_SAFEGUARD:
                    # The corrector lost centrality (short steps): take a centering step instead.
                    dy, dX, dZ = self._direction(it, max(sigma, 0.5) * mu, None)
                    ap, ad = _steps(X, dX), _steps(Z, dZ)
            except np.linalg.LinAlgError:
                break
            ap = min(1.0, STEP_FRACTION * ap)
            ad = min(1.0, STEP_FRACTION * ad)
            if ap < 1e-10 and ad < 1e-10:
                break
            X = [Xb + ap * d for Xb, d in zip(X, dX, strict=True)]
            Z = [Zb + ad * d for Zb, d in zip(Z, dZ, strict=True)]
            y = y + ad * dy
        if status == "not_converged" and max(res) < INACCURATE_TOLERANCE:
            status = "optimal_inaccurate"
        return SdpResult(status, y, iterations, time.perf_counter() - t0, -dobj, -pobj, res)


@dataclass
class _Iterate:
    """What both directions of one iteration share."""

    X: list[FloatArray]
    Zi: list[FloatArray]
    Rd: list[FloatArray]
    rp: FloatArray
    XRZ: list[FloatArray]
    solve: Callable[[FloatArray], FloatArray]


def _inner(A: list[FloatArray], B: list[FloatArray]) -> float:
    return float(sum(np.einsum("bij,bij->", a, b) for a, b in zip(A, B, strict=True)))


def _steps(X: list[FloatArray], dX: list[FloatArray]) -> float:
    """Largest α ≤ ∞ with every X + α dX ⪰ 0."""
    return min([_max_step(Xb, d) for Xb, d in zip(X, dX, strict=True)] + [np.inf])


def _svec_index(n: int) -> tuple[IntArray, IntArray, FloatArray]:
    """Rows, columns and weights of Clarabel's PSD-triangle vector (upper triangle by columns, √2 off it)."""
    rows, cols = [], []
    for j in range(n):
        for i in range(j + 1):
            rows.append(i)
            cols.append(j)
    r, c = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    return r, c, np.where(r == c, 1.0, np.sqrt(2.0))


_CLARABEL_STATUS = {"Solved": "optimal", "AlmostSolved": "optimal_inaccurate", "PrimalInfeasible": "infeasible",
                    "AlmostPrimalInfeasible": "infeasible_inaccurate", "DualInfeasible": "unbounded",
                    "AlmostDualInfeasible": "unbounded_inaccurate"}


def solve_with_clarabel(sdp: StructuredSdp) -> SdpResult:
    """The same problem handed to Clarabel (the fallback of :meth:`StructuredSdp.solve`).

    Clarabel's KKT system holds a dense block per PSD cone of its triangle size squared, so this
    is for small coupling blocks (r up to a few tens); the structured method is for the large ones.
    """
    import clarabel
    import scipy.sparse as sp

    t0 = time.perf_counter()
    cols_A: list[sp.csc_matrix] = []
    b_parts: list[FloatArray] = []
    cones = []

    def add_psd(C: FloatArray, var: IntArray, mats: FloatArray) -> None:
        n = C.shape[0]
        r, c, w = _svec_index(n)  # var: variable indices, mats: their (k, n, n) matrices
        # s = svec(C − Σ y_k A_k) ⪰ 0  ⟺  (svec A_k) y + s = svec C
        vals = mats[:, r, c] * w[None, :]  # (k, tri)
        blk = sp.coo_matrix((vals.ravel(), (np.tile(np.arange(r.size), var.size), np.repeat(var, r.size))),
                            shape=(r.size, sdp.m))
        cols_A.append(blk.tocsc())
        b_parts.append(C[r, c] * w)
        cones.append(clarabel.PSDTriangleConeT(n))

    for ix, C, A in sdp.dense:
        add_psd(C, ix, A)
    if sdp.coupling is not None:
        cp = sdp.coupling
        n = cp.H.shape[1]
        qw = cp.q_w

        def coupling_mats() -> tuple[IntArray, FloatArray]:
            Hq_a, Hq_b = cp.H[:, cp.q_a], cp.H[:, cp.q_b]  # r × m_q
            mq = qw[:, None, None] * (np.einsum("rk,sk->krs", Hq_a, Hq_b) + np.einsum("rk,sk->krs", Hq_b, Hq_a))
            G = cp.G
            md = cp.d_coef[:, None, None] * np.einsum("rg,rs->grs", G[:, cp.d_group], np.eye(G.shape[0]))
            return np.concatenate([cp.q_var, cp.d_var]), np.concatenate([mq, md])

        del n
        add_psd(cp.C, *coupling_mats())
    if sdp.linear is not None:
        cols_A.append(sp.csc_matrix(sdp.linear.A))
        b_parts.append(sdp.linear.c)
        cones.insert(len(cones), clarabel.NonnegativeConeT(sdp.linear.c.size))
    A = sp.vstack(cols_A).tocsc()
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(sp.csc_matrix((sdp.m, sdp.m)), np.asarray(sdp.c, dtype=float), A,
                                    np.concatenate(b_parts), cones, settings)
    sol = solver.solve()
    name = str(sol.status).split(".")[-1]
    status = _CLARABEL_STATUS.get(name, name.lower())
    y = np.asarray(sol.x, dtype=float)
    return SdpResult(status, y, int(sol.iterations), time.perf_counter() - t0, float(sol.obj_val),
                     float(getattr(sol, "obj_val_dual", np.nan)), (np.nan, np.nan, np.nan))
