"""The interconnected plant (3.1)/(3.7) of Chapter 3 behind the driver interface (simulation).

    ẋ = A_D x + B_D u + h(t, x),    yᵢ = Cᵢxᵢ                      (3.7), (3.1)

Each ``write(u)`` holds the stacked input u = [u₁; …; u_N] over one period
and advances x by one classical RK4 step from t_k = k·dt — the same floating-
point operations in the same order as the offline sampled loop
(:func:`lipschitz_ctl.scenarios.large_scale.simulate_loop`), so a lockstep run
over ROS reproduces it bit for bit. ``read()`` returns the outputs: the
"joints" of this driver are the input channels uᵢⱼ (effort = the applied input)
and its "positions" the stacked outputs y (one per input channel when every
subsystem has as many outputs as inputs, as in Example 3.1); ``truth`` holds
the whole state x (simulation only).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import scipy.linalg as sla

from ..errors import ValidationError
from ..integrators import rk4_step
from .base import FloatArray, JointLimits, JointReading, LifecycleDriver

Interconnection = Callable[[float, FloatArray], FloatArray]


def channel_names(m: Sequence[int]) -> tuple[str, ...]:
    """``u<i>_<j>``: input j of subsystem i (1-based, as in the thesis)."""
    return tuple(f"u{i + 1}_{j + 1}" for i, mi in enumerate(m) for j in range(mi))


class LargeScaleDriver(LifecycleDriver):
    """N subsystems (3.1) coupled by h(t, x), integrated by RK4 with the input held over each period.

    Parameters
    ----------
    A, B, C
        Per-subsystem matrices Aᵢ (nᵢ×nᵢ), Bᵢ (nᵢ×mᵢ), Cᵢ (lᵢ×nᵢ); lᵢ = mᵢ is required
        (each output travels with its input channel).
    interconnection
        h(t, x) of (3.7) on the stacked state.
    x0
        Initial stacked state.
    dt
        Control period [s].
    """

    def __init__(self, A: Sequence[FloatArray], B: Sequence[FloatArray], C: Sequence[FloatArray],
                 interconnection: Interconnection, x0: FloatArray, dt: float) -> None:
        if not (len(A) == len(B) == len(C)) or not A:
            raise ValidationError(f"A, B, C need one entry per subsystem, got {len(A)}, {len(B)}, {len(C)}")
        self.A = [np.asarray(a, dtype=float) for a in A]
        self.B = [np.asarray(b, dtype=float) for b in B]
        self.C = [np.asarray(c, dtype=float) for c in C]
        sizes = [a.shape[0] for a in self.A]
        m = [b.shape[1] for b in self.B]
        for i, (a, b, c) in enumerate(zip(self.A, self.B, self.C, strict=True)):
            n = a.shape[0]
            if a.shape != (n, n) or b.shape[0] != n or c.shape[1] != n:
                raise ValidationError(f"subsystem {i + 1}: A {a.shape}, B {b.shape}, C {c.shape} do not fit")
            if c.shape[0] != b.shape[1]:
                raise ValidationError(f"subsystem {i + 1}: {c.shape[0]} outputs but {b.shape[1]} inputs "
                                      "(this driver carries one output per input channel)")
        self.offsets = tuple(int(v) for v in np.cumsum((0, *sizes)))
        self.x0 = np.asarray(x0, dtype=float).reshape(-1).copy()
        if self.x0.shape != (self.offsets[-1],):
            raise ValidationError(f"x0 must have {self.offsets[-1]} entries, got {self.x0.size}")
        self.AD = np.asarray(sla.block_diag(*self.A), dtype=float)
        self.BD = np.asarray(sla.block_diag(*self.B), dtype=float)
        self.h = interconnection
        self.m = tuple(m)
        names = channel_names(m)
        inf = np.full(len(names), np.inf)
        super().__init__(names, JointLimits(inf, inf.copy()), dt)
        self.x = self.x0.copy()
        self.k = 0

    @property
    def N(self) -> int:
        """Number of subsystems."""
        return len(self.A)

    def outputs(self) -> list[FloatArray]:
        """[y₁, …, y_N], yᵢ = Cᵢxᵢ (3.1) — computed as the offline loop computes them."""
        off = self.offsets
        return [self.C[i] @ self.x[off[i] : off[i + 1]] for i in range(self.N)]

    def _on_configure(self) -> None:
        self.x = self.x0.copy()
        self.k = 0
        self.applied = np.zeros(len(self.joint_names))

    def _on_read(self) -> JointReading:
        y = np.concatenate(self.outputs())
        truth = {f"x{j + 1}": float(v) for j, v in enumerate(self.x)}
        return JointReading(self.k * self.dt, y, np.zeros_like(y), self.applied.copy(), truth)

    def _on_write(self, applied: FloatArray) -> None:
        t = self.k * self.dt
        Bu = self.BD @ applied
        AD, h = self.AD, self.h

        def f(s: float, x: FloatArray) -> FloatArray:  # (3.7) with u held
            return np.asarray(AD @ x + Bu + h(s, x), dtype=float)

        self.x = rk4_step(f, t, self.x, self.dt)
        self.k += 1
