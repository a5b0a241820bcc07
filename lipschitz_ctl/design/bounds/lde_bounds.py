"""Trace bounds for transition matrices and the time-varying Lyapunov differential equation (§6.1.3).

* Lemma 6.2 (6.36): for ``ẋ = A(t)x`` with transition matrix Φ(t, τ) and
  ``X = Xᴴ ≥ 0``, ``tr(X)·exp(∫_τ^t 2μ_m(A)) <= tr(Φ X Φᴴ) <= tr(X)·exp(∫_τ^t 2μ_M(A))``.
* Theorem 6.5 (6.49): for ``Ṗ = AᴴP + PA + Q`` (6.48), ``P(t₀) = P₀ ≥ 0``,
  ``Q(t) ≥ 0``, with m(t) = 2μ_M(A(t)) (upper) or 2μ_m(A(t)) (lower),
  ``b(t) = tr(P₀)·e^{∫_{t₀}^t m} + ∫_{t₀}^t tr(Q(τ))·e^{∫_τ^t m} dτ``.
* Remark 6.9 (6.54): the same bounds in closed form for constant A and Q.

Numerics: b(t) in (6.49) is, by variation of constants, the unique solution
of the scalar linear ODE ``ḃ = m(t)·b + tr(Q(t))``, ``b(t₀) = tr(P₀)``; it is
integrated with :func:`scipy.integrate.solve_ivp` (DOP853, tight tolerances)
rather than by nested quadrature, which would need O(N²) evaluations of
μ(A(ξ)). With constant coefficients the closed form (6.54) is used.

Notes on the printed text: (6.52b) writes ``e^{∫_{t₀}^t 2μ}`` inside the
τ-integral where (6.49) (correctly) has ``e^{∫_τ^t 2μ}``; Remark 6.9's
"μ_M(−A) = −μ_m(A) for any stable real A" holds for every A, and (6.54) does
not need A stable or P₀ > 0 (only P₀ ≥ 0, Q ≥ 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import quad, solve_ivp

from ...errors import AssumptionError, NumericalError, ValidationError
from ...validation import as_vector, finite_scalar, positive
from ._common import PSD_RTOL, Array, TraceBounds, as_square_any, coefficient, mu_max, mu_min, mu_pair, require_psd

__all__ = [
    "LdeTraceBounds",
    "lde_trace_bounds",
    "lde_trace_bounds_constant",
    "transition_trace_bounds",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LdeTraceBounds:
    """Trace bounds (6.49) on the solution of (6.48) at the times ``t``: ``lower <= tr(P(t)) <= upper``."""

    t: FloatArray
    lower: FloatArray
    upper: FloatArray


def _mu_integral(A: Any, t: float, tau: float, which: str) -> float:
    """``∫_τ^t μ(A(ξ)) dξ`` with μ = μ_m or μ_M, by adaptive quadrature (exact for constant A)."""
    f, _, constant = coefficient("A", A, t0=tau)
    mu = mu_min if which == "min" else mu_max
    if constant:
        return mu(f(tau)) * (t - tau)
    if t == tau:
        return 0.0
    val, err = quad(lambda s: mu(f(s)), tau, t, epsabs=0.0, epsrel=1e-12, limit=400)
    scale = quad(lambda s: abs(mu(f(s))), tau, t, epsabs=0.0, epsrel=1e-6, limit=200)[0]
    if err > 1e-9 * max(scale, np.finfo(float).tiny):
        raise NumericalError(f"quadrature of μ(A(ξ)) over [{tau:.6g}, {t:.6g}] inaccurate: error estimate {err:.3g}")
    return float(val)


def transition_trace_bounds(A: Any, X: Any, t: float, tau: float = 0.0, *, rtol: float = PSD_RTOL) -> TraceBounds:
    """Lemma 6.2 (6.36): bounds on ``tr(Φ(t, τ) X Φᴴ(t, τ))`` for ``ẋ = A(t)x`` (6.35).

    ::

        tr(X)·exp(∫_τ^t 2μ_m(A(ξ)) dξ) <= tr(Φ(t,τ) X Φᴴ(t,τ)) <= tr(X)·exp(∫_τ^t 2μ_M(A(ξ)) dξ)

    for ``t >= τ``, where ``μ_m(M)``, ``μ_M(M)`` are the extreme eigenvalues of
    ``(M + Mᴴ)/2``. With constant A and ``X = I`` this is Remark 6.5 (6.41).
    Both ends are attained when ``A(t) = a(t)I + S(t)`` with ``S(t)``
    skew-Hermitian (then Φ is a scalar times a unitary matrix).

    Parameters
    ----------
    A
        Constant n×n matrix, or a callable ``t -> A(t)`` continuous in t
        (real or complex).
    X
        Hermitian positive semi-definite n×n matrix.
    t, tau
        Final and initial time, ``t >= tau``.
    rtol
        Relative tolerance of the Hermitian / semi-definiteness check on X.

    Returns
    -------
    TraceBounds

    Raises
    ------
    ValidationError
        Shapes, non-finite entries or times.
    AssumptionError
        ``"Lemma 6.2 (X = Xᴴ ≥ 0)"``; ``"Lemma 6.2 (t ≥ τ)"``.
    NumericalError
        If the quadrature of μ(A(ξ)) does not reach its tolerance.
    """
    t = finite_scalar("t", t)
    tau = finite_scalar("tau", tau)
    _, n, _ = coefficient("A", A, t0=tau)
    X = as_square_any("X", X, n=n)
    X = require_psd("X", X, "Lemma 6.2 (X = Xᴴ ≥ 0)", rtol=rtol)
    if t < tau:
        raise AssumptionError("Lemma 6.2 (t ≥ τ)", f"t = {t:.6g} < τ = {tau:.6g}", t=t, tau=tau)
    trX = float(np.trace(X).real)
    low = _mu_integral(A, t, tau, "min")
    high = _mu_integral(A, t, tau, "max")
    return TraceBounds(lower=trX * math.exp(2.0 * low), upper=trX * math.exp(2.0 * high))


def _growth(m: float, s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(e^{m s}, (e^{m s} − 1)/m)`` elementwise, the second equal to ``s`` when m = 0."""
    e = np.exp(m * s)
    if m == 0.0:
        return e, s.copy()
    return e, np.expm1(m * s) / m


def _times(t: Any, t0: float | None) -> tuple[FloatArray, float]:
    ts = as_vector("t", t)
    start = float(ts[0]) if t0 is None else finite_scalar("t0", t0)
    if np.any(np.diff(ts) < 0):
        raise ValidationError("t must be non-decreasing")
    if ts[0] < start:
        raise AssumptionError("Theorem 6.5 (t ≥ t₀)", f"t[0] = {ts[0]:.6g} < t₀ = {start:.6g}", t=ts[0], t0=start)
    return ts, start


def lde_trace_bounds_constant(
    A: Any, Q: Any, P0: Any, t: Any, *, t0: float | None = None, rtol: float = PSD_RTOL
) -> LdeTraceBounds:
    """Remark 6.9 (6.54): closed-form trace bounds for ``Ṗ = AᴴP + PA + Q`` with constant A, Q.

    With ``s = t − t₀``::

        tr(P(t)) <= (tr(P₀) + tr(Q)/(2μ_M(A)))·e^{2μ_M(A)s} − tr(Q)/(2μ_M(A))      (6.54a)
        tr(P(t)) >= (tr(P₀) + tr(Q)/(2μ_m(A)))·e^{2μ_m(A)s} − tr(Q)/(2μ_m(A))      (6.54b)

    ((6.54b) is printed with ``μ_M(−A) = −μ_m(A)``), which is (6.49) with
    constant coefficients; evaluated as ``tr(P₀)e^{ms} + tr(Q)(e^{ms} − 1)/m``
    (``expm1``; the limit ``tr(P₀) + tr(Q)s`` when ``m = 0``). Neither A
    stable nor P₀ > 0 is needed, only ``P₀ ≥ 0`` and ``Q ≥ 0``.

    Parameters
    ----------
    A
        Constant n×n matrix (real or complex).
    Q, P0
        Hermitian positive semi-definite n×n matrices.
    t
        Times ``>= t0`` (non-decreasing).
    t0
        Initial time, default ``t[0]``.
    rtol
        Relative tolerance of the Hermitian / semi-definiteness checks.

    Raises
    ------
    ValidationError
        Shapes, non-finite entries, decreasing times.
    AssumptionError
        ``"Theorem 6.5 (Q = Qᴴ ≥ 0)"``, ``"Theorem 6.5 (P₀ = P₀ᴴ ≥ 0)"``, ``"Theorem 6.5 (t ≥ t₀)"``.
    """
    A = as_square_any("A", A)
    n = A.shape[0]
    Q = require_psd("Q", as_square_any("Q", Q, n=n), "Theorem 6.5 (Q = Qᴴ ≥ 0)", rtol=rtol)
    P0 = require_psd("P0", as_square_any("P0", P0, n=n), "Theorem 6.5 (P₀ = P₀ᴴ ≥ 0)", rtol=rtol)
    ts, start = _times(t, t0)
    s = ts - start
    trQ = float(np.trace(Q).real)
    trP0 = float(np.trace(P0).real)
    mu_m, mu_M = mu_pair(A)
    eM, gM = _growth(2.0 * mu_M, s)
    em, gm = _growth(2.0 * mu_m, s)
    return LdeTraceBounds(t=ts, lower=trP0 * em + trQ * gm, upper=trP0 * eM + trQ * gM)


def lde_trace_bounds(
    A: Any,
    Q: Any,
    P0: Any,
    t: Any,
    *,
    t0: float | None = None,
    rtol: float = 1e-12,
    psd_rtol: float = PSD_RTOL,
) -> LdeTraceBounds:
    """Theorem 6.5 (6.49): trace bounds on the solution of ``Ṗ = AᴴP + PA + Q``, ``P(t₀) = P₀`` (6.48).

    ::

        tr(P(t)) <= tr(P₀)·e^{∫_{t₀}^t 2μ_M(A)} + ∫_{t₀}^t tr(Q(τ))·e^{∫_τ^t 2μ_M(A)} dτ     (6.49a)
        tr(P(t)) >= tr(P₀)·e^{∫_{t₀}^t 2μ_m(A)} + ∫_{t₀}^t tr(Q(τ))·e^{∫_τ^t 2μ_m(A)} dτ     (6.49b)

    for ``t >= t₀``. Each right-hand side is computed as the solution of
    ``ḃ = 2μ(A(t))·b + tr(Q(t))``, ``b(t₀) = tr(P₀)`` (module docstring).
    If A and Q are both constant matrices, the closed form (6.54) is used
    (:func:`lde_trace_bounds_constant`). Both bounds are attained when
    ``A(t) = a(t)I + S(t)`` with ``S(t)`` skew-Hermitian.

    Parameters
    ----------
    A
        n×n matrix or callable ``t -> A(t)`` (continuous, real or complex).
    Q
        Hermitian p.s.d. n×n matrix or callable ``t -> Q(t)``; a callable is
        checked for ``Q(t) = Q(t)ᴴ ≥ 0`` at every time the integrator evaluates it.
    P0
        Hermitian positive semi-definite n×n initial value.
    t
        Output times, non-decreasing, ``>= t0``.
    t0
        Initial time, default ``t[0]``.
    rtol
        Relative tolerance of the ODE integration (absolute tolerance
        ``rtol·1e-3`` times the scale of the data).
    psd_rtol
        Relative tolerance of the Hermitian / semi-definiteness checks.

    Returns
    -------
    LdeTraceBounds

    Raises
    ------
    ValidationError
        Shapes, non-finite entries, decreasing times.
    AssumptionError
        ``"Theorem 6.5 (Q(t) = Q(t)ᴴ ≥ 0)"`` naming the time where it fails,
        ``"Theorem 6.5 (P₀ = P₀ᴴ ≥ 0)"``, ``"Theorem 6.5 (t ≥ t₀)"``.
    NumericalError
        If the integration fails.
    """
    ts, start = _times(t, t0)
    fA, n, a_const = coefficient("A", A, t0=start)
    fQ, _, q_const = coefficient("Q", Q, t0=start, n=n)
    P0m = require_psd("P0", as_square_any("P0", P0, n=n), "Theorem 6.5 (P₀ = P₀ᴴ ≥ 0)", rtol=psd_rtol)
    positive("rtol", rtol)
    condition_q = "Theorem 6.5 (Q(t) = Q(t)ᴴ ≥ 0)"

    def trace_q(s: float) -> float:
        Qs = require_psd("Q(t)", fQ(s), condition_q, rtol=psd_rtol, where=f"at t = {s:.6g}: ")
        return float(np.trace(Qs).real)

    trQ0 = trace_q(start)
    if a_const and q_const:
        return lde_trace_bounds_constant(fA(start), fQ(start), P0m, ts, t0=start, rtol=psd_rtol)
    trP0 = float(np.trace(P0m).real)
    if ts[-1] == start:
        full = np.full(ts.shape, trP0)
        return LdeTraceBounds(t=ts, lower=full, upper=full.copy())

    def rhs(s: float, y: Array) -> Array:
        mu_m, mu_M = mu_pair(fA(s))
        tq = trace_q(s)
        return np.array([2.0 * mu_m * y[0] + tq, 2.0 * mu_M * y[1] + tq])

    scale = trP0 + abs(trQ0) * (ts[-1] - start) + np.finfo(float).tiny
    sol = solve_ivp(
        rhs,
        (start, float(ts[-1])),
        np.array([trP0, trP0]),
        method="DOP853",
        t_eval=ts,
        rtol=rtol,
        atol=rtol * 1e-3 * scale,
    )
    if not sol.success:
        raise NumericalError(f"integration of the (6.49) bounds failed: {sol.message}")
    return LdeTraceBounds(t=ts, lower=np.asarray(sol.y[0], dtype=float), upper=np.asarray(sol.y[1], dtype=float))
