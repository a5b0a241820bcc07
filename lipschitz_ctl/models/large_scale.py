"""Large-scale interconnected plants of Chapter 3 (numpy only).

* Example 3.1 (3.77)/(3.78): two subsystems in companion form, α₁ = α₂ = 0.2,
  h₁ = α₁cos(x₂₂)H₁x, h₂ = α₂cos(x₁₁)H₂x (the stray ``x`` after h₂ in (3.78a)
  is a typo: h₂ already is the interconnection).
* A lightly damped variant (same structure, B, C, H) whose open loop diverges
  for α above a small threshold, so that a decentralized design *matters*.
  Its interconnection uses the sign-definite factor ½(1 + cos(·)) ∈ [0, 1]
  instead of cos(·): with cos(·) the coupling averages out once the states
  are large, and the open loop only settles into a bounded oscillation
  instead of diverging. Both factors satisfy the bound (3.2) with the same αᵢ, Hᵢ.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Interconnection = Callable[[float, FloatArray], FloatArray]
Factor = Literal["cos", "one_plus_cos_half"]


@dataclass(frozen=True)
class LargeScalePlant:
    """Subsystem matrices (3.1), bound data (3.2) and the interconnection h(t, x).

    ``coupling[i] = (j, k)``: subsystem i's factor reads state k of subsystem j
    (0-based), e.g. h₁ = α₁cos(x₂₂)H₁x is ``(1, 1)``.
    """

    A: tuple[FloatArray, ...]
    B: tuple[FloatArray, ...]
    C: tuple[FloatArray, ...]
    alpha: tuple[float, ...]
    H: tuple[FloatArray, ...]
    coupling: tuple[tuple[int, int], ...]
    factor: Factor = "cos"

    @property
    def sizes(self) -> tuple[int, ...]:
        """(n₁, …, n_N)."""
        return tuple(a.shape[0] for a in self.A)

    @property
    def offsets(self) -> tuple[int, ...]:
        """Start of each xᵢ in x, and n at the end."""
        return tuple(int(v) for v in np.cumsum((0, *self.sizes)))

    def interconnection(self) -> Interconnection:
        """h(t, x) = [h₁; …; h_N] with hᵢ = αᵢ·φ(x_{j,k})·Hᵢx, φ = cos or ½(1 + cos)."""
        off = self.offsets
        idx = [off[j] + k for j, k in self.coupling]
        Hs = np.vstack([a * H for a, H in zip(self.alpha, self.H, strict=True)])
        rows = np.concatenate([np.full(H.shape[0], i) for i, H in enumerate(self.H)])
        half = self.factor == "one_plus_cos_half"

        def h(t: float, x: FloatArray) -> FloatArray:
            c = np.cos(x[idx])
            phi = 0.5 * (1.0 + c) if half else c
            return np.asarray(phi[rows] * (Hs @ x), dtype=float)

        return h

    def x0(self, value: float) -> FloatArray:
        """Initial state with every entry equal to ``value`` (x(0) = 5 in Example 3.1)."""
        return np.full(self.offsets[-1], float(value))


def _bounding_matrices(sizes: tuple[int, ...]) -> tuple[FloatArray, ...]:
    """Hᵢ = ones(nᵢ, n)/√(nᵢ·n): all-ones rows normalised to ‖Hᵢ‖ = 1 (Example 3.1)."""
    n = int(sum(sizes))
    return tuple(np.ones((k, n)) / np.sqrt(k * n) for k in sizes)


def companion(coefficients: list[float] | FloatArray) -> FloatArray:
    """Companion matrix of sⁿ + c₁sⁿ⁻¹ + … + cₙ (last row −cₙ, …, −c₁)."""
    c = np.asarray(coefficients, dtype=float)
    n = c.size
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1, :] = -c[::-1]
    return A


def example_3_1(alpha: tuple[float, float] = (0.2, 0.2)) -> LargeScalePlant:
    """Example 3.1, (3.77)-(3.78): A₁ = [[0, 1], [−125, −22.5]], A₂ companion of s³ + 13.5s² + 50s + 37.5."""
    A1 = np.array([[0.0, 1.0], [-125.0, -22.5]])
    A2 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-37.5, -50.0, -13.5]])
    B = (np.array([[0.0], [1.0]]), np.array([[0.0], [0.0], [1.0]]))
    C = (np.array([[1.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    return LargeScalePlant(
        A=(A1, A2), B=B, C=C, alpha=(float(alpha[0]), float(alpha[1])), H=_bounding_matrices((2, 3)),
        coupling=((1, 1), (0, 0)), factor="cos",
    )


def lightly_damped(
    *, zeta: float, omega: float, real_pole: float, alpha: tuple[float, float]
) -> LargeScalePlant:
    """Example 3.1's structure with lightly damped subsystems (the open-loop-diverging case).

    A₁ = companion of s² + 2ζωs + ω², A₂ = companion of (s + p)(s² + 2ζωs + ω²);
    B, C, Hᵢ and the coupling pattern as in Example 3.1; interconnection factor
    ½(1 + cos(·)) (see the module docstring).
    """
    p1 = [2 * zeta * omega, omega**2]
    p2 = np.asarray(np.polymul([1.0, real_pole], [1.0, 2 * zeta * omega, omega**2])[1:], dtype=float)
    base = example_3_1(alpha)
    return LargeScalePlant(
        A=(companion(p1), companion(p2)), B=base.B, C=base.C, alpha=base.alpha, H=base.H,
        coupling=base.coupling, factor="one_plus_cos_half",
    )


def replicated(plant: LargeScalePlant, copies: int) -> LargeScalePlant:
    """``copies`` independent copies of ``plant`` side by side: N = copies·N₀ subsystems.

    Copy c's subsystems read the coupling states of copy c only (hᵢ of copy c is hᵢ of ``plant``
    on copy c's state), each Hᵢ padded with zeros to the stacked state; the bound (3.2) holds with
    the same αᵢ. The decentralized gains of ``plant`` stabilize every copy, which makes it the
    N = 10 benchmark of the node-per-subsystem runtime (five copies of Example 3.1).
    """
    if copies < 1:
        raise ValueError(f"copies must be >= 1, got {copies}")
    n0 = plant.offsets[-1]
    N0 = len(plant.A)
    n = copies * n0
    H = []
    coupling = []
    for c in range(copies):
        for i in range(N0):
            Hi = np.zeros((plant.H[i].shape[0], n))
            Hi[:, c * n0 : (c + 1) * n0] = plant.H[i]
            H.append(Hi)
            j, k = plant.coupling[i]
            coupling.append((c * N0 + j, k))
    return LargeScalePlant(
        A=plant.A * copies, B=plant.B * copies, C=plant.C * copies, alpha=plant.alpha * copies,
        H=tuple(H), coupling=tuple(coupling), factor=plant.factor,
    )
