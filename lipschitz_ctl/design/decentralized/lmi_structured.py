"""The two LMI steps (3.40)/(3.41) (or (3.28)/(3.29)) in an exactly equivalent per-subsystem form.

Both steps have the arrow structure

    [[T, −K],                 T = diag(Tᵢ) (one block per subsystem, variables of subsystem i only),
     [−Kᵀ, G]]  ⪰ 0,          G = diag(gⱼ) on the r stacked bounding rows, K's block row i = Uᵢ H′ᵢᵀ,

(the negated left-hand side of F_opt ⪯ −m₁I, resp. of the Step-2 matrix ⪯ −m₂I),
where H′ᵢ = H_stack[:, block i] (r × nᵢ): Step 1 has Tᵢ = −(W′_Cᵢ + m₁I), Uᵢ = Yᵢ,
gⱼ = γⱼ − m₁ (3.28); Step 2 has Tᵢ the (xᵢ, oᵢ, qᵢ) block of (3.29) + m₂I negated,
Uᵢ = [βᵢYᵢ; 0; 0], gⱼ = βⱼγⱼ − m₂. By the Schur complement this is T ⪰ 0 and
G ⪰ Σᵢ H′ᵢ (UᵢᵀTᵢ⁻¹Uᵢ) H′ᵢᵀ, and since every term factors through H′ᵢ it is
equivalent (exactly, not a relaxation) to: there are symmetric Qᵢ (nᵢ × nᵢ) with

    [[Tᵢ, Uᵢ], [Uᵢᵀ, Qᵢ]] ⪰ 0   for every i,      G − Σᵢ H′ᵢ Qᵢ H′ᵢᵀ ⪰ 0

(⇐: Qᵢ ⪰ UᵢᵀTᵢ⁻¹Uᵢ; ⇒: take Qᵢ = UᵢᵀTᵢ⁻¹Uᵢ). The (n + r)- and (3n + r)-sized
LMIs become N blocks of size 2nᵢ (resp. 4nᵢ) and one r × r block, with the same
feasible set and objective in the thesis's variables, hence the same optimum.
The blocks are solved by :mod:`.structured_sdp`; the callers re-check the result
by eigenvalues of the assembled (3.28)/(3.29) and (3.21).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np
from numpy.typing import NDArray

from .structured_sdp import CouplingBlock, LinearBlock, SdpResult, StructuredSdp
from .system import LargeScaleSystem

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Singular values of H′ᵢ below this fraction of the largest count as zero.
RANK_RTOL = 1e-10


class _Vars:
    """Allocates variable indices; symmetric k × k matrices take the k(k+1)/2 entries a ≤ b."""

    def __init__(self) -> None:
        self.m = 0

    def take(self, count: int) -> IntArray:
        ix = np.arange(self.m, self.m + count, dtype=np.int64)
        self.m += count
        return ix


def _sym_pairs(k: int) -> tuple[IntArray, IntArray]:
    a, b = np.triu_indices(k)
    return a.astype(np.int64), b.astype(np.int64)


def _sym_of(v: FloatArray, k: int) -> FloatArray:
    X = np.zeros((k, k))
    a, b = np.triu_indices(k)
    X[a, b] = v
    X[b, a] = v
    return X


@dataclass(frozen=True)
class _Layout:
    """Where each matrix lives in a block's local variable vector."""

    parts: tuple[tuple[str, int, int, int, bool], ...]  # name, start, rows, cols, symmetric

    @staticmethod
    def of(spec: Sequence[tuple[str, int, int, bool]]) -> _Layout:
        parts, off = [], 0
        for name, rows, cols, symmetric in spec:
            size = rows * (rows + 1) // 2 if symmetric else rows * cols
            parts.append((name, off, rows, cols, symmetric))
            off += size
        return _Layout(tuple(parts))

    def unpack(self, v: FloatArray) -> dict[str, FloatArray]:
        out = {}
        for name, start, rows, cols, symmetric in self.parts:
            if symmetric:
                out[name] = _sym_of(v[start : start + rows * (rows + 1) // 2], rows)
            else:
                out[name] = v[start : start + rows * cols].reshape(rows, cols)
        return out


def _shifted(v: FloatArray, k: int, d: float) -> FloatArray:
    """X − dI for the symmetric X of the local vector (Yᵢ ⪰ dI, P_oᵢ ⪰ dI)."""
    return _sym_of(v, k) - d * np.eye(k)


def _inverse_bound(v: FloatArray, k: int, d: float) -> FloatArray:
    """[[X, I], [I, κI]] − dI (the negated (3.38)/(3.39) bound on X⁻¹); v = (X entries, κ)."""
    return np.block([[_sym_of(v[:-1], k), np.eye(k)], [np.eye(k), v[-1] * np.eye(k)]]) - d * np.eye(2 * k)


def _norm_bound(v: FloatArray, rows: int, k: int, d: float, transposed: bool) -> FloatArray:
    """[[κI, −G], [−Gᵀ, I]] − dI (the negated (3.38)/(3.39) bound on G); G = M̄ᵢ, or N_Dᵢᵀ if ``transposed``."""
    G = v[:-1].reshape(k, rows).T if transposed else v[:-1].reshape(rows, k)
    return np.block([[v[-1] * np.eye(rows), -G], [-G.T, np.eye(k)]]) - d * np.eye(rows + k)


def _offsets(sizes: Sequence[int]) -> IntArray:
    return np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)


def factor_bounding_rows(system: LargeScaleSystem) -> tuple[list[FloatArray], list[FloatArray]]:
    """H′ᵢ = FᵢRᵢ with Fᵢ (r × ρᵢ) of full column rank and orthonormal rows Rᵢ (ρᵢ × nᵢ), by SVD.

    With H′ᵢ of rank ρᵢ < nᵢ (fewer bounding rows than states) a full nᵢ × nᵢ Qᵢ would be
    unbounded along the null space of H′ᵢ; Qᵢ is taken ρᵢ × ρᵢ instead (Qᵢ ↦ RᵢQᵢRᵢᵀ is exact).
    """
    ns = [s.n for s in system.subsystems]
    off = _offsets(ns)
    Hs = system.H_stack
    Fs, Rs = [], []
    for i in range(len(ns)):
        U, sv, Vt = np.linalg.svd(Hs[:, off[i] : off[i + 1]], full_matrices=False)
        rank = int(np.sum(sv > RANK_RTOL * sv[0])) if sv.size and sv[0] > 0 else 0
        Fs.append(U[:, :rank] * sv[:rank])
        Rs.append(Vt[:rank])
    return Fs, Rs


def _coupling(system: LargeScaleSystem, F: Sequence[FloatArray], Q_ix: Sequence[IntArray], d_ix: IntArray,
              d_coef: FloatArray, margin: float) -> CouplingBlock:
    """G − Σᵢ FᵢQᵢFᵢᵀ with G = diag over the row groups of (coefᵢ·yᵢ) − margin·I."""
    ns = [f.shape[1] for f in F]
    rs = [s.H.shape[0] for s in system.subsystems]
    off = _offsets(ns)
    qa, qb, qv = [], [], []
    for i, k in enumerate(ns):
        a, b = _sym_pairs(k)
        qa.append(a + off[i])
        qb.append(b + off[i])
        qv.append(Q_ix[i])
    r = int(sum(rs))
    return CouplingBlock(
        C=-margin * np.eye(r),
        H=np.hstack(list(F)),
        q_var=np.concatenate(qv),
        q_a=np.concatenate(qa),
        q_b=np.concatenate(qb),
        d_var=np.asarray(d_ix, dtype=np.int64),
        d_group=np.arange(len(rs), dtype=np.int64),
        d_coef=-np.asarray(d_coef, dtype=float),
        row_group=np.repeat(np.arange(len(rs)), rs).astype(np.int64),
    )


@dataclass(frozen=True)
class Step1Result:
    """Y, M̄_D (blocks), γ and the solver's report of the reduced Step 1."""

    Y: tuple[FloatArray, ...]
    M_bar: tuple[FloatArray, ...]
    gamma: FloatArray
    sdp: SdpResult
    attempts: tuple[tuple[str, str], ...]
    solver: str


def step1_reduced(system: LargeScaleSystem, *, margin: float, definiteness: float, bounded: bool,
                  alpha_bar: float) -> Step1Result:
    """Step 1 (3.28), or (3.40) with (3.36)/(3.38), in the per-subsystem form of this module."""
    subs = system.subsystems
    N, d = system.N, definiteness
    F, R = factor_bounding_rows(system)
    rho = [f.shape[1] for f in F]
    V = _Vars()
    Y_ix = [V.take(s.n * (s.n + 1) // 2) for s in subs]
    M_ix = [V.take(s.m * s.n) for s in subs]
    Q_ix = [V.take(q * (q + 1) // 2) for q in rho]
    g_ix = V.take(N)
    kY_ix = V.take(N) if bounded else np.zeros(0, dtype=np.int64)
    kM_ix = V.take(N) if bounded else np.zeros(0, dtype=np.int64)
    c = np.zeros(V.m)
    c[g_ix] = 1.0
    c[kY_ix] = 1.0
    c[kM_ix] = 1.0
    sdp = StructuredSdp(V.m, c)
    for i, s in enumerate(subs):
        k, mi = s.n, s.m
        lay = _Layout.of([("Y", k, k, True), ("M", mi, k, False), ("Q", rho[i], rho[i], True)])

        def main(v: FloatArray, s=s, k=k, lay=lay, Ri=R[i]) -> FloatArray:
            x = lay.unpack(v)
            BM = s.B @ x["M"]
            W = x["Y"] @ s.A.T + s.A @ x["Y"] + BM + BM.T  # W′_Cᵢ of (3.27b)
            U = x["Y"] @ Ri.T
            return np.block([[-W - margin * np.eye(k), U], [U.T, x["Q"]]])

        sdp.add_dense(np.concatenate([Y_ix[i], M_ix[i], Q_ix[i]]), main)
        sdp.add_dense(Y_ix[i], partial(_shifted, k=k, d=d))
        if bounded:
            # (3.38): [[-Yᵢ, -I], [-I, -κ_Yᵢ I]] ⪯ -dI and [[-κ_Mᵢ I, M̄ᵢ], [M̄ᵢᵀ, -I]] ⪯ -dI
            sdp.add_dense(np.concatenate([Y_ix[i], kY_ix[i : i + 1]]), partial(_inverse_bound, k=k, d=d))
            sdp.add_dense(np.concatenate([M_ix[i], kM_ix[i : i + 1]]),
                          partial(_norm_bound, rows=mi, k=k, d=d, transposed=False))
    sdp.coupling = _coupling(system, F, Q_ix, g_ix, np.ones(N), margin)
    if bounded:
        A = np.zeros((N, V.m))
        A[np.arange(N), g_ix] = 1.0
        sdp.linear = LinearBlock(np.full(N, 1.0 / alpha_bar**2), A)  # (3.36) γᵢ ≤ 1/ᾱᵢ²
    res, attempts = sdp.solve_with_fallback()
    y = res.y
    Ys = tuple(_sym_of(y[ix], s.n) for ix, s in zip(Y_ix, subs, strict=True))
    Ms = tuple(y[ix].reshape(s.m, s.n) for ix, s in zip(M_ix, subs, strict=True))
    return Step1Result(Ys, Ms, np.asarray(y[g_ix], dtype=float), res, attempts, sdp.solved_by(res, attempts))


@dataclass(frozen=True)
class Step2Result:
    """P_o, N_D (blocks), β and the solver's report of the reduced Step 2."""

    P_o: tuple[FloatArray, ...]
    N_D: tuple[FloatArray, ...]
    beta: FloatArray
    sdp: SdpResult
    attempts: tuple[tuple[str, str], ...]
    solver: str


def step2_reduced(system: LargeScaleSystem, Y: Sequence[FloatArray], M_bar: Sequence[FloatArray],
                  gamma: FloatArray, K: Sequence[FloatArray], *, margin: float, definiteness: float,
                  bounded: bool, beta_bar: float) -> Step2Result:
    """Step 2 (3.29), or (3.41) with (3.37)/(3.39), in the per-subsystem form of this module.

    The Step-2 matrix is (3.27b) at Y′ = ΛY, M̄′ = ΛM̄, γ′ = Λγ (see :mod:`.lmi_route`).
    """
    subs = system.subsystems
    N, d = system.N, definiteness
    F, R = factor_bounding_rows(system)
    rho = [f.shape[1] for f in F]
    V = _Vars()
    P_ix = [V.take(s.n * (s.n + 1) // 2) for s in subs]
    N_ix = [V.take(s.n * s.p) for s in subs]
    Q_ix = [V.take(q * (q + 1) // 2) for q in rho]
    b_ix = V.take(N)
    kP_ix = V.take(N) if bounded else np.zeros(0, dtype=np.int64)
    kN_ix = V.take(N) if bounded else np.zeros(0, dtype=np.int64)
    c = np.zeros(V.m)
    c[b_ix] = 1.0
    c[kP_ix] = 1.0
    c[kN_ix] = 1.0
    sdp = StructuredSdp(V.m, c)
    for i, s in enumerate(subs):
        k, pi = s.n, s.p
        BM = s.B @ M_bar[i]
        W1 = Y[i] @ s.A.T + s.A @ Y[i] + BM + BM.T
        S1 = -s.B @ K[i]
        lay = _Layout.of([("P", k, k, True), ("N", k, pi, False), ("Q", rho[i], rho[i], True), ("b", 1, 1, False)])
        Z0 = np.zeros((k, rho[i]))
        I = np.eye(k)

        def main(v: FloatArray, s=s, k=k, lay=lay, W1=W1, S1=S1, YR=Y[i] @ R[i].T, Z0=Z0, I=I) -> FloatArray:
            x = lay.unpack(v)
            beta = x["b"][0, 0]
            NC = x["N"] @ s.C
            WO = s.A.T @ x["P"] + x["P"] @ s.A - NC - NC.T
            big = np.block([[beta * W1, S1, I], [S1.T, WO, x["P"]], [I, x["P"], -I]])
            T = -big - margin * np.eye(3 * k)
            U = np.vstack([beta * YR, Z0, Z0])
            return np.block([[T, U], [U.T, x["Q"]]])

        sdp.add_dense(np.concatenate([P_ix[i], N_ix[i], Q_ix[i], b_ix[i : i + 1]]), main)
        sdp.add_dense(P_ix[i], partial(_shifted, k=k, d=d))
        if bounded:
            # (3.39): [[-P_oᵢ, -I], [-I, -κ_Pᵢ I]] ⪯ -dI and [[-κ_Nᵢ I, N_Dᵢᵀ], [N_Dᵢ, -I]] ⪯ -dI
            sdp.add_dense(np.concatenate([P_ix[i], kP_ix[i : i + 1]]), partial(_inverse_bound, k=k, d=d))
            sdp.add_dense(np.concatenate([N_ix[i], kN_ix[i : i + 1]]),
                          partial(_norm_bound, rows=pi, k=k, d=d, transposed=True))
    sdp.coupling = _coupling(system, F, Q_ix, b_ix, np.asarray(gamma, dtype=float), margin)
    A = np.zeros((N, V.m))
    A[np.arange(N), b_ix] = -1.0
    sdp.linear = LinearBlock(np.full(N, -beta_bar), A)  # (3.37) βᵢ ≥ β̄ᵢ
    res, attempts = sdp.solve_with_fallback()
    y = res.y
    Ps = tuple(_sym_of(y[ix], s.n) for ix, s in zip(P_ix, subs, strict=True))
    Ns = tuple(y[ix].reshape(s.n, s.p) for ix, s in zip(N_ix, subs, strict=True))
    return Step2Result(Ps, Ns, np.asarray(y[b_ix], dtype=float), res, attempts, sdp.solved_by(res, attempts))
