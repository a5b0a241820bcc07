"""Decentralized observer-based controllers (3.43)/(3.44) as runtime step classes.

Each subsystem i runs

    uᵢ = Kᵢx̂ᵢ                                           (3.43)
    dx̂ᵢ/dt = Aᵢx̂ᵢ + Bᵢuᵢ + Lᵢ(yᵢ − Cᵢx̂ᵢ)                 (3.44)

using only its own output yᵢ. ``step(t, dt, y_i)`` returns the input to apply
over [t, t + dt] (uᵢ = Kᵢx̂ᵢ(t), held constant as a digital controller does) and
advances x̂ᵢ to t + dt by RK4 with yᵢ and uᵢ held (zero-order hold). Time is
passed in, never read from a clock.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ValidationError
from ..integrators import rk4_step
from ..validation import as_matrix, as_square, as_vector, finite_scalar, positive

FloatArray = NDArray[np.float64]


class LocalController:
    """Observer (3.44) plus estimated-state feedback (3.43) of one subsystem.

    Parameters
    ----------
    A, B, C
        The subsystem's matrices (nᵢ×nᵢ, nᵢ×mᵢ, lᵢ×nᵢ).
    K, L
        Controller gain (mᵢ×nᵢ) and observer gain (nᵢ×lᵢ).
    xhat0
        Initial estimate (default zero, as in Example 3.1).
    """

    def __init__(self, A: Any, B: Any, C: Any, K: Any, L: Any, xhat0: Any = None) -> None:
        self.A = as_square("A", A)
        n = self.A.shape[0]
        self.B = as_matrix("B", B, rows=n)
        self.C = as_matrix("C", C, cols=n)
        self.K = as_matrix("K", K, rows=self.B.shape[1], cols=n)
        self.L = as_matrix("L", L, rows=n, cols=self.C.shape[0])
        self._x = np.zeros(n) if xhat0 is None else as_vector("xhat0", xhat0, size=n).copy()
        self._t: float | None = None

    @property
    def n(self) -> int:
        """State dimension."""
        return int(self.A.shape[0])

    @property
    def xhat(self) -> FloatArray:
        """Current estimate x̂ᵢ (a copy)."""
        return self._x.copy()

    def output(self) -> FloatArray:
        """uᵢ = Kᵢx̂ᵢ (3.43) at the current estimate."""
        return np.asarray(self.K @ self._x, dtype=float)

    def reset(self, xhat0: Any = None) -> None:
        """Restart from ``xhat0`` (default zero) with no time history."""
        self._x = np.zeros(self.n) if xhat0 is None else as_vector("xhat0", xhat0, size=self.n).copy()
        self._t = None

    def step(self, t: float, dt: float, y: Any) -> FloatArray:
        """Return uᵢ(t) = Kᵢx̂ᵢ(t) and advance (3.44) from t to t + dt.

        Raises
        ------
        ValidationError
            Non-finite t, dt ≤ 0, time going backwards, or y of the wrong size —
            before any state changes.
        """
        tt = finite_scalar("t", t)
        h = positive("dt", dt)
        yv = as_vector("y", y, size=self.C.shape[0])
        if self._t is not None and tt < self._t - 1e-12 * max(1.0, abs(self._t)):
            raise ValidationError(f"time went backwards: t = {tt} < previous t = {self._t}")
        u = self.output()
        A, B, C, L = self.A, self.B, self.C, self.L
        Bu = B @ u
        Ly = L @ yv

        def rhs(_s: float, x: FloatArray) -> FloatArray:
            return np.asarray(A @ x + Bu + Ly - L @ (C @ x), dtype=float)

        self._x = rk4_step(rhs, tt, self._x, h)
        self._t = tt + h
        return u


class DecentralizedController:
    """N independent :class:`LocalController` objects: subsystem i sees only yᵢ.

    ``step(t, dt, ys)`` hands ``ys[i]`` to controller i alone and returns the
    list of inputs uᵢ; there is no information exchange between subsystems.
    """

    def __init__(self, controllers: Sequence[LocalController]) -> None:
        if not controllers:
            raise ValidationError("a decentralized controller needs at least one local controller")
        self.controllers = list(controllers)

    @classmethod
    def from_gains(
        cls,
        A: Sequence[Any],
        B: Sequence[Any],
        C: Sequence[Any],
        K: Sequence[Any],
        L: Sequence[Any],
        xhat0: Sequence[Any] | None = None,
    ) -> DecentralizedController:
        """Build from per-subsystem matrices and gains (lists of equal length)."""
        lengths = {len(A), len(B), len(C), len(K), len(L)}
        if len(lengths) != 1:
            raise ValidationError(f"A, B, C, K, L must have one entry per subsystem, got lengths {sorted(lengths)}")
        x0s: Sequence[Any] = xhat0 if xhat0 is not None else [None] * len(A)
        if len(x0s) != len(A):
            raise ValidationError(f"xhat0 must have {len(A)} entries, got {len(x0s)}")
        return cls([LocalController(*args) for args in zip(A, B, C, K, L, x0s, strict=True)])

    @property
    def N(self) -> int:
        """Number of subsystems."""
        return len(self.controllers)

    def xhat(self) -> FloatArray:
        """Stacked estimate [x̂₁; …; x̂_N]."""
        return np.concatenate([c.xhat for c in self.controllers])

    def step(self, t: float, dt: float, ys: Sequence[Any]) -> list[FloatArray]:
        """Step every local controller with its own output; returns [u₁, …, u_N].

        All inputs are validated before any local state changes.
        """
        if len(ys) != self.N:
            raise ValidationError(f"need one output per subsystem ({self.N}), got {len(ys)}")
        finite_scalar("t", t)
        positive("dt", dt)
        for i, (c, y) in enumerate(zip(self.controllers, ys, strict=True)):
            as_vector(f"y_{i + 1}", y, size=c.C.shape[0])
        return [c.step(t, dt, y) for c, y in zip(self.controllers, ys, strict=True)]
