"""Example 4.2: a second-order system of class (4.13) with p = 2, m = 2 (4.49).

x ∈ R² measured, z ∈ R² unmeasured, θ = [θ₁, θ₂] unknown (true [2, 4])::

    ẋ = Mx + hu + h(f_θᵀ(x)θ + f_zᵀ(x)z + θᵀG_z(x)z),   ż = a_z(x) + B_z(x)z     (4.49)

with M = [[0, 1], [0, 0]], h = [0, 1], d = 0, f_θ = [x₂, x₁], f_z = [x₂, 0],
``G_z = [[x₁/(2 - e^{-|x₂|}), 5], [x₂/(2 - e^{-|x₁|}), 0]]``, a_z = [x₁ + x₂, x₂],
B_z = diag(-1.5 - cos x₁, -1.5 - sin x₂).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

M = np.array([[0.0, 1.0], [0.0, 0.0]])
h = np.array([0.0, 1.0])
THETA_TRUE = np.array([2.0, 4.0])
P = 2
NZ = 2


def d(x: FloatArray) -> float:
    """d(x) = 0 of (4.49a)."""
    return 0.0


def f_theta(x: FloatArray) -> FloatArray:
    """f_θ(x) = [x₂, x₁] of (4.49a)."""
    return np.array([x[1], x[0]])


def f_z(x: FloatArray) -> FloatArray:
    """f_z(x) = [x₂, 0] of (4.49a)."""
    return np.array([x[1], 0.0])


def G_z(x: FloatArray) -> FloatArray:
    """G_z(x) of (4.49a): ``[[x₁/(2 - e^{-|x₂|}), 5], [x₂/(2 - e^{-|x₁|}), 0]]``."""
    return np.array(
        [
            [x[0] / (2.0 - np.exp(-abs(x[1]))), 5.0],
            [x[1] / (2.0 - np.exp(-abs(x[0]))), 0.0],
        ]
    )


def a_z(x: FloatArray) -> FloatArray:
    """a_z(x) = [x₁ + x₂, x₂] of (4.49b)."""
    return np.array([x[0] + x[1], x[1]])


def B_z(x: FloatArray) -> FloatArray:
    """B_z(x) = diag(-1.5 - cos x₁, -1.5 - sin x₂) of (4.49b); B_z ≤ -0.5 I."""
    return np.array([[-1.5 - np.cos(x[0]), 0.0], [0.0, -1.5 - np.sin(x[1])]])


def plant_rhs(x: FloatArray, z: FloatArray, u: float, theta: FloatArray = THETA_TRUE) -> tuple[FloatArray, FloatArray]:
    """(ẋ, ż) of (4.49) for the input u and the (true) parameters θ."""
    fth = f_theta(x)
    drive = u + d(x) + fth @ theta + f_z(x) @ z + theta @ G_z(x) @ z
    return M @ x + h * drive, a_z(x) + B_z(x) @ z
