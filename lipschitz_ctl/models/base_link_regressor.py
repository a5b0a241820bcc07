"""The linear parametrization of the base link (5.102): regressors (5.85)-(5.87), written once.

In the form (5.71) the base link is M = I, C = 0, F = dI/dt, g = f_v qd1 + f_c sgn(qd1) - d with
theta^* = [I, d, f_v, f_c]. With qr_dot = qd_dot_d - Gamma e, qr_ddot = qdd_d - Gamma e_dot::

    Y1 = [qr_ddot, -1, qd1, sgn(qd1)]          (multiplies theta^*)          (5.85)
    Y2 = [(qd1 + qr_dot) / 2, 0, 0, 0]          (multiplies dtheta^*/dt)      (5.86)
    Y  = Y1 Lambda(t, t0) + Y2 dLambda/dt(t, t0)                               (5.87)
       = [qr_ddot, (t - t0) qr_ddot + (qd1 + qr_dot) / 2, -1, -(t - t0), qd1, sgn(qd1)]

for the polynomial orders (1, 1, 0, 0) of Sec. 5.2.3. The sign is smoothed, tanh(v / v_s). The
estimator (5.93) and the control law (5.79) both take their regressors from here; the functions
work on Python floats (six entries: numpy's per-call overhead exceeds the arithmetic).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Polynomial orders of theta^* = [I, d, f_v, f_c] used in Sec. 5.2.3.
BASE_LINK_ORDERS: tuple[int, int, int, int] = (1, 1, 0, 0)
#: Names of the six estimated coefficients.
BASE_LINK_COEFFS: tuple[str, ...] = ("I0", "I1", "d0", "d1", "fv", "fc")

Row4 = tuple[float, float, float, float]
Row6 = tuple[float, float, float, float, float, float]

__all__ = ["BASE_LINK_COEFFS", "BASE_LINK_ORDERS", "base_link_regressor", "base_link_regressors",
           "regressor_rows", "windowed_regressor"]


def regressor_rows(qd1: float, qr_dot: float, qr_ddot: float, sign_smoothing: float) -> tuple[Row4, Row4]:
    """(Y1, Y2) of (5.85)-(5.86) as float tuples: Y1 theta^* + Y2 dtheta^*/dt is the base link's (5.102) torque.

    Y1 theta^* + Y2 dtheta^*/dt = I qr_ddot + dI/dt (qd1 + qr_dot)/2 - d + f_v qd1 + f_c sgn(qd1).
    """
    return (qr_ddot, -1.0, qd1, math.tanh(qd1 / sign_smoothing)), (0.5 * (qd1 + qr_dot), 0.0, 0.0, 0.0)


def windowed_regressor(tau: float, y1: Row4, y2: Row4) -> Row6:
    """Y = Y1 Lambda(t, t0) + Y2 dLambda/dt(t, t0) of (5.87) in closed form for orders (1, 1, 0, 0), tau = t - t0.

    Lambda = blockdiag([1, tau], [1, tau], 1, 1) and dLambda/dt = blockdiag([0, 1], [0, 1], 0, 0).
    """
    return (y1[0], tau * y1[0] + y2[0], y1[1], tau * y1[1], y1[2], y1[3])


def base_link_regressors(qd1: float, qr_dot: float, qr_ddot: float, sign_smoothing: float
                         ) -> tuple[FloatArray, FloatArray]:
    """Y1 and Y2 of (5.85)-(5.86) as arrays (:func:`regressor_rows`).

    Returns
    -------
    Y1, Y2 : ndarray(4)
        Y1 theta^* + Y2 dtheta^*/dt = I qr_ddot + dI/dt (qd1 + qr_dot)/2 - d + f_v qd1 + f_c sgn(qd1).
    """
    y1, y2 = regressor_rows(qd1, qr_dot, qr_ddot, sign_smoothing)
    return np.array(y1), np.array(y2)


def base_link_regressor(tau: float, qd1: float, qr_dot: float, qr_ddot: float, sign_smoothing: float) -> FloatArray:
    """Y of (5.87) as an array (:func:`windowed_regressor`), tau = t - t0:
    Y = [qr_ddot, tau qr_ddot + (qd1 + qr_dot)/2, -1, -tau, qd1, sgn(qd1)]."""
    return np.array(windowed_regressor(tau, *regressor_rows(qd1, qr_dot, qr_ddot, sign_smoothing)))
