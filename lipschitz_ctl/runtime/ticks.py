"""The tick interface of the suite's algorithms: ``update(t, period, inputs) -> outputs``.

In the style of ros2_controllers' ``update(time, period)``: one pure call per control period,
time passed in, no ROS. The same objects run in the offline closed loop
(:func:`lipschitz_ctl.scenarios.megatorque.run_closed_loop`), behind the nodes (observer,
estimator, controller) and in the bag replay, so their outputs agree bit for bit by
construction.

* A :class:`TickAlgorithm` (estimator, observer) takes the joint-state sample of the tick and
  returns its published values, in the order of its ``layout``.
* A :class:`ControlLaw` takes the tick's :class:`ControlInputs` (joint states, estimate and/or
  observer state, each decoded by name) and returns the effort per joint.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from msg_utils.codec import Layout
from msg_utils.conversions import JointSample

FloatArray = NDArray[np.float64]

__all__ = ["MAX_GAP_PERIODS", "ControlInputs", "ControlLaw", "TickAlgorithm", "periods_between"]

#: Default cap on the periods an observer integrates across a gap (0.1 s at 500 Hz); beyond it, it re-anchors.
MAX_GAP_PERIODS = 50


def periods_between(t_prev: float | None, t: float, dt: float) -> int:
    """Control periods from the previous sample to this one (1 normally; more after missed samples)."""
    if t_prev is None:
        return 1
    return max(1, round((t - t_prev) / dt))


class TickAlgorithm(Protocol):
    """An estimator or observer: one :meth:`update` per joint-state sample."""

    layout: Layout

    def update(self, t: float, period: float, sample: JointSample) -> FloatArray:
        """Values at run time ``t`` (in ``layout`` order) from the sample of this tick."""
        ...


@dataclass
class ControlInputs:
    """What the controller collected for one tick (each present iff the law's inputs name it).

    ``estimate`` and ``observer`` are in the order of the runtime's estimate / observer
    :class:`~msg_utils.codec.Layout` (the codec decoded them by name).
    """

    joint_states: JointSample | None = None
    estimate: FloatArray | None = None
    observer: FloatArray | None = None


class ControlLaw(Protocol):
    """A control law: one :meth:`update` per tick whose inputs are complete."""

    def update(self, t: float, period: float, inputs: ControlInputs) -> FloatArray:
        """Effort per joint (unsaturated; the controller saturates at the drive's limits)."""
        ...
