"""The Megatorque arm's tick pipeline (Sec. 5.2.3): estimator (5.93), identifiers, velocity observer, laws.

The estimate travels as the labelled array :data:`ARM_ESTIMATE` (θ̂ (5.93), θ̂*(t) (5.80),
φ̂*(t) (5.81), the window start and the reset flag), packed and unpacked by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from msg_utils.codec import Layout
from msg_utils.conversions import JointSample

from ..estimation.base_link_estimator import BaseLinkEstimate
from ..models.base_link_regressor import BASE_LINK_COEFFS
from ..runtime.ticks import MAX_GAP_PERIODS, ControlInputs, FloatArray, periods_between

__all__ = [
    "ARM_ESTIMATE",
    "ARM_OBSERVER",
    "ArmAdaptiveLaw",
    "ArmEstimator",
    "ArmIdealLaw",
    "ArmIdentifier",
    "ArmVelocityObserver",
    "pack_arm_estimate",
    "unpack_arm_estimate",
]

THETA_STAR = ("I_hat", "d_hat", "fv_hat", "fc_hat")
PHI_STAR = ("Idot_hat", "ddot_hat", "fvdot_hat", "fcdot_hat")
#: ``/estimator/estimate`` of the arm: θ̂ (5.93), θ̂*(t) (5.80), φ̂*(t) (5.81), window start, reset (5.96).
ARM_ESTIMATE = Layout("base-link estimate", (*BASE_LINK_COEFFS, *THETA_STAR, *PHI_STAR, "t0", "reset"))
#: ``/observer/state`` of the arm: positions and velocities of the joint-velocity observer.
ARM_OBSERVER = Layout("arm observer state", ("q_hat[0]", "q_hat[1]", "qd_hat[0]", "qd_hat[1]"))

_THETA = ARM_ESTIMATE.indices(BASE_LINK_COEFFS)
_STAR = ARM_ESTIMATE.indices(THETA_STAR)
_PHI = ARM_ESTIMATE.indices(PHI_STAR)
_T0 = ARM_ESTIMATE.index("t0")
_RESET = ARM_ESTIMATE.index("reset")
#: Where each layout element sits in [theta_hat, theta_star, phi_star, t0, reset] (found by name).
_FROM_PARTS = np.argsort(np.array([*_THETA, *_STAR, *_PHI, _T0, _RESET]))


def pack_arm_estimate(est: BaseLinkEstimate) -> FloatArray:
    """A ``BaseLinkEstimate`` as the values of :data:`ARM_ESTIMATE` (placed by name)."""
    parts = np.concatenate((est.theta_hat, est.theta_star, est.phi_star, (est.t0, 1.0 if est.reset else 0.0)))
    return parts[_FROM_PARTS]


def unpack_arm_estimate(t: float, values: FloatArray) -> BaseLinkEstimate:
    """The ``BaseLinkEstimate`` at ``t`` from values in :data:`ARM_ESTIMATE` order (read by name)."""
    v = np.asarray(values, dtype=float)
    return BaseLinkEstimate(t=t, t0=float(v[_T0]), theta_hat=v[_THETA], theta_star=v[_STAR], phi_star=v[_PHI],
                            reset=bool(v[_RESET] != 0.0))


@dataclass
class ArmEstimator:
    """The adaptive estimator of Ch. 5 (projected gradient (5.93), windows + resetting (5.96)).

    The adaptation (5.93) assumes the control law (5.79) acts on the arm. While the plant reports
    exactly zero effort on every joint for two samples in a row — its watchdog's zero, a tripped
    drive, hardware that is not enabled — the loop is open and the estimate is held (the windows
    still advance); it adapts again from the next sample with torque. (A single zero sample is the
    start of every run, before the first command: not a pause.) The same while ``open_loop`` is
    set: the estimator node sets it when the base effort applied before the sample was not the
    controller's command (:class:`~lipschitz_ctl.runtime.closed_loop.ClosedLoopJudge`: held,
    ramped, blended or cut by the plant).
    """

    inner: Any
    layout: Layout = ARM_ESTIMATE
    paused: int = 0
    open_loop: bool = False
    #: The joint whose effort (5.79) commands: the one :class:`ClosedLoopJudge` compares.
    law_joint: int = 0
    _zero_before: bool = False

    def update(self, t: float, period: float, sample: JointSample) -> FloatArray:
        """θ̂ at ``t`` from q1 and the drive velocity of ``sample``; (5.93) advanced to t + period."""
        zero = not any(sample.effort.tolist())
        adapt = not (zero and self._zero_before) and not self.open_loop
        self._zero_before = zero
        if not adapt:
            self.paused += 1
        est = self.inner.step(t, period, float(sample.position[0]), float(sample.velocity[0]), adapt=adapt)
        return pack_arm_estimate(est)


@dataclass
class ArmIdentifier:
    """Identification mode: modified LS (5.50)-(5.53) or gradient (5.69) on the filtered base-link model.

    Sample k carries q1(t_k), the drive velocity and the torque applied over [t_{k-1}, t_k]: exactly
    what :meth:`BaseLinkIdentifier.step` takes. Published in the layout :data:`ARM_ESTIMATE`.
    """

    inner: Any
    layout: Layout = ARM_ESTIMATE

    def update(self, t: float, period: float, sample: JointSample) -> FloatArray:
        """The identified θ̂ at ``t`` (5.50)-(5.53) / (5.69) from the sample's q1, drive velocity and torque."""
        est = self.inner.step(t, period, float(sample.position[0]), float(sample.velocity[0]),
                              float(sample.effort[0]))
        return pack_arm_estimate(est)


@dataclass
class ArmVelocityObserver:
    """Joint-velocity observer of the arm (:mod:`lipschitz_ctl.estimation.joint_velocity_observer`).

    Across a gap of more than ``max_periods`` periods it restarts from the sample (positions and
    the drive's velocities) instead of predicting over the gap, and counts a reset.
    """

    inner: Any
    layout: Layout = ARM_OBSERVER
    max_periods: int = MAX_GAP_PERIODS
    resets: int = 0
    _t_prev: float | None = None

    def update(self, t: float, period: float, sample: JointSample) -> FloatArray:
        """[q̂, q̂̇] at ``t`` (predicted over the periods since the previous sample, corrected)."""
        n = periods_between(self._t_prev, t, period)
        self._t_prev = t
        if n > self.max_periods:
            self.resets += 1
            return np.asarray(self.inner.restart(t, sample.position, sample.velocity), dtype=float)
        return np.asarray(self.inner.step(t, sample.position, sample.effort, periods=n), dtype=float)


@dataclass
class ArmAdaptiveLaw:
    """τ₁ from (5.79) with (5.97) and the estimate (inputs ``joint_states``, ``estimate``); τ₂ from the schedule."""

    controller: Any
    elbow: Any

    def update(self, t: float, period: float, inputs: ControlInputs) -> FloatArray:
        """[τ₁, τ₂] at ``t``."""
        s = inputs.joint_states
        assert s is not None and inputs.estimate is not None
        est = unpack_arm_estimate(t, inputs.estimate)
        tau1 = self.controller.step(t, period, float(s.position[0]), float(s.velocity[0]), est)
        return np.array([tau1, self.elbow(t)], dtype=float)


@dataclass
class ArmIdealLaw:
    """τ₁ from the ideal controller (5.107) with (5.109) (input ``joint_states``); τ₂ from the schedule."""

    controller: Any
    elbow: Any

    def update(self, t: float, period: float, inputs: ControlInputs) -> FloatArray:
        """[τ₁, τ₂] at ``t``."""
        s = inputs.joint_states
        assert s is not None
        tau2 = float(self.elbow(t))
        tau1 = self.controller.step(
            t, period, float(s.position[0]), float(s.velocity[0]), float(s.position[1]), float(s.velocity[1]), tau2,
        )
        return np.array([tau1, tau2], dtype=float)
