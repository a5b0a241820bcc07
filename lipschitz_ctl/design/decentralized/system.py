"""The large-scale interconnected system (3.1) and its assumptions A3.1/A3.2.

A large-scale system is N subsystems

    ẋᵢ = Aᵢxᵢ + Bᵢuᵢ + hᵢ(t, x),   yᵢ = Cᵢxᵢ                      (3.1)

whose interconnections obey the quadratic bound (3.2)
hᵢᵀhᵢ ≤ αᵢ² xᵀHᵢᵀHᵢx with known αᵢ > 0 and bounding matrices Hᵢ acting on the
*whole* state x. Only the bound data (αᵢ, Hᵢ) enter the designs; the functions
hᵢ themselves live with the plant models (:mod:`lipschitz_ctl.models.large_scale`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from ...errors import AssumptionError, ValidationError
from ...validation import as_matrix, as_square, positive

FloatArray = NDArray[np.float64]

#: Relative tolerance of the PBH rank tests of A3.2.
PBH_RTOL = 1e-9


@dataclass(frozen=True)
class Subsystem:
    """One subsystem (Aᵢ, Bᵢ, Cᵢ) of (3.1) with its interconnection bound (αᵢ, Hᵢ) of (3.2).

    ``H`` has as many columns as the *overall* state (it bounds hᵢ by the
    whole x); this is checked by :class:`LargeScaleSystem`.
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    alpha: float
    H: FloatArray

    @property
    def n(self) -> int:
        """State dimension nᵢ."""
        return int(self.A.shape[0])

    @property
    def m(self) -> int:
        """Input dimension mᵢ."""
        return int(self.B.shape[1])

    @property
    def p(self) -> int:
        """Output dimension lᵢ."""
        return int(self.C.shape[0])

    @property
    def nu(self) -> float:
        """νᵢ = λ_max(HᵢᵀHᵢ) = ‖Hᵢ‖₂² of (3.52)."""
        return float(np.linalg.norm(self.H, 2)) ** 2


def pbh_margin(A: FloatArray, B: FloatArray) -> float:
    """Smallest σ_min([A − λI, B]) over the eigenvalues λ of A, relative to ‖[A, B]‖₂.

    Zero (to rounding) exactly when (A, B) is not controllable (PBH test);
    the observability margin of (C, A) is ``pbh_margin(A.T, C.T)``.
    """
    n = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(np.hstack([A, B]), 2)))
    worst = np.inf
    for lam in np.linalg.eigvals(A):
        s = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False)
        worst = min(worst, float(s[n - 1]) if s.size >= n else 0.0)
    return worst / scale


def _check_subsystem(index: int, sub: Subsystem, n_total: int) -> None:
    i = index + 1  # thesis numbering in messages
    if sub.B.shape[0] != sub.n:
        raise ValidationError(f"subsystem {i}: B must have {sub.n} rows (n_{i} = {sub.n}), got shape {sub.B.shape}")
    if sub.C.shape[1] != sub.n:
        raise ValidationError(
            f"subsystem {i}: C must have {sub.n} columns (n_{i} = {sub.n}), got shape {sub.C.shape}"
        )
    if sub.H.shape[1] != n_total:
        raise ValidationError(
            f"subsystem {i}: H must have {n_total} columns (the overall state dimension, A3.1), "
            f"got shape {sub.H.shape}"
        )
    norm_h = float(np.linalg.norm(sub.H, 2))
    if norm_h == 0.0:
        raise AssumptionError("A3.1", f"subsystem {i}: bounding matrix H_{i} is zero (||H_{i}|| = 0)", index=i)
    ctrb = pbh_margin(sub.A, sub.B)
    if ctrb <= PBH_RTOL:
        raise AssumptionError(
            "A3.2 (controllability)",
            f"(A_{i}, B_{i}) is not controllable: PBH margin min_λ σ_min([A-λI, B])/||[A, B]|| = {ctrb:.3g} "
            f"<= {PBH_RTOL:.0e}",
            index=i,
            margin=ctrb,
        )
    obsv = pbh_margin(sub.A.T, sub.C.T)
    if obsv <= PBH_RTOL:
        raise AssumptionError(
            "A3.2 (observability)",
            f"(C_{i}, A_{i}) is not observable: PBH margin min_λ σ_min([A-λI; C])/||[A; C]|| = {obsv:.3g} "
            f"<= {PBH_RTOL:.0e}",
            index=i,
            margin=obsv,
        )


@dataclass(frozen=True)
class LargeScaleSystem:
    """The overall system (3.1)/(3.7): validated subsystems and their bounds.

    Build it with :meth:`from_matrices`; direct construction skips validation.
    """

    subsystems: tuple[Subsystem, ...]
    offsets: tuple[int, ...] = field(default=())

    @classmethod
    def from_matrices(
        cls,
        A: Sequence[Any],
        B: Sequence[Any],
        C: Sequence[Any],
        alpha: Sequence[Any],
        H: Sequence[Any],
    ) -> LargeScaleSystem:
        """Validate and assemble N subsystems.

        Checks shapes, finiteness, αᵢ > 0 and Hᵢ ≠ 0 (A3.1), and
        controllability of (Aᵢ, Bᵢ) and observability of (Cᵢ, Aᵢ) by the PBH
        test (A3.2). A3.2's "Aᵢ stable" is *not* required here: the ARE route
        checks it (or uses the pre-feedback of Remark 3.7) and the LMI route
        does not need it.

        Raises
        ------
        ValidationError
            Wrong shapes, NaN/Inf, lists of different lengths, αᵢ ≤ 0.
        AssumptionError
            A3.1 (Hᵢ = 0) or A3.2 (uncontrollable/unobservable subsystem), naming
            the subsystem and the PBH margin.
        """
        lengths = {len(A), len(B), len(C), len(alpha), len(H)}
        if len(lengths) != 1:
            raise ValidationError(
                f"A, B, C, alpha, H must list the same number of subsystems, got lengths "
                f"{[len(A), len(B), len(C), len(alpha), len(H)]}"
            )
        if len(A) == 0:
            raise ValidationError("a large-scale system needs at least one subsystem")
        subs = []
        for i, (a, b, c, al, h) in enumerate(zip(A, B, C, alpha, H, strict=True)):
            subs.append(
                Subsystem(
                    A=as_square(f"A_{i + 1}", a),
                    B=as_matrix(f"B_{i + 1}", b),
                    C=as_matrix(f"C_{i + 1}", c),
                    alpha=positive(f"alpha_{i + 1}", al),
                    H=as_matrix(f"H_{i + 1}", h),
                )
            )
        n_total = sum(s.n for s in subs)
        for i, s in enumerate(subs):
            _check_subsystem(i, s, n_total)
        offsets = tuple(int(v) for v in np.cumsum([0] + [s.n for s in subs]))
        return cls(tuple(subs), offsets)

    # -- sizes ---------------------------------------------------------------
    @property
    def N(self) -> int:
        """Number of subsystems."""
        return len(self.subsystems)

    @property
    def n(self) -> int:
        """Overall state dimension Σnᵢ."""
        return self.offsets[-1]

    def block(self, i: int) -> slice:
        """Slice of the overall state x holding xᵢ."""
        return slice(self.offsets[i], self.offsets[i + 1])

    # -- bound data ----------------------------------------------------------
    @property
    def alphas(self) -> FloatArray:
        """(α₁, …, α_N)."""
        return np.array([s.alpha for s in self.subsystems])

    @property
    def nus(self) -> FloatArray:
        """(ν₁, …, ν_N), νᵢ = λ_max(HᵢᵀHᵢ) (3.52)."""
        return np.array([s.nu for s in self.subsystems])

    def gamma_are(self) -> float:
        """γ of the ARE route: γ² = Σ 2αᵢ²νᵢ (3.53)."""
        return float(np.sqrt(np.sum(2.0 * self.alphas**2 * self.nus)))

    def gamma_sq_matrix(self, alphas: FloatArray | None = None) -> FloatArray:
        """ΓᵀΓ = Σ αᵢ²HᵢᵀHᵢ (3.9), for the system's αᵢ or the given ones."""
        al = self.alphas if alphas is None else np.asarray(alphas, dtype=float)
        out = np.zeros((self.n, self.n))
        for a, s in zip(al, self.subsystems, strict=True):
            out += a**2 * (s.H.T @ s.H)
        return out

    def with_alphas(self, alphas: Sequence[float] | FloatArray | float) -> LargeScaleSystem:
        """The same system with other interconnection bounds αᵢ (a scalar sets all)."""
        al = np.broadcast_to(np.asarray(alphas, dtype=float), (self.N,))
        subs = tuple(
            Subsystem(s.A, s.B, s.C, positive(f"alpha_{i + 1}", a), s.H)
            for i, (s, a) in enumerate(zip(self.subsystems, al, strict=True))
        )
        return LargeScaleSystem(subs, self.offsets)

    # -- block-diagonal assembly (3.7) ----------------------------------------
    @property
    def A_D(self) -> FloatArray:
        """diag(A₁, …, A_N) of (3.7)."""
        return np.asarray(sla.block_diag(*[s.A for s in self.subsystems]), dtype=float)

    @property
    def B_D(self) -> FloatArray:
        """diag(B₁, …, B_N) of (3.7)."""
        return np.asarray(sla.block_diag(*[s.B for s in self.subsystems]), dtype=float)

    @property
    def C_D(self) -> FloatArray:
        """diag(C₁, …, C_N) of (3.7)."""
        return np.asarray(sla.block_diag(*[s.C for s in self.subsystems]), dtype=float)

    @property
    def H_stack(self) -> FloatArray:
        """[H₁; …; H_N] (rows of all bounding matrices)."""
        return np.vstack([s.H for s in self.subsystems])


def block_diag_of(blocks: Sequence[FloatArray]) -> FloatArray:
    """diag(X₁, …, X_N) as a dense array (K_D (3.12), L_D (3.13))."""
    return np.asarray(sla.block_diag(*blocks), dtype=float)


def split_block_diag(M: Any, rows: Sequence[int], cols: Sequence[int], *, name: str) -> list[FloatArray]:
    """Cut a block-diagonal matrix into its diagonal blocks, refusing non-zero off-diagonal entries.

    Used to read decentralized gains K_D (3.12) / L_D (3.13): a gain that
    couples subsystems is not decentralized.

    Raises
    ------
    ValidationError
        Wrong overall shape, or an off-diagonal entry larger than 1e-12·‖M‖.
    """
    Mm = as_matrix(name, M, rows=int(sum(rows)), cols=int(sum(cols)))
    r_off = np.cumsum([0, *rows])
    c_off = np.cumsum([0, *cols])
    mask = np.zeros(Mm.shape, dtype=bool)
    blocks = []
    for i in range(len(rows)):
        rs, cs = slice(r_off[i], r_off[i + 1]), slice(c_off[i], c_off[i + 1])
        mask[rs, cs] = True
        blocks.append(Mm[rs, cs].copy())
    off = float(np.max(np.abs(Mm[~mask]))) if np.any(~mask) else 0.0
    if off > 1e-12 * max(1.0, float(np.max(np.abs(Mm)))):
        raise ValidationError(
            f"{name} is not block diagonal (decentralized) for subsystem sizes rows={list(rows)}, "
            f"cols={list(cols)}: largest off-diagonal entry {off:.3g}"
        )
    return blocks
