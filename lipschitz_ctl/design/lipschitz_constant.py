"""Numerical estimate of a Lipschitz constant, as a check on a user's γ (A2.1, (2.2), (2.46))."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import AssumptionError, ValidationError
from ..validation import as_square, as_vector

FloatArray = NDArray[np.float64]
StateMap = Callable[[FloatArray], FloatArray]


@dataclass(frozen=True)
class LipschitzEstimate:
    """Largest Jacobian 2-norm found on the box, and where.

    ``gamma`` is a *lower* bound of the true Lipschitz constant on the box
    (it is a maximum over samples), so it can refute a claimed γ, not prove it.
    """

    gamma: float
    argmax: FloatArray
    samples: int


def _jacobian(f: StateMap, x: FloatArray, h: FloatArray) -> FloatArray:
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h[i]
        cols.append((np.asarray(f(x + e), dtype=float) - np.asarray(f(x - e), dtype=float)) / (2 * h[i]))
    return np.column_stack(cols)


def estimate_lipschitz_constant(
    phi: StateMap,
    lower: object,
    upper: object,
    *,
    samples: int = 2000,
    transform: object | None = None,
    seed: int = 0,
) -> LipschitzEstimate:
    """Estimate γ of (2.2) for ``phi`` on the box ``lower <= x <= upper``.

    Samples the box uniformly (seeded), takes the spectral norm of a central
    finite-difference Jacobian at each sample and returns the largest. With
    ``transform = T`` it estimates γ' of (2.46)/(2.54) for x ↦ T⁻¹Φ(Tx) on the box
    in the new coordinates.

    Raises
    ------
    ValidationError
        If the box is empty or inconsistent, or ``samples < 1``.
    """
    lo = as_vector("lower", lower)
    hi = as_vector("upper", upper, size=lo.size)
    if np.any(hi <= lo):
        raise ValidationError(f"box must have lower < upper in every coordinate: lower={lo}, upper={hi}")
    if samples < 1:
        raise ValidationError(f"samples must be >= 1, got {samples}")
    if transform is not None:
        T = as_square("transform", transform, n=lo.size)
        Ti = np.linalg.inv(T)

        def f(x: FloatArray) -> FloatArray:
            return Ti @ np.asarray(phi(T @ x), dtype=float)
    else:
        f = phi  # type: ignore[assignment]
    rng = np.random.default_rng(seed)
    h = 1e-6 * np.maximum(1.0, np.abs(hi - lo))
    best, arg = -1.0, lo
    for x in rng.uniform(lo, hi, size=(samples, lo.size)):
        g = float(np.linalg.norm(_jacobian(f, x, h), 2))
        if g > best:
            best, arg = g, x
    return LipschitzEstimate(gamma=best, argmax=np.asarray(arg), samples=samples)


def check_lipschitz_constant(
    phi: StateMap, gamma: float, lower: object, upper: object, *, rtol: float = 1e-3, **kwargs: object
) -> LipschitzEstimate:
    """Check a claimed Lipschitz constant γ (A2.1) against :func:`estimate_lipschitz_constant`.

    Raises
    ------
    AssumptionError
        ``"A2.1 (Lipschitz constant)"`` if a sampled Jacobian norm exceeds γ·(1 + rtol).
    """
    est = estimate_lipschitz_constant(phi, lower, upper, **kwargs)  # type: ignore[arg-type]
    if est.gamma > gamma * (1 + rtol):
        raise AssumptionError(
            "A2.1 (Lipschitz constant)",
            f"claimed γ = {gamma:.6g} but ||∂Φ/∂x|| = {est.gamma:.6g} at x = {np.round(est.argmax, 4).tolist()}",
            gamma=gamma,
            estimate=est.gamma,
        )
    return est
