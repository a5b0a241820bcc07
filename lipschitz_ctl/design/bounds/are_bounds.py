"""Trace bounds and necessary conditions for the ARE AᵀP + PA + PRP + Q = 0 (§6.3.3).

Theorem 6.10 and Corollary 6.2 concern real ``A``, ``R = Rᵀ ≥ 0``,
``Q = Qᵀ ≥ 0`` and a solution ``P = Pᵀ ≥ 0`` of (6.87). Taking the trace of
(6.87) and Lemma 6.1 give (6.94): with x = tr(P), λ = λ_min(R), μ = μ_m(A),

    (λ/n)·x² + 2μ·x + tr(Q) <= 0.                                   (6.94)

Everything here follows from (6.94); what the thesis prints and what
(6.94) actually gives (verified numerically in the test suite):

* (6.89a), λ > 0: x <= (n/λ)(−μ + √(μ² − λ tr(Q)/n)) — correct as printed;
  (6.94) also gives the lower end x >= (n/λ)(−μ − √(μ² − λ tr(Q)/n)).
* (6.89b), λ = 0: printed ``x <= −tr(Q)/(2μ)``, but (6.95b), 2μx + tr(Q) <= 0
  with μ < 0, gives ``x >= −tr(Q)/(2μ)``: a lower bound, and no finite upper
  bound follows. Counter-example to the printed form: A = diag(−1, −10),
  R = 0, Q = I has P = diag(1/2, 1/20), tr(P) = 0.55 > −tr(Q)/(2μ_m) = 0.1.
* (6.96a) is printed strict, ``λ tr(Q) − n μ² < 0``; (6.94) only gives
  ``<= 0``, and equality happens: n = 1, A = −1, R = 1, Q = 1 has the
  solution P = 1 ≥ 0 with λ tr(Q) − nμ² = 0.
* (6.96b) ``μ_m(A) < 0`` is necessary only when Q ≠ 0: for Q = 0, P = 0 is a
  positive semi-definite solution for every A.
* Theorem 6.10's statement omits P ≥ 0, which its proof needs ((6.92) is
  Lemma 6.1 with M = P). Bounds here are for positive semi-definite solutions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import AssumptionError
from ...validation import as_square
from ._common import PSD_RTOL, TraceBounds, mu_min, require_psd

__all__ = [
    "AreNecessaryConditions",
    "are_necessary_conditions",
    "are_trace_bounds",
    "check_are_necessary_conditions",
]

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class AreNecessaryConditions:
    """The quantities of Corollary 6.2 (6.96) and whether each version holds.

    Attributes
    ----------
    n
        Order of the matrices.
    mu_m
        μ_m(A) = λ_min((A + Aᵀ)/2).
    lambda_min_R
        λ_min(R) (clamped at 0; values within rounding of 0 count as 0).
    trace_Q
        tr(Q).
    lhs_6_96a
        λ_min(R)·tr(Q) − n·μ_m(A)², the left-hand side of (6.96a).
    tol_6_96a
        Rounding tolerance used when comparing ``lhs_6_96a`` with 0.
    printed_6_96a, printed_6_96b
        The conditions as printed: ``lhs_6_96a < 0`` and ``μ_m(A) < 0``.
    corrected_6_96a, corrected_6_96b
        What (6.94) really implies: ``lhs_6_96a <= 0`` and
        ``μ_m(A) < 0 or Q = 0``.
    """

    n: int
    mu_m: float
    lambda_min_R: float
    trace_Q: float
    lhs_6_96a: float
    tol_6_96a: float
    printed_6_96a: bool
    printed_6_96b: bool
    corrected_6_96a: bool
    corrected_6_96b: bool

    @property
    def hold(self) -> bool:
        """Whether the (corrected) necessary conditions hold; if not, no solution P ≥ 0 exists."""
        return self.corrected_6_96a and self.corrected_6_96b


def _validated(A: Any, R: Any, Q: Any, rtol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A = as_square("A", A)
    n = A.shape[0]
    R = as_square("R", R, n=n)
    Q = as_square("Q", Q, n=n)
    R = require_psd("R", R, "Theorem 6.10 (R = Rᵀ ≥ 0)", rtol=rtol)
    Q = require_psd("Q", Q, "Theorem 6.10 (Q = Qᵀ ≥ 0)", rtol=rtol)
    return A, R, Q


def _lambda_min_R(R: np.ndarray) -> float:
    """λ_min(R), with values within rounding (n·eps·‖R‖₂·10) of zero set to 0.

    Any 0 <= λ' <= λ_min(R) keeps (6.94) valid, so rounding down is safe.
    """
    w = np.linalg.eigvalsh(R)
    lam = float(w[0])
    if lam <= 10 * R.shape[0] * _EPS * float(np.max(np.abs(w))):
        return 0.0
    return lam


def are_necessary_conditions(A: Any, R: Any, Q: Any, *, rtol: float = PSD_RTOL) -> AreNecessaryConditions:
    """Evaluate Corollary 6.2 (6.96) for ``AᵀP + PA + PRP + Q = 0`` (6.87).

    A solution ``P = Pᵀ ≥ 0`` can exist only if (corrected form, see the
    module docstring)::

        λ_min(R)·tr(Q) − n·μ_m(A)² <= 0                 (6.96a)
        μ_m(A) < 0, or Q = 0                            (6.96b)

    The printed strict (6.96a) and unconditional (6.96b) are reported too.

    Parameters
    ----------
    A
        Real n×n matrix.
    R, Q
        Real symmetric positive semi-definite n×n matrices.
    rtol
        Relative tolerance of the symmetry / semi-definiteness checks.

    Raises
    ------
    ValidationError
        Shapes, non-finite entries.
    AssumptionError
        ``"Theorem 6.10 (R = Rᵀ ≥ 0)"`` / ``"Theorem 6.10 (Q = Qᵀ ≥ 0)"``.
    """
    A, R, Q = _validated(A, R, Q, rtol)
    n = A.shape[0]
    mu = mu_min(A)
    lam = _lambda_min_R(R)
    trQ = float(np.trace(Q))
    lhs = lam * trQ - n * mu * mu
    tol = 100 * _EPS * (lam * trQ + n * mu * mu)
    q_zero = trQ <= 10 * n * _EPS * float(np.linalg.norm(Q, 2)) or trQ == 0.0
    return AreNecessaryConditions(
        n=n,
        mu_m=mu,
        lambda_min_R=lam,
        trace_Q=trQ,
        lhs_6_96a=lhs,
        tol_6_96a=tol,
        printed_6_96a=lhs < 0,
        printed_6_96b=mu < 0,
        corrected_6_96a=lhs <= tol,
        corrected_6_96b=mu < 0 or q_zero,
    )


def check_are_necessary_conditions(A: Any, R: Any, Q: Any, *, rtol: float = PSD_RTOL) -> AreNecessaryConditions:
    """Raise unless the (corrected) necessary conditions (6.96) of Corollary 6.2 hold.

    Returns the :class:`AreNecessaryConditions` when they hold.

    Raises
    ------
    AssumptionError
        ``"(6.96a)"`` or ``"(6.96b)"`` with the numbers: then (6.87) has no
        symmetric positive semi-definite solution.
    """
    c = are_necessary_conditions(A, R, Q, rtol=rtol)
    if not c.corrected_6_96a:
        raise AssumptionError(
            "(6.96a)",
            f"λ_min(R)·tr(Q) − n·μ_m(A)² = {c.lambda_min_R:.6g}·{c.trace_Q:.6g} − {c.n}·({c.mu_m:.6g})² = "
            f"{c.lhs_6_96a:.6g} > 0: the ARE (6.87) has no symmetric P ≥ 0",
            lhs=c.lhs_6_96a,
            mu_m=c.mu_m,
            lambda_min_R=c.lambda_min_R,
            trace_Q=c.trace_Q,
        )
    if not c.corrected_6_96b:
        raise AssumptionError(
            "(6.96b)",
            f"μ_m(A) = λ_min((A + Aᵀ)/2) = {c.mu_m:.6g} >= 0 with tr(Q) = {c.trace_Q:.6g} > 0: "
            "the ARE (6.87) has no symmetric P ≥ 0",
            mu_m=c.mu_m,
            trace_Q=c.trace_Q,
        )
    return c


def are_trace_bounds(A: Any, R: Any, Q: Any, *, rtol: float = PSD_RTOL) -> TraceBounds:
    """Bounds on ``tr(P)`` for every solution ``P = Pᵀ ≥ 0`` of (6.87): Theorem 6.10 (6.89), corrected.

    With λ = λ_min(R), μ = μ_m(A), the roots of (6.94)::

        λ > 0:  (n/λ)(−μ − √(μ² − λ tr(Q)/n)) <= tr(P) <= (n/λ)(−μ + √(μ² − λ tr(Q)/n))   (6.89a)
        λ = 0:  −tr(Q)/(2μ) <= tr(P),  no finite upper bound                                (6.89b)

    The upper end of (6.89a) is the thesis's; its lower end is the other
    root of the same quadratic (6.94). The printed (6.89b) states
    ``tr(P) <= −tr(Q)/(2μ)``, which is false (module docstring): the
    inequality (6.95b) it comes from is a lower bound. Both ends of (6.89a)
    are attained for n = 1 (the two solutions of the scalar ARE) and for
    Example 6.1 with a₁ = a₂.

    The lower end is evaluated in the cancellation-free form
    ``tr(Q) / (−μ + √(μ² − λ tr(Q)/n))``.

    Parameters
    ----------
    A
        Real n×n matrix.
    R, Q
        Real symmetric positive semi-definite n×n matrices.
    rtol
        Relative tolerance of the symmetry / semi-definiteness checks.

    Returns
    -------
    TraceBounds
        ``lower <= tr(P) <= upper`` (``upper = inf`` when λ_min(R) = 0).

    Raises
    ------
    ValidationError
        Shapes, non-finite entries.
    AssumptionError
        R or Q not symmetric p.s.d. (``"Theorem 6.10 (...)"``), or the
        necessary conditions ``"(6.96a)"`` / ``"(6.96b)"`` fail, in which case
        no solution P ≥ 0 exists and there is nothing to bound.
    """
    c = check_are_necessary_conditions(A, R, Q, rtol=rtol)
    n, lam, mu, trQ = c.n, c.lambda_min_R, c.mu_m, c.trace_Q
    if lam == 0.0:
        if mu < 0:
            return TraceBounds(lower=max(-trQ / (2.0 * mu), 0.0), upper=math.inf)
        # μ >= 0 passes (6.96b) only with Q = 0: (6.95b) reads 2μ·x <= 0, so x = 0 when μ > 0.
        return TraceBounds(lower=0.0, upper=0.0 if mu > 0 else math.inf)
    disc = max(mu * mu - lam * trQ / n, 0.0)  # >= 0 up to rounding by (6.96a)
    root = math.sqrt(disc)
    upper = (n / lam) * (-mu + root)
    big = -mu + root
    lower = trQ / big if big > 0 else 0.0
    return TraceBounds(lower=max(lower, 0.0), upper=max(upper, 0.0))
