"""The Chapter 4 tick pipeline: the adaptive observer/controller (4.36)-(4.38) split into estimator and law.

:meth:`~lipschitz_ctl.controllers.adaptive_observer.AdaptiveObserverController.step` at t_k
computes u_k (4.36) from the sample x(t_k) and the estimates Θ̂_k, Ẑ_k, then advances Θ̂, Ẑ
((4.37)/(4.46), (4.38)) over the period with the sample held. Over ROS the two halves run in two
nodes, joined by stamp: the estimator node publishes [Θ̂_k, Ẑ_k] and advances them (one ``step``);
the controller node evaluates the same law with the published estimates
(:meth:`~lipschitz_ctl.controllers.adaptive_observer.AdaptiveObserverController.control_law`,
the same operations as ``step``'s), so the loop equals the offline sampled loop
(:func:`~lipschitz_ctl.controllers.adaptive_observer.simulate_sampled`) bit for bit.

The measured state x (n = 2 here) travels as one joint: position x[0], velocity x[1].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from msg_utils.codec import Layout
from msg_utils.conversions import JointSample

from ..controllers.adaptive_observer import AdaptiveObserverController
from ..runtime.ticks import ControlInputs, FloatArray

__all__ = ["AdaptiveEstimator", "AdaptiveLaw", "adaptive_estimate_layout"]


def adaptive_estimate_layout(ctl: AdaptiveObserverController) -> Layout:
    """``/estimator/estimate`` of an adaptive controller: the estimated Θ̂ entries (1-based as in
    (4.15b)) and Ẑ on the observed components, in the order of ``ctl.pack``."""
    form = ctl.form
    theta = [f"Theta_hat[{int(i) + 1}]" for i in form.estimated]
    z = [f"Z_hat[{int(i) + 1}]" for i in form.observed]
    return Layout("adaptive estimate", (*theta, *z))


def _state(sample: JointSample) -> FloatArray:
    return np.array([float(sample.position[0]), float(sample.velocity[0])])


@dataclass
class AdaptiveEstimator:
    """Publishes [Θ̂_k, Ẑ_k] at t_k, then advances them over the period ((4.37)/(4.46), (4.38))."""

    inner: AdaptiveObserverController
    layout: Layout

    def update(self, t: float, period: float, sample: JointSample) -> FloatArray:
        """[Θ̂(t), Ẑ(t)] (before the update with the sample at ``t``)."""
        before = self.inner.estimator_state()
        self.inner.step(t, period, _state(sample))
        return before


@dataclass
class AdaptiveLaw:
    """u = −cᵀx − d − fᵀΘ̂ − ẐᵀGΘ̂ (4.36) from the joint state and the published estimate."""

    inner: AdaptiveObserverController
    layout: Layout

    def update(self, t: float, period: float, inputs: ControlInputs) -> FloatArray:
        """[u(t)]."""
        assert inputs.joint_states is not None and inputs.estimate is not None
        th, zh = self.inner.unpack(np.asarray(inputs.estimate, dtype=float))  # layout order = pack order
        return np.array([self.inner.control_law(t, _state(inputs.joint_states), th, zh)])
