"""The number δ(M, N) of Definition 2.1.

    δ(M, N) = min_{ω ∈ ℝ} σ_min([iωI − M; N])                    (2.3)

δ(A, C) is the distance from (A, C) to the nearest pair with an unobservable
purely imaginary mode; δ(Aᵀ, Bᵀ) the same for controllability.

Two algorithms, both built on Lemma 2.2 (γ < δ(M, N) ⇔ the Hamiltonian
H_γ = [[M, I], [NᵀN − γ²I, −Mᵀ]] is hyperbolic):

``"levelset"`` (default)
    A level-set iteration in the spirit of Boyd–Balakrishnan: the imaginary
    eigenvalues iω of H_γ are exactly the frequencies at which some singular
    value of [iωI − M; N] equals γ, so the set {ω : σ_min(ω) < γ} is a union
    of intervals with endpoints among them. Each iteration lowers γ to the
    minimum of σ_min over those intervals (a bounded Brent search in each),
    until H at level γ(1 − tol) is hyperbolic, which certifies
    γ(1 − tol) ≤ δ ≤ γ. A handful of 2n×2n eigenvalue solves suffice.
``"bisection"``
    The thesis's bisection (Sec. 2.1) on [0, σ_min([M; N])] — the upper bound
    of Remark 2.5 — kept as a reference and for the benchmarks.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import NumericalError, ValidationError
from ..validation import as_matrix, as_square

FloatArray = NDArray[np.float64]
Method = Literal["levelset", "bisection"]

#: Eigenvalues of H_γ with |Re λ| below this times ||H_γ||_F count as imaginary
#: candidates. Generous on purpose: a false candidate only costs one σ_min
#: evaluation, a missed one could stop the iteration early.
_IMAG_RTOL = 1e-6


@dataclass(frozen=True)
class DeltaResult:
    """δ(M, N) with the minimizing frequency and the work done.

    Attributes
    ----------
    delta
        δ(M, N) (2.3).
    omega
        A frequency ω ≥ 0 at which σ_min([iωI − M; N]) = δ (up to ``tol``).
    lower
        Certified lower bound: H_γ is hyperbolic at γ = ``lower`` (Lemma 2.2).
    iterations
        Level-set iterations or bisection steps.
    hamiltonian_solves
        Number of 2n×2n Hamiltonian eigenvalue problems solved.
    method
        ``"levelset"`` or ``"bisection"``.
    """

    delta: float
    omega: float
    lower: float
    iterations: int
    hamiltonian_solves: int
    method: str


def _validate(M: object, N: object) -> tuple[FloatArray, FloatArray]:
    Mm = as_square("M", M)
    Nm = as_matrix("N", N)
    if Nm.shape[1] != Mm.shape[0]:
        raise ValidationError(
            f"N must have as many columns as M has rows: M is {Mm.shape[0]}x{Mm.shape[1]}, N is "
            f"{Nm.shape[0]}x{Nm.shape[1]}"
        )
    return Mm, Nm


def sigma_min(M: FloatArray, N: FloatArray, omega: float) -> float:
    """σ_min([iωI − M; N]), the function minimized in (2.3)."""
    n = M.shape[0]
    G = np.vstack([1j * omega * np.eye(n) - M, N.astype(complex)])
    return float(np.linalg.svd(G, compute_uv=False)[-1])


def delta_hamiltonian(M: FloatArray, N: FloatArray, gamma: float) -> FloatArray:
    """H_γ = [[M, I], [NᵀN − γ²I, −Mᵀ]] of Lemma 2.2."""
    n = M.shape[0]
    return np.block([[M, np.eye(n)], [N.T @ N - gamma**2 * np.eye(n), -M.T]])


def _imaginary_frequencies(M: FloatArray, N: FloatArray, gamma: float) -> FloatArray:
    """Nonnegative ω with iω (numerically) an eigenvalue of H_γ, sorted."""
    H = delta_hamiltonian(M, N, gamma)
    eig = np.linalg.eigvals(H)
    thresh = _IMAG_RTOL * max(1.0, float(np.linalg.norm(H)))
    w = np.abs(eig[np.abs(eig.real) <= thresh].imag)
    return np.unique(np.round(w, 14))


def _is_hyperbolic_at(M: FloatArray, N: FloatArray, gamma: float) -> bool:
    """Lemma 2.2 test with a strict tolerance: no eigenvalue within 1e-12·||H||."""
    H = delta_hamiltonian(M, N, gamma)
    eig = np.linalg.eigvals(H)
    return bool(np.min(np.abs(eig.real)) > 1e-12 * max(1.0, float(np.linalg.norm(H))))


def _refine(M: FloatArray, N: FloatArray, lo: float, hi: float) -> tuple[float, float]:
    """Minimize σ_min(ω) on [lo, hi] (bounded Brent); returns (σ, ω)."""
    if hi - lo <= 1e-15 * max(1.0, hi):
        return sigma_min(M, N, lo), lo
    from scipy.optimize import minimize_scalar  # lazily: scipy.optimize costs ~0.4 s of imports

    res = minimize_scalar(
        lambda w: sigma_min(M, N, w),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-7 * max(1.0, abs(hi)), "maxiter": 200},
    )
    cand = [(float(res.fun), float(res.x)), (sigma_min(M, N, lo), lo), (sigma_min(M, N, hi), hi)]
    return min(cand)


def _levelset(M: FloatArray, N: FloatArray, tol: float, max_iter: int) -> DeltaResult:
    # Initial upper bound: ω = 0 (Remark 2.5's bound) and the imaginary parts of
    # the three eigenvalues of M closest to the axis, where σ_min is small when N
    # barely sees that mode. Any upper bound works: the level sets find the rest.
    eig_m = np.linalg.eigvals(M)
    near_axis = eig_m[np.argsort(np.abs(eig_m.real))[:3]]
    cands = np.unique(np.concatenate([[0.0], np.abs(near_axis.imag)]))
    vals = [(sigma_min(M, N, w), float(w)) for w in cands]
    gamma, omega = min(vals)
    solves = 0
    for it in range(1, max_iter + 1):
        if gamma == 0.0:
            return DeltaResult(0.0, omega, 0.0, it, solves, "levelset")
        level = gamma * (1.0 - tol)
        freqs = _imaginary_frequencies(M, N, level)
        solves += 1
        if freqs.size == 0:
            return DeltaResult(gamma, omega, level, it, solves, "levelset")
        # Every interval between consecutive crossing frequencies (and [0, first])
        # may hold σ_min < level; search each one.
        edges = np.concatenate([[0.0], freqs])
        best = (gamma, omega)
        for lo, hi in itertools.pairwise(edges):
            mid = 0.5 * (lo + hi)
            if sigma_min(M, N, mid) < level or hi - lo < 1e-6 * max(1.0, hi):
                best = min(best, _refine(M, N, lo, hi))
        for w in freqs:  # tangency points: the crossing frequency itself
            best = min(best, (sigma_min(M, N, float(w)), float(w)))
        if best[0] >= level:
            # Crossings found but no ω with σ_min below the level: they were
            # numerical near-axis eigenvalues. γ is a local and global min.
            return DeltaResult(gamma, omega, level, it, solves, "levelset")
        gamma, omega = best
    raise NumericalError(f"δ level-set iteration did not converge in {max_iter} iterations (γ = {gamma:.6g})")


def _bisection(M: FloatArray, N: FloatArray, tol: float, max_iter: int) -> DeltaResult:
    # Remark 2.5: δ(M, N) ≤ σ_min([M; N]) (ω = 0), better than ||M|| + ||N||.
    hi = sigma_min(M, N, 0.0)
    lo = 0.0
    it = 0
    while hi - lo > tol * max(hi, np.finfo(float).tiny) and it < max_iter:
        it += 1
        mid = 0.5 * (lo + hi)
        if _is_hyperbolic_at(M, N, mid):
            lo = mid
        else:
            hi = mid
    freqs = _imaginary_frequencies(M, N, hi * (1 + 1e-9)) if hi > 0 else np.zeros(1)
    omega = float(min(freqs, key=lambda w: sigma_min(M, N, float(w)))) if freqs.size else 0.0
    return DeltaResult(hi, omega, lo, it, it, "bisection")


def delta_details(
    M: object, N: object, *, tol: float = 1e-10, method: Method = "levelset", max_iter: int | None = None
) -> DeltaResult:
    """δ(M, N) of Definition 2.1 (2.3) with the minimizing ω and iteration counts.

    Parameters
    ----------
    M
        Square n×n real matrix (A for δ(A, C); Aᵀ for δ(Aᵀ, Bᵀ)).
    N
        Real p×n matrix.
    tol
        Relative accuracy: the returned value satisfies
        ``(1 - tol)·delta <= δ <= delta``.
    method
        ``"levelset"`` (default) or ``"bisection"`` (the thesis's algorithm).
    max_iter
        Iteration cap (default 100 level-set iterations, 200 bisection steps).

    Raises
    ------
    ValidationError
        Non-square M, mismatched N, NaN/Inf, tol outside (0, 0.1].
    NumericalError
        If the iteration does not converge.
    """
    Mm, Nm = _validate(M, N)
    if not (0.0 < tol <= 0.1):
        raise ValidationError(f"tol must be in (0, 0.1], got {tol}")
    if method == "levelset":
        return _levelset(Mm, Nm, tol, max_iter or 100)
    if method == "bisection":
        return _bisection(Mm, Nm, tol, max_iter or 200)
    raise ValidationError(f"method must be 'levelset' or 'bisection', got {method!r}")


def delta(M: object, N: object, *, tol: float = 1e-10, method: Method = "levelset") -> float:
    """δ(M, N) = min_ω σ_min([iωI − M; N]) of Definition 2.1 (2.3).

    See :func:`delta_details` for parameters; returns only the number.

    Examples
    --------
    >>> import numpy as np
    >>> round(delta(np.array([[-1.0]]), np.array([[0.0]])), 12)
    1.0
    """
    return delta_details(M, N, tol=tol, method=method).delta


def delta_controllability(A: object, B: object, *, tol: float = 1e-10) -> float:
    """δ(Aᵀ, Bᵀ): distance of (A, B) to pairs with an uncontrollable imaginary mode."""
    Am = as_square("A", A)
    Bm = as_matrix("B", B, rows=Am.shape[0])
    return delta(Am.T, Bm.T, tol=tol)
