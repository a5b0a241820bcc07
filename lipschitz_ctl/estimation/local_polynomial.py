"""Local polynomial approximation of time-varying parameters (Sec. 5.1.2-5.1.3).

Each parameter theta_i^*(t) is represented on a window [t0, t0 + T) by a
polynomial of order p_i in (t - t0), theta_i^*(t) = theta_i(t0)^T L(t, t0)
(5.43); stacking gives theta^*(t) = Lambda(t, t0) theta(t0) (5.44). When the
window moves from t0 to t_r the coefficients transform by A(t_r, t0) (5.42),
block-diagonally B (5.46). The orders may differ per parameter (Example 5.1
uses 6 and 1; the base link of Sec. 5.2.3 uses 1, 1, 0, 0).

The coefficient vector is ordered parameter by parameter:
``[theta_10 .. theta_1p1, theta_20 .. theta_2p2, ...]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import ValidationError
from ..validation import finite_scalar, positive

FloatArray = NDArray[np.float64]

__all__ = [
    "SHIFT_CACHE_SIZE",
    "LocalPolynomialBasis",
    "ResettingWindow",
    "basis_vector",
    "basis_vector_rate",
    "shift_matrix",
    "validate_orders",
]


def validate_orders(orders: Sequence[int] | int) -> tuple[int, ...]:
    """Return the polynomial orders as a tuple of ints >= 0.

    Raises
    ------
    ValidationError
        If an order is negative or not an integer, or the list is empty.
    """
    seq = [orders] if isinstance(orders, (int, np.integer)) else list(orders)
    if not seq:
        raise ValidationError("polynomial orders must list at least one parameter, got []")
    out = []
    for i, p in enumerate(seq):
        if isinstance(p, bool) or not isinstance(p, (int, np.integer, float)) or int(p) != p:
            raise ValidationError(f"polynomial order of parameter {i} must be an integer, got {p!r}")
        if p < 0:
            raise ValidationError(f"polynomial order of parameter {i} must be >= 0, got {p}")
        out.append(int(p))
    return tuple(out)


def basis_vector(t: float, t0: float, p: int) -> FloatArray:
    """L(t, t0) = [1, (t - t0), ..., (t - t0)^p]^T of (5.43)."""
    return np.power(t - t0, np.arange(p + 1, dtype=float))


def basis_vector_rate(t: float, t0: float, p: int) -> FloatArray:
    """dL(t, t0)/dt = [0, 1, 2 (t - t0), ..., p (t - t0)^(p-1)]^T (used in (5.75), (5.81))."""
    k = np.arange(p + 1, dtype=float)
    out = np.zeros(p + 1)
    if p >= 1:
        out[1:] = k[1:] * np.power(t - t0, k[1:] - 1.0)
    return out


def _binomials(p: int) -> FloatArray:
    """Matrix of C(i, j) at (j, i) for 0 <= i, j <= p (zero for j > i), exact integers as floats.

    ``math.comb`` rather than ``scipy.special.comb``: the same exact values for these small
    integers, without importing scipy.special (a quarter of a second) for the estimator.
    """
    return np.array([[float(math.comb(i, j)) for i in range(p + 1)] for j in range(p + 1)])


def shift_matrix(t_r: float, t0: float, p: int) -> FloatArray:
    """A(t_r, t0) of (5.42): coefficients at t0 -> coefficients at t_r.

    Entry (j, i) is C(i, j) (t_r - t0)^(i - j) for i >= j (5.41), zero below the diagonal.
    """
    i = np.arange(p + 1)
    J, I = np.meshgrid(i, i, indexing="ij")
    with np.errstate(invalid="ignore"):
        powers = np.where(I >= J, np.power(float(t_r - t0), np.maximum(I - J, 0).astype(float)), 0.0)
    return np.asarray(_binomials(p) * powers, dtype=float)


#: Number of window shifts whose B matrix :meth:`LocalPolynomialBasis.shift` keeps.
SHIFT_CACHE_SIZE = 64


class LocalPolynomialBasis:
    """The matrices Lambda (5.44), its time derivative, A (5.42) and B (5.46) for given orders.

    Parameters
    ----------
    orders
        Polynomial order p_i >= 0 of each parameter (m entries).
    """

    def __init__(self, orders: Sequence[int] | int) -> None:
        self.orders = validate_orders(orders)
        self.m = len(self.orders)
        self.sizes = tuple(p + 1 for p in self.orders)
        self.n_coeffs = int(sum(self.sizes))
        self.offsets = tuple(int(v) for v in np.concatenate([[0], np.cumsum(self.sizes)[:-1]]))
        # Flat index tables for fast evaluation: row of each coefficient and its power.
        self._row = np.concatenate([np.full(s, i) for i, s in enumerate(self.sizes)])
        self._pow = np.concatenate([np.arange(s, dtype=float) for s in self.sizes])
        self._pow_m1 = np.maximum(self._pow - 1.0, 0.0)
        # Per-order tables of shift_matrix, so B (applied at every window reset) needs no scipy call:
        # (offset, binomials C(i, j), exponents max(i - j, 0), mask i >= j) per parameter.
        self._shift_tables: list[tuple[int, FloatArray, FloatArray, NDArray[np.bool_]]] = []
        for off, p in zip(self.offsets, self.orders):
            i = np.arange(p + 1)
            J, I = np.meshgrid(i, i, indexing="ij")
            binom = _binomials(p)
            self._shift_tables.append((off, binom, np.maximum(I - J, 0).astype(float), I >= J))
        self._shift_cache: dict[float, FloatArray] = {}

    def powers(self, tau: float) -> FloatArray:
        """The flat vector of (t - t0)^k for every coefficient, tau = t - t0."""
        return np.power(tau, self._pow)

    def Lambda(self, t: float, t0: float) -> FloatArray:
        """Lambda(t, t0) of (5.44): the m x n_coeffs block diagonal of L^T(t, t0)."""
        out = np.zeros((self.m, self.n_coeffs))
        out[self._row, np.arange(self.n_coeffs)] = self.powers(t - t0)
        return out

    def Lambda_dot(self, t: float, t0: float) -> FloatArray:
        """d Lambda(t, t0)/dt, the block diagonal of dL^T/dt (used in (5.75), (5.81), (5.87))."""
        out = np.zeros((self.m, self.n_coeffs))
        out[self._row, np.arange(self.n_coeffs)] = self._pow * np.power(t - t0, self._pow_m1)
        return out

    def evaluate(self, coeffs: FloatArray, t: float, t0: float) -> FloatArray:
        """theta^*(t) = Lambda(t, t0) theta(t0) (5.44), without forming Lambda."""
        return np.asarray(np.bincount(self._row, weights=coeffs * self.powers(t - t0), minlength=self.m), dtype=float)

    def evaluate_rate(self, coeffs: FloatArray, t: float, t0: float) -> FloatArray:
        """d theta^*/dt = dLambda/dt theta(t0) (5.81), without forming the matrix."""
        w = coeffs * self._pow * np.power(t - t0, self._pow_m1)
        return np.asarray(np.bincount(self._row, weights=w, minlength=self.m), dtype=float)

    def regressor(self, t: float, t0: float, phi: FloatArray) -> FloatArray:
        """Psi(t, t0) = Lambda^T(t, t0) phi(t) of (5.45a)."""
        return phi[self._row] * self.powers(t - t0)

    def B(self, t_next: float, t_prev: float) -> FloatArray:
        """B(t_{r,i+1}, t_{r,i}) of (5.46): block diagonal of A(t_{r,i+1}, t_{r,i}) (5.42) per parameter.

        Equals ``block_diag(*[shift_matrix(t_next, t_prev, p) for p in orders])`` entry for
        entry (same binomials and powers, tables built once in the constructor).
        """
        return self.shift(float(t_next - t_prev)).copy()

    def shift(self, tau: float) -> FloatArray:
        """B for a window shift of ``tau`` = t_{r,i+1} - t_{r,i} (read-only, cached).

        Window starts t_start + i T give only a handful of distinct differences in
        floating point (9 over 300 windows of 0.1 s), so the matrices are kept by
        ``tau`` (at most :data:`SHIFT_CACHE_SIZE`) and every reset after the first
        few costs a dictionary look-up.
        """
        hit = self._shift_cache.get(tau)
        if hit is not None:
            return hit
        out = np.zeros((self.n_coeffs, self.n_coeffs))
        with np.errstate(invalid="ignore"):
            for off, binom, expo, upper in self._shift_tables:
                k = binom.shape[0]
                out[off : off + k, off : off + k] = binom * np.where(upper, np.power(tau, expo), 0.0)
        out.flags.writeable = False
        if len(self._shift_cache) >= SHIFT_CACHE_SIZE:
            self._shift_cache.clear()
        self._shift_cache[tau] = out
        return out


class ResettingWindow:
    """The resetting times t_{r,i} = t_start + i T of (5.45b) and the window bookkeeping.

    Parameters
    ----------
    T
        Window length (> 0), seconds.
    t_start
        Start of the first window.

    Notes
    -----
    Time stamps are compared with a tolerance of 1e-9 T so that t_k = k dt
    accumulated in floating point lands in the window it belongs to.
    """

    def __init__(self, T: float, t_start: float = 0.0) -> None:
        self.T = positive("window length T", T)
        self.t_start = finite_scalar("t_start", t_start)
        self.index = 0

    @property
    def t0(self) -> float:
        """Start t_{r,i} of the current window."""
        return self.t_start + self.index * self.T

    def index_at(self, t: float) -> int:
        """Index of the window containing time t."""
        return math.floor((t - self.t_start) / self.T + 1e-9)

    def advance(self, t: float) -> tuple[float, float] | None:
        """Move to the window containing ``t``.

        Returns
        -------
        tuple or None
            ``(t_prev, t_new)`` window starts if a reset is due (the caller
            applies B(t_new, t_prev), which equals the product over skipped
            windows since A(t2, t1) A(t1, t0) = A(t2, t0)), else ``None``.

        Raises
        ------
        ValidationError
            If ``t`` lies before the current window (time must not run backwards).
        """
        k = self.index_at(t)
        if k < self.index:
            raise ValidationError(
                f"time must be non-decreasing: t = {t} lies before the current window start {self.t0}"
            )
        if k == self.index:
            return None
        t_prev = self.t0
        self.index = k
        return t_prev, self.t0
