"""The flexible link's tick pipeline (Example 2.1): observer (2.50) and u = −K x̂ (2.37)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from msg_utils.codec import Layout
from msg_utils.conversions import JointSample

from ..models.flexible_link import STATE_NAMES
from ..runtime.ticks import MAX_GAP_PERIODS, ControlInputs, FloatArray, periods_between

__all__ = ["FLEXIBLE_LINK_OBSERVER", "FlexibleLinkObserver", "OutputFeedbackLaw"]

#: ``/observer/state`` of the flexible link: x̂ = [θ̂_m, ω̂_m, θ̂_l, ω̂_l].
FLEXIBLE_LINK_OBSERVER = Layout("flexible-link observer state", tuple(f"{n}_hat" for n in STATE_NAMES))


@dataclass
class FlexibleLinkObserver:
    """Observer (2.50) fed from the joint states alone.

    Sample k carries y_k and, in its effort field, the input u_{k−1} that was
    applied over [t_{k−1}, t_k]; so at sample k the observer advances x̂ over
    that interval with (y_{k−1}, u_{k−1}) held — exactly the order of the
    offline loop — and publishes x̂(t_k). Across a gap of more than
    ``max_periods`` periods it does not integrate (the held input is unknown
    over the gap and the loop would be unbounded): it re-anchors x̂ on the
    measurement, x̂ ← x̂ + C⁺(y − C x̂), and counts a reset.
    """

    inner: Any
    layout: Layout = FLEXIBLE_LINK_OBSERVER
    max_periods: int = MAX_GAP_PERIODS
    resets: int = 0
    _prev: tuple[float, FloatArray] | None = None

    def update(self, t: float, period: float, sample: JointSample) -> FloatArray:
        """x̂(t) of (2.50), advanced over the periods since the previous sample."""
        y = np.concatenate([sample.position, sample.velocity])
        if self._prev is not None:
            t_prev, y_prev = self._prev  # advance over [t_prev, t_prev + n dt) in nominal periods
            n = periods_between(t_prev, t, period)
            if n > self.max_periods:
                C = self.inner.C
                x = self.inner.x_hat
                self.inner.x_hat = x + np.linalg.pinv(C) @ (y - C @ x)
                self.resets += 1
            else:
                for i in range(n):
                    self.inner.step(t_prev + i * period, period, y_prev, sample.effort)
        self._prev = (t, y)
        return np.asarray(self.inner.x_hat, dtype=float).copy()


@dataclass
class OutputFeedbackLaw:
    """u = −K x̂ (2.37) with x̂ from the observer (input ``observer``)."""

    controller: Any

    def update(self, t: float, period: float, inputs: ControlInputs) -> FloatArray:
        """u(t) = −K x̂(t)."""
        assert inputs.observer is not None
        self.controller.observer.x_hat = np.asarray(inputs.observer, dtype=float).copy()
        return np.asarray(self.controller.control(), dtype=float).reshape(-1)
