"""Per-scenario wiring of the pure step() classes behind the nodes' uniform interfaces.

A node never knows which thesis example it runs: it asks this module for
the scenario's driver, estimator, observer and control law and calls one
``step``/``compute`` per message. Every numeric thing happens in the
library classes these adapters hold.

Scenarios wired here: ``megatorque`` (Sec. 5.2.3) and ``flexible-link``
(Example 2.1).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from msg_utils.conversions import JointSample

from ..config import get
from ..drivers.base import FloatArray, LifecycleDriver
from ..errors import ConfigError

MEGATORQUE = "megatorque"
FLEXIBLE_LINK = "flexible-link"
SCENARIOS = (MEGATORQUE, FLEXIBLE_LINK)


def _check(scenario: str) -> None:
    if scenario not in SCENARIOS:
        raise ConfigError(f"scenario {scenario!r} has no ROS wiring; wired: {list(SCENARIOS)}")


@dataclass(frozen=True)
class ScenarioWiring:
    """What every node of a scenario agrees on."""

    scenario: str
    joint_names: tuple[str, ...]
    dt: float
    has_estimator: bool
    controller_inputs: tuple[str, ...]  # among "joint_states", "estimate", "observer"
    effort_limits: tuple[float, ...]  # the drive's saturation per joint (inf: none)


def wiring(scenario: str, cfg: Mapping[str, Any], *, law: str = "") -> ScenarioWiring:
    """Joint names, control period and the controller's inputs of ``scenario`` (with control ``law``)."""
    _check(scenario)
    if scenario == MEGATORQUE:
        dt = float(get(cfg, "drive.control_period"))
        law = controller_law(scenario, law)
        inputs = ("joint_states", "estimate") if law == "adaptive" else ("joint_states",)
        limits = tuple(float(v) for v in get(cfg, "arm.tau_max"))
        return ScenarioWiring(scenario, ("base", "elbow"), dt, True, inputs, limits)
    dt = float(get(cfg, "sim.dt"))
    return ScenarioWiring(scenario, ("motor",), dt, False, ("observer",), (math.inf,))


#: Control laws per scenario; the first is the default (controller parameter ``law`` = "").
LAWS = {MEGATORQUE: ("adaptive", "ideal"), FLEXIBLE_LINK: ("output_feedback",)}


def controller_law(scenario: str, law: str = "") -> str:
    """``adaptive`` (5.79) or ``ideal`` (5.107) for the arm, ``output_feedback`` (2.37) for the flexible link.

    Raises
    ------
    ConfigError
        If ``law`` is not one of the scenario's laws.
    """
    _check(scenario)
    choices = LAWS[scenario]
    if not law:
        return choices[0]
    if law not in choices:
        raise ConfigError(f"{scenario}: controller law must be one of {list(choices)}, got {law!r}")
    return law


# ----------------------------------------------------------------------------- driver
def make_driver(scenario: str, cfg: Mapping[str, Any], *, velocity_trip_rev_s: float = 0.0) -> LifecycleDriver:
    """The simulated plant of ``scenario`` behind the JointDriver lifecycle (not configured yet).

    ``velocity_trip_rev_s`` (arm only): trip threshold; 0 = the rated ``drive.max_speed_rev_s`` (3 rev/s).
    """
    _check(scenario)
    if scenario == MEGATORQUE:
        from ..drivers.megatorque import SimulatedMegatorque
        from ..models.megatorque_sim import ArmSimulator

        sim = ArmSimulator.from_config(cfg)
        arm = get(cfg, "arm")
        trip = float(velocity_trip_rev_s) or float(get(cfg, "drive.max_speed_rev_s"))
        return SimulatedMegatorque(
            sim,
            get(cfg, "sim.x0"),
            dt=float(get(cfg, "drive.control_period")),
            effort_limits=arm["tau_max"],
            velocity_trip=trip * 2.0 * np.pi,
        )
    from ..drivers.simulated_model import SimulatedModelDriver
    from ..models.flexible_link import STATE_NAMES, FlexibleLinkModel

    model = FlexibleLinkModel.from_config(get(cfg, "model"))
    return SimulatedModelDriver(
        model.rhs,
        model.C,
        get(cfg, "sim.x0"),
        joint_names=("motor",),
        position_rows=[0],
        velocity_rows=[1],
        effort_limits=[math.inf],
        dt=float(get(cfg, "sim.dt")),
        substeps=int(get(cfg, "sim.plant_substeps")),
        state_labels=STATE_NAMES,
    )


# -------------------------------------------------------------------------- estimator
class Estimator(Protocol):
    labels: tuple[str, ...]

    def step(self, t: float, dt: float, sample: JointSample) -> FloatArray: ...


#: Labels of the published estimate of the arm: θ̂ (5.93), θ̂*(t) (5.80), φ̂*(t) (5.81), window.
ARM_ESTIMATE_LABELS = (
    "I0", "I1", "d0", "d1", "fv", "fc",
    "I_hat", "d_hat", "fv_hat", "fc_hat",
    "Idot_hat", "ddot_hat", "fvdot_hat", "fcdot_hat",
    "t0", "reset",
)


def pack_arm_estimate(est: Any) -> FloatArray:
    """A ``BaseLinkEstimate`` as the values of :data:`ARM_ESTIMATE_LABELS`."""
    return np.concatenate(
        [est.theta_hat, est.theta_star, est.phi_star, [est.t0, 1.0 if est.reset else 0.0]]
    ).astype(float)


def unpack_arm_estimate(t: float, values: FloatArray) -> Any:
    """Rebuild the ``BaseLinkEstimate`` at ``t`` from :func:`pack_arm_estimate` values."""
    from ..estimation.base_link_estimator import BaseLinkEstimate

    v = np.asarray(values, dtype=float)
    return BaseLinkEstimate(
        t=t, t0=float(v[14]), theta_hat=v[0:6].copy(), theta_star=v[6:10].copy(),
        phi_star=v[10:14].copy(), reset=bool(v[15] != 0.0),
    )


@dataclass
class ArmEstimator:
    """The adaptive estimator of Ch. 5 (projected gradient (5.93), windows + resetting (5.96)).

    The adaptation (5.93) assumes the control law (5.79) acts on the arm. While the plant reports
    exactly zero effort on every joint for two samples in a row — its watchdog's zero, a tripped
    drive, hardware that is not enabled — the loop is open and the estimate is held (the windows
    still advance); it adapts again from the next sample with torque. (A single zero sample is the
    start of every run, before the first command: not a pause.)
    """

    inner: Any
    labels: tuple[str, ...] = ARM_ESTIMATE_LABELS
    paused: int = 0
    _zero_before: bool = False

    def step(self, t: float, dt: float, sample: JointSample) -> FloatArray:
        zero = not any(sample.effort.tolist())
        adapt = not (zero and self._zero_before)
        self._zero_before = zero
        if not adapt:
            self.paused += 1
        est = self.inner.step(t, dt, float(sample.position[0]), float(sample.velocity[0]), adapt=adapt)
        return pack_arm_estimate(est)


@dataclass
class ArmIdentifier:
    """Identification mode: modified LS (5.50)-(5.53) or gradient (5.69) on the filtered base-link model.

    Sample k carries q1(t_k), the drive velocity and the torque applied over [t_{k-1}, t_k]: exactly
    what :meth:`BaseLinkIdentifier.step` takes. Published in the layout of :data:`ARM_ESTIMATE_LABELS`.
    """

    inner: Any
    labels: tuple[str, ...] = ARM_ESTIMATE_LABELS

    def step(self, t: float, dt: float, sample: JointSample) -> FloatArray:
        est = self.inner.step(t, dt, float(sample.position[0]), float(sample.velocity[0]), float(sample.effort[0]))
        return pack_arm_estimate(est)


#: Estimator methods of the arm; the first is the default (estimator parameter ``method``).
ESTIMATOR_METHODS = ("adaptive", "ls", "gradient")


def make_estimator(scenario: str, cfg: Mapping[str, Any], method: str = "adaptive") -> Estimator | None:
    """The scenario's parameter estimator, or None (the flexible link has none).

    ``method`` (arm): ``adaptive`` - the projected gradient (5.93) with resetting (5.96);
    ``ls`` / ``gradient`` - identification by (5.50)-(5.53) / (5.69) (config section ``identification``).

    Raises
    ------
    ConfigError
        If ``method`` is not one of :data:`ESTIMATOR_METHODS`.
    """
    _check(scenario)
    if method not in ESTIMATOR_METHODS:
        raise ConfigError(f"estimator method must be one of {list(ESTIMATOR_METHODS)}, got {method!r}")
    if scenario != MEGATORQUE:
        return None
    if method != "adaptive":
        from ..estimation.base_link_identification import BaseLinkIdentifier

        return ArmIdentifier(BaseLinkIdentifier.from_config(cfg, algorithm=method))  # type: ignore[arg-type]
    from ..estimation.base_link_estimator import BaseLinkEstimator

    return ArmEstimator(BaseLinkEstimator.from_config(cfg))


# --------------------------------------------------------------------------- observer
class Observer(Protocol):
    labels: tuple[str, ...]

    def step(self, t: float, dt: float, sample: JointSample) -> FloatArray: ...


def periods_between(t_prev: float | None, t: float, dt: float) -> int:
    """Control periods from the previous sample to this one (1 normally; more after missed samples)."""
    if t_prev is None:
        return 1
    return max(1, round((t - t_prev) / dt))


#: Default cap on the periods an observer integrates across a gap (0.1 s at 500 Hz); beyond it, it re-anchors.
MAX_GAP_PERIODS = 50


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
    labels: tuple[str, ...]
    max_periods: int = MAX_GAP_PERIODS
    resets: int = 0
    _prev: tuple[float, FloatArray] | None = None

    def step(self, t: float, dt: float, sample: JointSample) -> FloatArray:
        y = np.concatenate([sample.position, sample.velocity])
        if self._prev is not None:
            t_prev, y_prev = self._prev  # advance over [t_prev, t_prev + n dt) in nominal periods
            n = periods_between(t_prev, t, dt)
            if n > self.max_periods:
                C = self.inner.C
                x = self.inner.x_hat
                self.inner.x_hat = x + np.linalg.pinv(C) @ (y - C @ x)
                self.resets += 1
            else:
                for i in range(n):
                    self.inner.step(t_prev + i * dt, dt, y_prev, sample.effort)
        self._prev = (t, y)
        return np.asarray(self.inner.x_hat, dtype=float).copy()


@dataclass
class ArmVelocityObserver:
    """Joint-velocity observer of the arm (:mod:`lipschitz_ctl.estimation.joint_velocity_observer`).

    Across a gap of more than ``max_periods`` periods it restarts from the sample (positions and
    the drive's velocities) instead of predicting over the gap, and counts a reset.
    """

    inner: Any
    labels: tuple[str, ...] = ("q_hat[0]", "q_hat[1]", "qd_hat[0]", "qd_hat[1]")
    max_periods: int = MAX_GAP_PERIODS
    resets: int = 0
    _t_prev: float | None = None

    def step(self, t: float, dt: float, sample: JointSample) -> FloatArray:
        n = periods_between(self._t_prev, t, dt)
        self._t_prev = t
        if n > self.max_periods:
            self.resets += 1
            return np.asarray(self.inner.restart(t, sample.position, sample.velocity), dtype=float)
        return np.asarray(self.inner.step(t, sample.position, sample.effort, periods=n), dtype=float)


def make_observer(scenario: str, cfg: Mapping[str, Any], *, max_periods: int = MAX_GAP_PERIODS,
                  bandwidth: float = 60.0, use_model: bool = True) -> Observer:
    """The scenario's state observer (``max_periods``: the gap beyond which it re-anchors; arm:
    corrector ``bandwidth`` [rad/s] and whether it predicts with the model)."""
    _check(scenario)
    if scenario == MEGATORQUE:
        from ..estimation.joint_velocity_observer import JointVelocityObserver

        return ArmVelocityObserver(JointVelocityObserver.from_config(cfg, bandwidth=bandwidth, use_model=use_model),
                                   max_periods=max_periods)
    from ..models.flexible_link import STATE_NAMES
    from ..scenarios.flexible_link import build_design, make_controller

    x_hat0 = np.asarray(get(cfg, "sim.xhat0"), dtype=float)
    ctl = make_controller(build_design(cfg), x_hat0)
    return FlexibleLinkObserver(ctl.observer, tuple(f"{n}_hat" for n in STATE_NAMES), max_periods=max_periods)


# ------------------------------------------------------------------------- controller
@dataclass
class ControlInputs:
    """What the controller node collected for one tick."""

    t: float
    dt: float
    joint_states: JointSample | None = None
    estimate: FloatArray | None = None
    observer: FloatArray | None = None


class ControlLaw(Protocol):
    def compute(self, inputs: ControlInputs) -> FloatArray: ...


@dataclass
class ArmAdaptiveLaw:
    """τ₁ from (5.79) with (5.97); τ₂ from the elbow's torque schedule."""

    controller: Any
    elbow: Any

    def compute(self, inputs: ControlInputs) -> FloatArray:
        s = inputs.joint_states
        assert s is not None and inputs.estimate is not None
        est = unpack_arm_estimate(inputs.t, inputs.estimate)
        tau1 = self.controller.step(inputs.t, inputs.dt, float(s.position[0]), float(s.velocity[0]), est)
        return np.array([tau1, self.elbow(inputs.t)], dtype=float)


@dataclass
class ArmIdealLaw:
    """τ₁ from the ideal controller (5.107) with (5.109); τ₂ from the schedule."""

    controller: Any
    elbow: Any

    def compute(self, inputs: ControlInputs) -> FloatArray:
        s = inputs.joint_states
        assert s is not None
        tau2 = float(self.elbow(inputs.t))
        tau1 = self.controller.step(
            inputs.t, inputs.dt, float(s.position[0]), float(s.velocity[0]),
            float(s.position[1]), float(s.velocity[1]), tau2,
        )
        return np.array([tau1, tau2], dtype=float)


@dataclass
class OutputFeedbackLaw:
    """u = −K x̂ (2.37) with x̂ from the observer node (the lead's ``OutputFeedbackController.control``)."""

    controller: Any
    n_state: int = field(default=4)

    def compute(self, inputs: ControlInputs) -> FloatArray:
        assert inputs.observer is not None
        self.controller.observer.x_hat = np.asarray(inputs.observer, dtype=float).copy()
        return np.asarray(self.controller.control(), dtype=float).reshape(-1)


def make_control_law(scenario: str, cfg: Mapping[str, Any], law: str = "") -> ControlLaw:
    """The scenario's control law (``law`` as in :func:`controller_law`)."""
    _check(scenario)
    if scenario == MEGATORQUE:
        from ..controllers.mechanical import AdaptiveBaseController, IdealBaseController
        from ..models.megatorque_reference import ElbowTorqueSchedule

        elbow = ElbowTorqueSchedule.from_config(cfg)
        if controller_law(scenario, law) == "adaptive":
            return ArmAdaptiveLaw(AdaptiveBaseController.from_config(cfg), elbow)
        return ArmIdealLaw(IdealBaseController.from_config(cfg), elbow)
    from ..scenarios.flexible_link import build_design, make_controller

    return OutputFeedbackLaw(make_controller(build_design(cfg), np.zeros(4)))


def truth_labels(reading_truth: Mapping[str, float]) -> tuple[str, ...]:
    """Ground-truth labels in a stable order (the driver's insertion order)."""
    return tuple(reading_truth.keys())


def as_list(values: Sequence[float] | FloatArray) -> list[float]:
    return [float(v) for v in values]
