"""What is known about Φ, and the quadratic constraints each method derives from it.

A nonlinearity Φ: ℝⁿ → ℝⁿ of ẋ = Ax + Bu + Φ(x), y = Cx is described by
:class:`NonlinearityBounds` at *unit scale*; every method certifies the family
s·Φ for a scale s ≥ 0 (for Example 2.1, Φ = [0, 0, 0, −sin x₃] and s = γ, the
thesis's Lipschitz constant). Three descriptions, from coarse to fine:

``lipschitz``
    ‖Φ(x) − Φ(y)‖ ≤ ℓ‖x − y‖ (A2.1, (2.2)) — Thau's condition as used by
    Rajamani (1998).
``structured``
    Per-entry Jacobian bounds aᵢⱼ ≤ ∂Φᵢ/∂xⱼ ≤ bᵢⱼ on a convex region. By the
    differential mean value theorem (Zemouche & Boutayeb 2009/2013;
    Phanomchoeng & Rajamani 2010), Φ(x) − Φ(y) = H(x − y) with H in the box
    (hᵢⱼ ∈ [aᵢⱼ, bᵢⱼ], one intermediate point per row), so Φ is a polytopic
    LPV term: vertex form for synthesis, one sector constraint per entry for
    analysis.
``one-sided``
    One-sided Lipschitz ⟨Φ(x) − Φ(y), x − y⟩ ≤ ρ‖x − y‖² and quadratic
    inner-boundedness ‖Φ(x) − Φ(y)‖² ≤ β‖x − y‖² + ψ⟨x − y, Φ(x) − Φ(y)⟩
    (Abbaszadeh & Marquez 2010, Automatica 46:1227).

A Jacobian box implies the other two: ℓ = ‖M‖₂ with Mᵢⱼ = max(|aᵢⱼ|, |bᵢⱼ|)
(‖H‖₂ ≤ ‖|H|‖₂ ≤ ‖M‖₂ for every H in the box), ρ = max over the box's
vertices of λ_max(sym H) and β(ψ) = max over vertices of λ_max(HᵀH − ψ sym H)
(both are convex in H, so their maximum over the box is at a vertex).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ...errors import ValidationError
from ...validation import as_square, positive

FloatArray = NDArray[np.float64]
Method = Literal["lipschitz", "structured", "one-sided"]
METHODS: tuple[Method, ...] = ("lipschitz", "structured", "one-sided")

#: Largest number of uncertain Jacobian entries enumerated by vertices (2^q LMIs).
MAX_VERTEX_ENTRIES = 10


def _sym(M: FloatArray) -> FloatArray:
    return 0.5 * (M + M.T)


@dataclass(frozen=True)
class NonlinearityBounds:
    """Bounds on a unit-scale Φ: any of a Jacobian box, a Lipschitz constant, OSL/QIB constants.

    Parameters
    ----------
    n
        State dimension.
    jacobian_lower, jacobian_upper
        Per-entry bounds of ∂Φ/∂x (n×n, lower ≤ upper); entries with both
        bounds 0 are structurally zero.
    lipschitz
        ℓ of ‖Φ(x) − Φ(y)‖ ≤ ℓ‖x − y‖ (derived from the box if not given).
    one_sided
        ρ of the one-sided Lipschitz condition (derived from the box if not given).
    qib_beta, qib_psi
        β, ψ of quadratic inner-boundedness (β derived from the box for the
        given ψ, default ψ = 0, if not given).
    source
        How the bounds were obtained (for reports).
    """

    n: int
    jacobian_lower: FloatArray | None = None
    jacobian_upper: FloatArray | None = None
    lipschitz: float | None = None
    one_sided: float | None = None
    qib_beta: float | None = None
    qib_psi: float = 0.0
    source: str = "declared"
    _entries: tuple[tuple[int, int], ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        if (self.jacobian_lower is None) != (self.jacobian_upper is None):
            raise ValidationError("give both jacobian_lower and jacobian_upper, or neither")
        if self.jacobian_lower is not None and self.jacobian_upper is not None:
            lo = as_square("jacobian_lower", self.jacobian_lower, n=self.n)
            hi = as_square("jacobian_upper", self.jacobian_upper, n=self.n)
            bad = np.argwhere(lo > hi)
            if bad.size:
                i, j = (int(v) for v in bad[0])
                raise ValidationError(
                    f"Jacobian bounds need lower <= upper: entry ({i}, {j}) has {lo[i, j]:.6g} > {hi[i, j]:.6g}"
                )
            object.__setattr__(self, "jacobian_lower", lo)
            object.__setattr__(self, "jacobian_upper", hi)
            entries = tuple((int(i), int(j)) for i, j in np.argwhere((lo != 0) | (hi != 0)))
            object.__setattr__(self, "_entries", entries)
        if self.lipschitz is not None:
            object.__setattr__(self, "lipschitz", positive("lipschitz", self.lipschitz, allow_zero=True))
        if self.qib_beta is not None:
            object.__setattr__(self, "qib_beta", positive("qib_beta", self.qib_beta, allow_zero=True))
        if not any(x is not None for x in (self.jacobian_lower, self.lipschitz, self.qib_beta)):
            raise ValidationError("a nonlinearity needs a Jacobian box, a Lipschitz constant or QIB constants")

    # ------------------------------------------------------------------ derived constants

    @property
    def has_jacobian(self) -> bool:
        return self.jacobian_lower is not None

    @property
    def entries(self) -> tuple[tuple[int, int], ...]:
        """(row, column) of every Jacobian entry that is not structurally zero."""
        return self._entries

    def _box(self) -> tuple[FloatArray, FloatArray]:
        if self.jacobian_lower is None or self.jacobian_upper is None:
            raise ValidationError("the structured method needs per-entry Jacobian bounds (none were given)")
        return self.jacobian_lower, self.jacobian_upper

    def vertices(self, scale: float = 1.0) -> Iterator[FloatArray]:
        """The 2^q vertices s·H_v of the Jacobian box (q uncertain entries; fixed entries once).

        Raises
        ------
        ValidationError
            More than :data:`MAX_VERTEX_ENTRIES` uncertain entries.
        """
        lo, hi = self._box()
        free = [(i, j) for i, j in self.entries if lo[i, j] != hi[i, j]]
        if len(free) > MAX_VERTEX_ENTRIES:
            raise ValidationError(
                f"{len(free)} uncertain Jacobian entries give 2^{len(free)} vertices; at most "
                f"{MAX_VERTEX_ENTRIES} are enumerated (use the lipschitz or one-sided method)"
            )
        base = scale * lo.copy()
        for choice in itertools.product((0, 1), repeat=len(free)):
            H = base.copy()
            for (i, j), c in zip(free, choice, strict=True):
                H[i, j] = scale * (hi[i, j] if c else lo[i, j])
            yield H

    def lipschitz_constant(self) -> float:
        """ℓ (given, or ‖M‖₂ with Mᵢⱼ = max(|aᵢⱼ|, |bᵢⱼ|) from the box)."""
        if self.lipschitz is not None:
            return self.lipschitz
        lo, hi = self._box() if self.has_jacobian else (None, None)
        if lo is None or hi is None:
            if self.qib_beta is not None:  # QIB with ψ: ‖Δ‖ ≤ (|ψ| + √(ψ² + 4β))/2 ‖Δx‖
                return 0.5 * (abs(self.qib_psi) + float(np.sqrt(self.qib_psi**2 + 4 * self.qib_beta)))
            raise ValidationError("no Lipschitz constant and no Jacobian box")
        return float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi)), 2))

    def lipschitz_transformed(self, T: FloatArray) -> float:
        """Lipschitz constant of x ↦ T⁻¹Φ(Tx) (γ′ of (2.46)/(2.54)): max over vertices of ‖T⁻¹HT‖₂.

        Without a box: ‖T⁻¹‖·ℓ·‖T‖ (a valid, coarser bound).
        """
        Ti = np.linalg.inv(T)
        if not self.has_jacobian:
            return float(np.linalg.norm(Ti, 2) * self.lipschitz_constant() * np.linalg.norm(T, 2))
        return max(float(np.linalg.norm(Ti @ H @ T, 2)) for H in self.vertices())

    def input_selector(self) -> FloatArray:
        """S with ‖Φ(x) − Φ(y)‖ ≤ ℓ_S‖S(x − y)‖: the columns Φ depends on (identity without a box)."""
        if not self.has_jacobian:
            return np.eye(self.n)
        cols = sorted({j for _i, j in self.entries})
        return np.eye(self.n)[cols] if cols else np.zeros((1, self.n))

    def selected_lipschitz(self) -> float:
        """ℓ_S = ‖M[:, cols]‖₂ for the selector S of :meth:`input_selector` (ℓ without a box)."""
        if not self.has_jacobian:
            return self.lipschitz_constant()
        lo, hi = self._box()
        cols = sorted({j for _i, j in self.entries})
        if not cols:
            return 0.0
        return float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))[:, cols], 2))

    def one_sided_constant(self) -> float:
        """ρ (given, or max over the box's vertices of λ_max(sym H))."""
        if self.one_sided is not None:
            return self.one_sided
        if not self.has_jacobian:
            return self.lipschitz_constant()  # ⟨Δ, Δx⟩ ≤ ‖Δ‖‖Δx‖ ≤ ℓ‖Δx‖²
        return max(float(np.max(np.linalg.eigvalsh(_sym(H)))) for H in self.vertices())

    def qib(self) -> tuple[float, float]:
        """(β, ψ) of quadratic inner-boundedness (β from the box for the given ψ if not declared)."""
        psi = self.qib_psi
        if self.qib_beta is not None:
            return self.qib_beta, psi
        if not self.has_jacobian:
            return self.lipschitz_constant() ** 2, 0.0 if psi == 0 else psi
        beta = max(float(np.max(np.linalg.eigvalsh(H.T @ H - psi * _sym(H)))) for H in self.vertices())
        return max(beta, 0.0), psi

    def available_methods(self) -> tuple[Method, ...]:
        """Methods these bounds support (structured needs the box)."""
        return tuple(m for m in METHODS if m != "structured" or self.has_jacobian)

    def summary(self) -> dict[str, object]:
        """JSON-able description of the unit-scale bounds."""
        out: dict[str, object] = {"source": self.source, "lipschitz": self.lipschitz_constant()}
        if self.has_jacobian:
            lo, hi = self._box()
            out["jacobian_entries"] = [
                {"row": i, "col": j, "lower": float(lo[i, j]), "upper": float(hi[i, j])} for i, j in self.entries
            ]
        try:
            out["one_sided"] = self.one_sided_constant()
            beta, psi = self.qib()
            out["qib_beta"], out["qib_psi"] = beta, psi
        except ValidationError:
            pass
        return out
