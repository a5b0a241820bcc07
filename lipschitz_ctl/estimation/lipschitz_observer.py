"""Runtime Lipschitz observer (2.50): x̂' = Ax̂ + Bu + Φ(x̂, u) + L(y − Cx̂)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ..errors import ValidationError
from ..integrators import rk4_step
from ..validation import as_matrix, as_square, as_vector

FloatArray = NDArray[np.float64]
Nonlinearity = Callable[[FloatArray, FloatArray], FloatArray]


class LipschitzObserver:
    """The observer (2.50) in the original coordinates, with L from (2.51).

    Integration: one classical RK4 step per call with y and u held constant
    over [t, t + dt) (zero-order hold, as sampled by a digital controller).

    Parameters
    ----------
    A, B, C, L
        System matrices of (2.1) and the observer gain (2.51).
    phi
        Φ(x, u) of (2.1a).
    x0
        Initial estimate x̂(0).
    """

    def __init__(
        self, A: object, B: object, C: object, L: object, phi: Nonlinearity, x0: object | None = None
    ) -> None:
        self.A = as_square("A", A)
        n = self.A.shape[0]
        self.B = as_matrix("B", B, rows=n)
        self.C = as_matrix("C", C, cols=n)
        self.L = as_matrix("L", L, rows=n, cols=self.C.shape[0])
        self.phi = phi
        self.x_hat = np.zeros(n) if x0 is None else as_vector("x0", x0, size=n)
        self._t_last: float | None = None

    @property
    def n_outputs(self) -> int:
        return int(self.C.shape[0])

    @property
    def n_inputs(self) -> int:
        return int(self.B.shape[1])

    def reset(self, x0: object) -> None:
        """Set x̂ and forget the time of the last step."""
        self.x_hat = as_vector("x0", x0, size=self.A.shape[0])
        self._t_last = None

    def rhs(self, t: float, x_hat: FloatArray, y: FloatArray, u: FloatArray) -> FloatArray:
        """Right-hand side of (2.50a)."""
        return self.A @ x_hat + self.B @ u + self.phi(x_hat, u) + self.L @ (y - self.C @ x_hat)

    def _check_time(self, t: float, dt: float) -> None:
        if not (np.isfinite(t) and np.isfinite(dt) and dt > 0):
            raise ValidationError(f"need finite t and dt > 0, got t = {t}, dt = {dt}")
        if self._t_last is not None and t < self._t_last:
            raise ValidationError(f"time went backwards: t = {t} < previous step at {self._t_last}")

    def step(self, t: float, dt: float, y: object, u: object) -> FloatArray:
        """Advance x̂ from t to t + dt with measurement y(t) and input u(t); return x̂(t + dt).

        Raises
        ------
        ValidationError
            Wrong sizes, NaN/Inf, dt <= 0 or time going backwards; the
            estimate is left unchanged.
        """
        self._check_time(t, dt)
        yv = as_vector("y", y, size=self.n_outputs)
        uv = as_vector("u", u, size=self.n_inputs)
        self.x_hat = rk4_step(lambda tt, xx: self.rhs(tt, xx, yv, uv), t, self.x_hat, dt)
        self._t_last = t
        return self.x_hat.copy()
