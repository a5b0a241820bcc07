"""Input validation shared by the design library and the runtime classes.

One helper per family, in the spirit of scipy's ``linalg._solvers``: each
returns a clean float array or raises :class:`~lipschitz_ctl.errors.ValidationError`
naming the argument, the expected shape and what it found.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ValidationError

FloatArray = NDArray[np.float64]


def as_matrix(name: str, value: Any, *, rows: int | None = None, cols: int | None = None) -> FloatArray:
    """Return ``value`` as a finite 2-D float array, checking its shape.

    A 1-D input is not promoted silently; scalars are refused.

    Raises
    ------
    ValidationError
        If the value is not 2-D, has the wrong shape, or holds NaN/Inf.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} must be a real matrix, got {type(value).__name__}") from exc
    if arr.ndim != 2:
        raise ValidationError(f"{name} must be 2-D, got an array of shape {arr.shape}")
    if rows is not None and arr.shape[0] != rows:
        raise ValidationError(f"{name} must have {rows} rows, got shape {arr.shape}")
    if cols is not None and arr.shape[1] != cols:
        raise ValidationError(f"{name} must have {cols} columns, got shape {arr.shape}")
    if arr.size == 0:
        raise ValidationError(f"{name} is empty (shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ValidationError(f"{name} holds {bad} non-finite entries (NaN or Inf)")
    return arr


def as_square(name: str, value: Any, *, n: int | None = None) -> FloatArray:
    """Return ``value`` as a finite square matrix (of order ``n`` if given)."""
    arr = as_matrix(name, value)
    if arr.shape[0] != arr.shape[1]:
        raise ValidationError(f"{name} must be square, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValidationError(f"{name} must be {n}x{n}, got shape {arr.shape}")
    return arr


def as_symmetric(name: str, value: Any, *, n: int | None = None, rtol: float = 1e-8) -> FloatArray:
    """Return ``value`` as a symmetric matrix, symmetrized after the check.

    The asymmetry allowed is ``rtol * max(1, ||M||_1)``.
    """
    arr = as_square(name, value, n=n)
    scale = max(1.0, float(np.linalg.norm(arr, 1)))
    asym = float(np.linalg.norm(arr - arr.T, 1))
    if asym > rtol * scale:
        raise ValidationError(
            f"{name} must be symmetric: ||{name} - {name}^T||_1 = {asym:.3g} > {rtol:.1g}*{scale:.3g}"
        )
    return 0.5 * (arr + arr.T)


def as_vector(name: str, value: Any, *, size: int | None = None) -> FloatArray:
    """Return ``value`` as a finite 1-D float array (of length ``size`` if given)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} must be a real vector, got {type(value).__name__}") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim == 2 and 1 in arr.shape:
        arr = arr.reshape(-1)
    if arr.ndim != 1:
        raise ValidationError(f"{name} must be a vector, got an array of shape {arr.shape}")
    if size is not None and arr.shape[0] != size:
        raise ValidationError(f"{name} must have length {size}, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValidationError(f"{name} holds non-finite entries (NaN or Inf): {arr.tolist()}")
    return arr


def positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float > 0 (or >= 0 with ``allow_zero``)."""
    x = finite_scalar(name, value)
    if x < 0 or (x == 0 and not allow_zero):
        raise ValidationError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {x}")
    return x


def finite_scalar(name: str, value: Any) -> float:
    """Return ``value`` as a finite float (cheap enough for per-sample checks)."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name} must be a real number, got {value!r}") from exc
    if not math.isfinite(x):
        raise ValidationError(f"{name} must be finite, got {x}")
    return x


def spectral_abscissa(A: FloatArray) -> float:
    """Largest real part of the eigenvalues of ``A``."""
    return float(np.max(np.linalg.eigvals(A).real))


def symmetrize(M: FloatArray) -> FloatArray:
    """Return ``(M + M^T) / 2``."""
    return 0.5 * (M + M.T)
