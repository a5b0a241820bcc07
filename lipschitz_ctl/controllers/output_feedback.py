"""Runtime output-feedback controller (2.37): u = −K x̂ with x̂ from the observer (2.50)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..estimation.lipschitz_observer import LipschitzObserver
from ..validation import as_matrix, as_vector

FloatArray = NDArray[np.float64]


class OutputFeedbackController:
    """u = −K x̂ (2.37), K from (2.58) (the 1/||B||² of (2.37) is inside K).

    ``step(t, dt, y)`` returns u(t) = −K x̂(t) and then advances the observer
    over [t, t + dt) with y(t) and that u held — the order a sampled
    controller executes it in.
    """

    def __init__(self, K: object, observer: LipschitzObserver, *, u_limit: float | None = None) -> None:
        self.K = as_matrix("K", K, rows=observer.n_inputs, cols=observer.A.shape[0])
        self.observer = observer
        self.u_limit = u_limit

    @property
    def x_hat(self) -> FloatArray:
        return self.observer.x_hat

    def control(self) -> FloatArray:
        """u = −K x̂ at the current estimate (saturated at ±u_limit if set)."""
        u = -self.K @ self.observer.x_hat
        if self.u_limit is not None:
            u = np.clip(u, -self.u_limit, self.u_limit)
        return np.asarray(u, dtype=float)

    def step(self, t: float, dt: float, y: object) -> FloatArray:
        """Return u(t) = −K x̂(t) and advance the observer to t + dt (2.37), (2.50).

        Raises
        ------
        ValidationError
            Bad y or time; nothing changes then.
        """
        yv = as_vector("y", y, size=self.observer.n_outputs)
        u = self.control()
        self.observer.step(t, dt, yv, u)
        return u
