"""The runtime protocol: everything the ROS layer needs to run one scenario, declared in one object.

A scenario module that runs over ROS declares one :class:`ScenarioRuntime` (``RUNTIME``) and
registers it under the entry-point group ``lipschitz_ctl.runtimes``
(:mod:`lipschitz_ctl.runtime.registry`). The nodes, the in-process harness, the bag replay and
the CLI look it up by name; none of them knows a scenario. No rclpy here: the declaration is
plain data and factories, unit-testable offline.

Per run, :meth:`ScenarioRuntime.setup` binds a configuration and computes the scenario's shared
design once (``prepare``, e.g. the Chapter 2 gains of the flexible link); every node of an
in-process run is built from that one :class:`RuntimeSetup`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from msg_utils.codec import Layout

from ..drivers.base import LifecycleDriver
from ..errors import ConfigError
from .ticks import ControlLaw, TickAlgorithm

FloatArray = NDArray[np.float64]
Params = Mapping[str, Any]

__all__ = ["LawSpec", "RunFn", "RunLogs", "RunRecord", "RuntimeSetup", "ScenarioRuntime"]

#: The inputs a control law may join by stamp.
CONTROLLER_INPUTS = ("joint_states", "estimate", "observer")


@dataclass(frozen=True)
class LawSpec:
    """One control law of a scenario: its factory and the inputs the controller joins for it."""

    make: Callable[[RuntimeSetup], ControlLaw]
    inputs: tuple[str, ...]
    summary: str = ""

    def __post_init__(self) -> None:
        bad = [k for k in self.inputs if k not in CONTROLLER_INPUTS]
        if bad or not self.inputs:
            raise ConfigError(f"law inputs must be a non-empty subset of {list(CONTROLLER_INPUTS)}, got "
                              f"{list(self.inputs)}")


@dataclass
class RunLogs:
    """What one run's nodes logged, as plain arrays (rows = the plant's published samples).

    Filled by the harness from the plant, estimator and observer logs; read by the
    scenario's metric extractors (``ScenarioRuntime.ros_result``) without any ROS object.
    """

    dt: float
    law: str
    tick: NDArray[np.int64]
    stamp: FloatArray
    position: FloatArray
    velocity: FloatArray
    commanded: FloatArray
    truth: FloatArray
    truth_labels: tuple[str, ...]
    observer: dict[float, FloatArray]
    observer_layout: Layout | None
    estimates: dict[float, FloatArray] = field(default_factory=dict)
    estimate_layout: Layout | None = None

    @property
    def t(self) -> FloatArray:
        """Run time of each sample, tick · dt."""
        return np.asarray(self.tick, dtype=float) * self.dt

    def truth_columns(self, names: tuple[str, ...]) -> FloatArray:
        """The ground-truth columns ``names`` (N, len(names)).

        Raises
        ------
        ConfigError
            If the plant published no ground truth named so.
        """
        missing = [n for n in names if n not in self.truth_labels]
        if missing:
            raise ConfigError(f"the run's ground truth has no {missing}; it has {list(self.truth_labels)}")
        return self.truth[:, [self.truth_labels.index(n) for n in names]]

    @staticmethod
    def aligned(history: Mapping[float, FloatArray], stamps: FloatArray, width: int) -> tuple[FloatArray, int]:
        """Rows of ``history`` at ``stamps`` (NaN where nothing was published) and how many were found."""
        out = np.full((len(stamps), width), np.nan)
        found = 0
        for i, s in enumerate(stamps.tolist()):
            row = history.get(s)
            if row is not None:
                out[i] = row
                found += 1
        return out, found


@dataclass
class RunRecord:
    """What one in-process run left behind once its nodes were torn down (``setup``: the run's,
    with its design, for the metric extractors)."""

    timing: dict[str, Any]
    logs: RunLogs
    bag: Path | None
    law: str
    setup: RuntimeSetup | None = None


class RunFn(Protocol):
    """Runs the scenario's nodes once (the harness provides it to ``ros_result``)."""

    def __call__(self, *, overrides: Mapping[str, Mapping[str, Any]] | None = None,
                 record: bool | None = None) -> RunRecord:
        """One run; ``overrides`` = extra node parameters per node, ``record`` = None: as the user asked."""
        ...


def _no_design(cfg: Mapping[str, Any]) -> None:
    return None


@dataclass(frozen=True)
class ScenarioRuntime:
    """The ROS runtime of one scenario (one object per scenario module).

    Attributes
    ----------
    name
        Scenario name (``lipschitz-ctl run <name>``, the nodes' ``scenario`` parameter).
    joint_names
        Joints of ``/joint_states`` and ``/joint_commands``, in order.
    control_period
        ``control_period(cfg)`` [s].
    effort_limits
        ``effort_limits(cfg)``: the drive's saturation per joint (inf: none).
    make_driver
        ``make_driver(setup, plant_params)``: the simulated plant (not configured yet).
    laws
        Control laws by name; the first is the default (controller parameter ``law`` = "").
    estimators
        Estimator factories by method (``make(setup, estimator_params)``); the first is the
        default; empty: the scenario runs no estimator node.
    estimate_layout
        Element names of ``/estimator/estimate`` (None without estimators), or
        ``estimate_layout(setup)`` when they depend on the design (Chapter 4).
    node_params_file
        The scenario's node-parameter file in ``config/`` (``<node>: ros__parameters``).
    default_seconds
        Run length of ``lipschitz-ctl run`` without ``--seconds``.
    ros_result
        ``ros_result(run, cfg, out_dir) -> ScenarioResult``: runs the nodes (``run``, once or
        more) and extracts the offline simulation's metrics and figures from the logs.
    make_observer
        ``make_observer(setup, observer_params)``: the state observer behind the observer node;
        None: the scenario runs no observer node (Chapter 4: the observer (4.38) is part of the
        estimator).
    observer_layout
        Element names of ``/observer/state`` (None without an observer).
    prepare
        ``prepare(cfg)``: the design every node of the run shares, computed once per run.
    replay_errors
        ``replay_errors(logs)``: the replayed estimates/observer states against the ground
        truth a bag recorded (``lipschitz-ctl replay``), or None.
    """

    name: str
    joint_names: tuple[str, ...]
    control_period: Callable[[Mapping[str, Any]], float]
    effort_limits: Callable[[Mapping[str, Any]], tuple[float, ...]]
    make_driver: Callable[[RuntimeSetup, Params], LifecycleDriver]
    laws: Mapping[str, LawSpec]
    node_params_file: str
    default_seconds: float
    ros_result: Callable[[RunFn, Mapping[str, Any], Path], Any]
    make_observer: Callable[[RuntimeSetup, Params], TickAlgorithm] | None = None
    observer_layout: Layout | None = None
    estimators: Mapping[str, Callable[[RuntimeSetup, Params], TickAlgorithm]] = field(default_factory=dict)
    estimate_layout: Layout | Callable[[RuntimeSetup], Layout] | None = None
    prepare: Callable[[Mapping[str, Any]], Any] = _no_design
    replay_errors: Callable[[RunLogs], dict[str, Any]] | None = None

    def __post_init__(self) -> None:
        if not self.laws:
            raise ConfigError(f"runtime {self.name!r} declares no control law")
        if self.estimators and self.estimate_layout is None:
            raise ConfigError(f"runtime {self.name!r} has estimators but no estimate_layout")
        if (self.make_observer is None) != (self.observer_layout is None):
            raise ConfigError(f"runtime {self.name!r}: make_observer and observer_layout go together")
        for law, spec in self.laws.items():
            needs = {"estimate": self.has_estimator, "observer": self.has_observer}
            missing = [k for k in spec.inputs if k in needs and not needs[k]]
            if missing:
                raise ConfigError(f"runtime {self.name!r}: law {law!r} joins {missing}, which it does not declare")
        if not self.default_seconds > 0:
            raise ConfigError(f"runtime {self.name!r}: default_seconds must be > 0, got {self.default_seconds}")

    @property
    def has_observer(self) -> bool:
        """Whether the scenario runs an observer node."""
        return self.make_observer is not None

    @property
    def has_estimator(self) -> bool:
        """Whether the scenario runs an estimator node."""
        return bool(self.estimators)

    def law_name(self, law: str = "") -> str:
        """``law``, or the default law for ""; a ConfigError for a law the scenario does not have."""
        if not law:
            return next(iter(self.laws))
        if law not in self.laws:
            raise ConfigError(f"{self.name}: controller law must be one of {list(self.laws)}, got {law!r}")
        return law

    def controller_inputs(self, law: str = "") -> tuple[str, ...]:
        """The inputs the controller joins by stamp for ``law``."""
        return self.laws[self.law_name(law)].inputs

    def estimator_method(self, method: str = "") -> str:
        """``method``, or the default estimator method for ""."""
        if not self.estimators:
            raise ConfigError(f"scenario {self.name!r} has no parameter estimator")
        if not method:
            return next(iter(self.estimators))
        if method not in self.estimators:
            raise ConfigError(f"estimator method must be one of {list(self.estimators)}, got {method!r}")
        return method

    def setup(self, cfg: Mapping[str, Any]) -> RuntimeSetup:
        """Bind ``cfg``; the shared design (:attr:`prepare`) is computed once, when first needed."""
        return RuntimeSetup(self, cfg)


class RuntimeSetup:
    """A runtime bound to one configuration, with its design computed once; the nodes' factory.

    :attr:`design` runs the runtime's ``prepare(cfg)`` on first access and keeps the result, so
    every node built from one setup (the in-process harness builds them all from one) shares one
    design computation, and a node that needs no design (the plant) never computes it.
    """

    def __init__(self, runtime: ScenarioRuntime, cfg: Mapping[str, Any]) -> None:
        self.runtime = runtime
        self.cfg = cfg
        self._design: Any = None
        self.design_computations = 0

    @property
    def design(self) -> Any:
        """``runtime.prepare(cfg)``, computed on first access."""
        if not self.design_computations:
            self._design = self.runtime.prepare(self.cfg)
            self.design_computations += 1
        return self._design

    @property
    def period(self) -> float:
        """The control period [s]."""
        return float(self.runtime.control_period(self.cfg))

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.runtime.joint_names

    @property
    def estimate_layout(self) -> Layout | None:
        """The layout of ``/estimator/estimate`` for this configuration (None without estimators)."""
        lay = self.runtime.estimate_layout
        return lay(self) if callable(lay) else lay

    @property
    def effort_limits(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self.runtime.effort_limits(self.cfg))

    def driver(self, params: Params | None = None) -> LifecycleDriver:
        """A new simulated plant (the plant node's parameters in ``params``)."""
        return self.runtime.make_driver(self, params or {})

    def observer(self, params: Params | None = None) -> TickAlgorithm:
        """A new observer (the observer node's parameters in ``params``).

        Raises
        ------
        ConfigError
            If the scenario has no observer.
        """
        if self.runtime.make_observer is None:
            raise ConfigError(f"scenario {self.runtime.name!r} has no observer node")
        return self.runtime.make_observer(self, params or {})

    def estimator(self, method: str = "", params: Params | None = None) -> TickAlgorithm:
        """A new estimator of ``method`` (default: the first)."""
        return self.runtime.estimators[self.runtime.estimator_method(method)](self, params or {})

    def law(self, name: str = "") -> ControlLaw:
        """A new control law ``name`` (default: the first)."""
        return self.runtime.laws[self.runtime.law_name(name)].make(self)
