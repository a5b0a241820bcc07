"""Fixed-step integrators used by the runtime classes and the simulators.

All runtime algorithms integrate their internal ODEs with the classical
fourth-order Runge-Kutta scheme at the caller's step ``dt`` with the inputs
held constant over the step (zero-order hold, as a digital controller does).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Rhs = Callable[[float, FloatArray], FloatArray]


def rk4_step(f: Rhs, t: float, x: FloatArray, dt: float) -> FloatArray:
    """One classical RK4 step of ``x' = f(t, x)`` from ``t`` to ``t + dt``."""
    k1 = f(t, x)
    k2 = f(t + 0.5 * dt, x + 0.5 * dt * k1)
    k3 = f(t + 0.5 * dt, x + 0.5 * dt * k2)
    k4 = f(t + dt, x + dt * k3)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def euler_step(f: Rhs, t: float, x: FloatArray, dt: float) -> FloatArray:
    """One explicit Euler step (for laws that are themselves discrete-time in the thesis)."""
    return x + dt * f(t, x)
