"""Shared pieces of the Chapter 6 bounds: μ_m, μ_M and hypothesis checks.

The thesis states Lemma 6.2, Theorem 6.5 and Lemma 6.4 for complex matrices
(``ᴴ`` = conjugate transpose), so these helpers accept real or complex input;
real input stays real.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import AssumptionError, ValidationError
from ...validation import as_square

Array = NDArray[Any]
"""A real (float64) or complex (complex128) array."""

MatrixFunction = Callable[[float], Any]
"""A time-varying coefficient ``t -> M(t)`` (an n×n array)."""

PSD_RTOL = 1e-10
"""Default relative tolerance of the Hermitian (relative to ‖M‖_F) and semi-definiteness (‖M‖₂) checks."""


@dataclass(frozen=True)
class TraceBounds:
    """Lower and upper bound on a trace: ``lower <= tr(·) <= upper``.

    ``upper`` may be ``inf`` where the result gives no finite upper bound.
    """

    lower: float
    upper: float

    def contains(self, value: float, *, rtol: float = 1e-9) -> bool:
        """Whether ``lower - rtol·|value| <= value <= upper + rtol·|value|``."""
        slack = rtol * abs(value)
        return bool(self.lower - slack <= value <= self.upper + slack)


def as_square_any(name: str, value: Any, *, n: int | None = None) -> Array:
    """A finite square matrix, float64 if real, complex128 if it has a non-zero imaginary part."""
    if np.iscomplexobj(value):
        arr = np.asarray(value, dtype=complex)
        if not np.any(arr.imag):
            return as_square(name, arr.real, n=n)
        if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.size == 0:
            raise ValidationError(f"{name} must be a non-empty square matrix, got shape {arr.shape}")
        if n is not None and arr.shape[0] != n:
            raise ValidationError(f"{name} must be {n}x{n}, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValidationError(f"{name} holds {int(np.count_nonzero(~np.isfinite(arr)))} non-finite entries")
        return arr
    return as_square(name, value, n=n)


def _adjoint(M: Array) -> Array:
    return M.T.conj() if np.iscomplexobj(M) else M.T


def hermitian_part(M: Array) -> Array:
    """``(M + Mᴴ) / 2``."""
    return 0.5 * (M + _adjoint(M))


def mu_min(M: Array) -> float:
    """μ_m(M) ≜ λ_min((M + Mᴴ)/2), defined in Lemma 6.2 (6.36)."""
    return float(np.linalg.eigvalsh(hermitian_part(np.asarray(M)))[0])


def mu_max(M: Array) -> float:
    """μ_M(M) ≜ λ_max((M + Mᴴ)/2), defined in Lemma 6.2 (6.36); the logarithmic 2-norm of M."""
    return float(np.linalg.eigvalsh(hermitian_part(np.asarray(M)))[-1])


def mu_pair(M: Array) -> tuple[float, float]:
    """``(μ_m(M), μ_M(M))`` from one eigenvalue decomposition."""
    w = np.linalg.eigvalsh(hermitian_part(np.asarray(M)))
    return float(w[0]), float(w[-1])


def require_hermitian(name: str, M: Array, condition: str, *, rtol: float = PSD_RTOL, where: str = "") -> Array:
    """Return the Hermitian part of ``M`` after checking ``‖M − Mᴴ‖_F <= rtol·‖M‖_F``.

    Raises
    ------
    AssumptionError
        Naming ``condition`` and the asymmetry found.
    """
    Mh = _adjoint(M)
    scale = float(np.linalg.norm(M))
    asym = float(np.linalg.norm(M - Mh))
    if asym > rtol * scale:
        raise AssumptionError(
            condition,
            f"{where}{name} must be symmetric (Hermitian): ‖{name} − {name}ᴴ‖_F = {asym:.3g} > {rtol:.1g}·‖{name}‖_F = "
            f"{rtol * scale:.3g}",
            asymmetry=asym,
            norm=scale,
        )
    return 0.5 * (M + Mh)


def require_psd(name: str, M: Array, condition: str, *, rtol: float = PSD_RTOL, where: str = "") -> Array:
    """Return ``M`` (Hermitian part) after checking ``M = Mᴴ ≥ 0`` up to ``rtol·‖M‖₂``.

    ``where`` (e.g. ``"at t = 1.5: "``) is put in front of the message.

    Raises
    ------
    AssumptionError
        Naming ``condition`` and the most negative eigenvalue.
    """
    H = require_hermitian(name, M, condition, rtol=rtol, where=where)
    w = np.linalg.eigvalsh(H)
    lo, hi = float(w[0]), float(w[-1])
    if lo < -rtol * max(-lo, hi):
        raise AssumptionError(
            condition,
            f"{where}{name} must be positive semi-definite: λ_min({name}) = {w[0]:.6g} < 0 (λ_max = {w[-1]:.6g})",
            lambda_min=float(w[0]),
            lambda_max=float(w[-1]),
        )
    return H


def semidefinite_sign(name: str, M: Array, condition: str, *, rtol: float = PSD_RTOL) -> int:
    """+1 if ``M ≥ 0``, −1 if ``M ≤ 0`` (and not ≥ 0), after checking ``M = Mᴴ``.

    Raises
    ------
    AssumptionError
        If ``M`` is indefinite (beyond ``rtol·‖M‖₂``).
    """
    H = require_hermitian(name, M, condition, rtol=rtol)
    w = np.linalg.eigvalsh(H)
    tol = rtol * float(np.max(np.abs(w)))
    if w[0] >= -tol:
        return 1
    if w[-1] <= tol:
        return -1
    raise AssumptionError(
        condition,
        f"{name} must be semi-definite (≥ 0, or ≤ 0 for Remark 6.12): eigenvalues span "
        f"[{w[0]:.6g}, {w[-1]:.6g}]",
        lambda_min=float(w[0]),
        lambda_max=float(w[-1]),
    )


def coefficient(
    name: str, value: Any, *, t0: float = 0.0, n: int | None = None
) -> tuple[MatrixFunction, int, bool]:
    """Normalize a constant matrix or a callable ``t -> matrix`` into a checked callable.

    A callable is evaluated once at ``t0`` to learn (and check) its size.
    Returns ``(f, n, constant)``; the callable validates shape and finiteness at every call.
    """
    if callable(value):
        M0 = as_square_any(f"{name}({t0:.6g})", value(t0), n=n)
        size = M0.shape[0]

        dtype = M0.dtype

        def f(t: float) -> Array:
            M = np.asarray(value(t))
            if M.shape != (size, size):
                raise ValidationError(f"{name}({t:.6g}) must be {size}x{size}, got shape {M.shape}")
            if not np.all(np.isfinite(M)):
                raise ValidationError(f"{name}({t:.6g}) holds non-finite entries (NaN or Inf)")
            if M.dtype != dtype and not np.iscomplexobj(M):
                M = M.astype(dtype)
            return M

        return f, size, False
    M = as_square_any(name, value, n=n)

    def const(t: float) -> Array:
        return M

    return const, M.shape[0], True
