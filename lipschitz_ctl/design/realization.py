"""Realization search for the Chapter 2 route: the similarity T the thesis leaves open (Sec. 2.7, Remark 2.4).

For x = Tx′ the conditions (2.48) and (2.56) read

    observer:    γ′² + η_o < δ²(A′, √(γ′²+ε_o)/‖C′‖ C′),  A′ = T⁻¹(A − L₁C)T, C′ = CT,
    controller:  γ′² + η_c < δ²(A′ᵀ, √(γ′²+η_c)/‖B′‖ B′ᵀ), A′ = T⁻¹(A − BK₁)T, B′ = T⁻¹B,

with γ′ the Lipschitz constant of T⁻¹Φ(T·) (2.46)/(2.54), here from the
Jacobian box (max over vertices of ‖T⁻¹HT‖). The margin δ² − (γ′² + η) is
invariant to T ↦ cT, so t₁ = 1 is fixed. :func:`search_realization`
maximizes it with scipy's Nelder–Mead, first over log-diagonal entries, then
over a general T = D(I + E) started at the best diagonal D with the
condition number held below ``cond_max`` by a penalty.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from ..errors import ValidationError
from .delta import delta
from .lmi.nonlinearity import NonlinearityBounds

FloatArray = NDArray[np.float64]
Side = Literal["observer", "controller"]


def route_margin(
    side: Side,
    A_pre: FloatArray,
    M: FloatArray,
    T: FloatArray,
    gamma_prime: float,
    *,
    eps: float,
    eta: float,
) -> float:
    """δ² − (γ′² + η) of (2.48) (``side="observer"``, M = C) or (2.56) (``"controller"``, M = B).

    ``A_pre`` is A − L₁C or A − BK₁.
    """
    Ti = np.linalg.inv(T)
    Ap = Ti @ A_pre @ T
    g2 = gamma_prime**2
    if side == "observer":
        Cp = M @ T
        d = delta(Ap, np.sqrt(g2 + eps) / np.linalg.norm(Cp, 2) * Cp, tol=1e-8)
    else:
        Bp = Ti @ M
        d = delta(Ap.T, np.sqrt(g2 + eta) / np.linalg.norm(Bp, 2) * Bp.T, tol=1e-8)
    return float(d**2 - (g2 + eta))


@dataclass(frozen=True)
class RealizationResult:
    """Best T found, its margin and γ′, next to the starting point's."""

    side: Side
    T: FloatArray
    margin: float
    gamma_prime: float
    T_start: FloatArray
    margin_start: float
    gamma_prime_start: float
    diagonal_margin: float
    evaluations: int

    def as_dict(self) -> dict[str, object]:
        return {
            "side": self.side,
            "T": self.T,
            "margin": self.margin,
            "gamma_prime": self.gamma_prime,
            "cond_T": float(np.linalg.cond(self.T)),
            "T_start": self.T_start,
            "margin_start": self.margin_start,
            "gamma_prime_start": self.gamma_prime_start,
            "diagonal_margin": self.diagonal_margin,
            "evaluations": self.evaluations,
        }


def search_realization(
    side: Side,
    A_pre: FloatArray,
    M: FloatArray,
    bounds: NonlinearityBounds,
    scale: float,
    *,
    eps: float,
    eta: float,
    T0: FloatArray | None = None,
    cond_max: float = 1e3,
    general: bool = True,
    maxiter: int = 400,
) -> RealizationResult:
    """Maximize the margin of (2.48)/(2.56) over T (diagonal, then general with cond(T) ≤ ``cond_max``).

    Parameters
    ----------
    side
        ``"observer"`` (M = C) or ``"controller"`` (M = B).
    A_pre
        A − L₁C or A − BK₁ (Hurwitz).
    bounds, scale
        Φ = scale·(unit-scale Φ); γ′(T) = scale · max‖T⁻¹H_vT‖.
    T0
        Starting T (default identity), e.g. Example 2.1's diag(1, 1, 1, 10).
    """
    n = A_pre.shape[0]
    if cond_max < 1:
        raise ValidationError(f"cond_max must be >= 1, got {cond_max}")
    T_start = np.eye(n) if T0 is None else np.asarray(T0, dtype=float)
    evals = 0

    def margin_of(T: FloatArray) -> tuple[float, float]:
        nonlocal evals
        evals += 1
        gp = scale * bounds.lipschitz_transformed(T)
        return route_margin(side, A_pre, M, T, gp, eps=eps, eta=eta), gp

    m0, gp0 = margin_of(T_start)
    d0 = np.diag(T_start) if np.allclose(T_start, np.diag(np.diag(T_start))) else np.ones(n)
    d0 = np.abs(d0) / abs(d0[0])
    log_c = np.log(max(cond_max, 1.0))

    def diag_T(v: FloatArray) -> FloatArray:
        return np.diag(np.exp(np.concatenate([[0.0], np.clip(v, -log_c, log_c)])))

    def neg_diag(v: FloatArray) -> float:
        return -margin_of(diag_T(v))[0]

    best = minimize(neg_diag, np.log(d0[1:]), method="Nelder-Mead",
                    options={"maxiter": maxiter, "xatol": 1e-4, "fatol": 1e-10})
    T_best = diag_T(best.x)
    m_best, gp_best = margin_of(T_best)
    if m0 > m_best:
        T_best, m_best, gp_best = T_start, m0, gp0
    m_diag = m_best
    if general and n > 1:
        D = T_best.copy()

        def general_T(v: FloatArray) -> FloatArray:
            return np.asarray(D @ (np.eye(n) + v.reshape(n, n)), dtype=float)

        def neg_general(v: FloatArray) -> float:
            T = general_T(v)
            c = np.linalg.cond(T)
            if not np.isfinite(c) or c > cond_max:
                return 1e6 + float(c if np.isfinite(c) else 1e12)
            return -margin_of(T)[0]

        res = minimize(neg_general, np.zeros(n * n), method="Nelder-Mead",
                       options={"maxiter": maxiter, "xatol": 1e-5, "fatol": 1e-10, "initial_simplex": None})
        T_g = general_T(res.x)
        if np.linalg.cond(T_g) <= cond_max:
            m_g, gp_g = margin_of(T_g)
            if m_g > m_best:
                T_best, m_best, gp_best = T_g, m_g, gp_g
    return RealizationResult(side, T_best, m_best, gp_best, T_start, m0, gp0, m_diag, evals)


def largest_route_gamma(feasible: Callable[[float], bool], start: float) -> float:
    """Largest scale s with ``feasible(s)`` (bracket + bisection to 1e-3 relative); 0.0 if none."""
    from .lmi.search import largest_gamma

    return largest_gamma(lambda s: True if feasible(s) else None, start=start, rtol=1e-3).gamma
