"""A generic simulated driver: any ``rhs(t, x, u)`` plant integrated between control ticks.

Used for the scenario models other than the arm (at least the flexible-link
robot (2.59)). The state is integrated with classical RK4
(:func:`lipschitz_ctl.integrators.rk4_step`) over ``substeps`` equal
sub-intervals of each control period with the effort held constant
(zero-order hold). The sensed output is ``y = C x``; each joint reads its
position from row ``position_rows[i]`` of ``y`` and its velocity from row
``velocity_rows[i]``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..errors import ValidationError
from ..integrators import rk4_step
from ..validation import as_matrix, as_vector
from .base import FloatArray, JointLimits, JointReading, LifecycleDriver

Rhs = Callable[[float, FloatArray, FloatArray], FloatArray]


class SimulatedModelDriver(LifecycleDriver):
    """Simulated plant ``x' = rhs(t, x, u)`` with output ``y = C x`` behind the JointDriver lifecycle.

    Parameters
    ----------
    rhs
        Right-hand side ``rhs(t, x, u)``.
    C
        Output matrix (p x n).
    x0
        Initial state (restored by ``configure()``).
    joint_names, position_rows, velocity_rows
        Which rows of ``y`` each joint's position and velocity are.
    effort_limits
        Saturation of each joint's effort (``inf`` for none).
    dt, substeps
        Control period [s] and RK4 sub-steps per period.
    state_labels
        Names of the state entries in the ground truth (default ``x[i]``).
    """

    def __init__(
        self,
        rhs: Rhs,
        C: FloatArray,
        x0: Sequence[float] | FloatArray,
        *,
        joint_names: Sequence[str],
        position_rows: Sequence[int],
        velocity_rows: Sequence[int],
        effort_limits: Sequence[float],
        dt: float,
        substeps: int = 4,
        velocity_limits: Sequence[float] | None = None,
        state_labels: Sequence[str] | None = None,
    ) -> None:
        x0v = as_vector("x0", x0)
        Cm = as_matrix("C", C, cols=x0v.size)
        n_j = len(joint_names)
        if len(position_rows) != n_j or len(velocity_rows) != n_j:
            raise ValidationError(
                f"{n_j} joints need {n_j} position and velocity rows, got {list(position_rows)}, {list(velocity_rows)}"
            )
        for r in (*position_rows, *velocity_rows):
            if not 0 <= int(r) < Cm.shape[0]:
                raise ValidationError(f"output row {r} out of range for C with {Cm.shape[0]} rows")
        if int(substeps) < 1:
            raise ValidationError(f"substeps must be >= 1, got {substeps}")
        vel = np.full(n_j, np.inf) if velocity_limits is None else np.asarray(velocity_limits, dtype=float)
        super().__init__(joint_names, JointLimits(np.asarray(effort_limits, dtype=float), vel), dt)
        self._rhs = rhs
        self.C = Cm
        self.x0 = x0v.copy()
        self.x = x0v.copy()
        self.t = 0.0
        self.substeps = int(substeps)
        self._pos = [int(r) for r in position_rows]
        self._vel = [int(r) for r in velocity_rows]
        labels = list(state_labels) if state_labels is not None else [f"x[{i}]" for i in range(x0v.size)]
        if len(labels) != x0v.size:
            raise ValidationError(f"{len(labels)} state labels for a state of size {x0v.size}")
        self.state_labels = tuple(labels)

    def _on_configure(self) -> None:
        self.x = self.x0.copy()
        self.t = 0.0
        self.applied = np.zeros(len(self.joint_names))

    def _on_read(self) -> JointReading:
        y = self.C @ self.x
        truth = dict(zip(self.state_labels, self.x.tolist()))
        return JointReading(self.t, y[self._pos].copy(), y[self._vel].copy(), self.applied.copy(), truth)

    def _on_write(self, applied: FloatArray) -> None:
        h = self.dt / self.substeps
        u = applied.copy()
        for i in range(self.substeps):
            self.x = rk4_step(lambda t, x: self._rhs(t, x, u), self.t + i * h, self.x, h)
        self.t += self.dt
