"""The in-process harness: a scenario's nodes in one process on one EventsExecutor.

``Loop`` builds plant, observer, (estimator,) controller and recorder with
their parameter files (``config/ros.yaml`` + ``config/<scenario>_nodes.yaml``)
and the run's overrides, configures the (lifecycle) plant, waits until
every publisher sees all its subscribers, activates the plant and runs N
seconds in lockstep or real time, drains the recorder, deactivates and cleans
the plant up and tears everything down (also when something fails).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

from msg_utils.qos import RECORDER_DEPTH

from ..errors import LipschitzCtlError
from ..nodes.controller import ControllerNode
from ..nodes.estimator import EstimatorNode
from ..nodes.observer import ObserverNode
from ..nodes.plant import PlantNode
from ..nodes.recorder import RecorderNode, default_bag_name
from ..runtime.registry import get_runtime
from .intra_delivery import IntraProcessDelivery
from .intra_recorder import IntraProcessTap
from .params import as_overrides, node_parameters
from .ros_env import ros_context
from .sim_time import drive_sim_time, share_sim_time

#: Where the recorder runs and how it gets the messages (:attr:`LoopOptions.recorder`).
RECORDER_CHOICES = ("inprocess", "dds", "process")


class HarnessError(LipschitzCtlError):
    """The in-process loop could not be brought up or did not finish in time."""


def spin_executor_until(executor: Any, cond: Callable[[], bool], timeout_s: float, what: str) -> None:
    """Spin ``executor`` until ``cond()`` holds.

    Raises
    ------
    HarnessError
        After ``timeout_s`` s, naming ``what``.
    """
    end = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > end:
            raise HarnessError(f"timed out after {timeout_s:.1f} s waiting for {what}")
        executor.spin_once(timeout_sec=0.01)


def wait_for_links(spin_until: Callable[[Callable[[], bool], float, str], None],
                   links: list[tuple[str, Any, int]], timeout: float) -> None:
    """Spin until every ``(label, publisher, subscribers wanted)`` link is matched.

    Raises
    ------
    HarnessError
        After ``timeout`` s, naming every unmatched link with its count.
    """

    def ok() -> bool:
        return all(pub.get_subscription_count() >= want for _, pub, want in links)

    try:
        spin_until(ok, timeout, "DDS discovery")
    except HarnessError as exc:
        missing = [f"{lbl}: {pub.get_subscription_count()}/{want}" for lbl, pub, want in links
                   if pub.get_subscription_count() < want]
        raise HarnessError(f"{exc}; unmatched: {missing}") from exc


@dataclass
class LoopOptions:
    """How to run the loop."""

    mode: str = "lockstep"
    seconds: float = 2.0
    record: bool = True
    bag_dir: Path = Path("bags")
    bag_name: str | None = None
    domain_id: int | None = None
    node_overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    wall_timeout_s: float | None = None
    match_timeout_s: float = 15.0
    #: The in-process logs keep the last this-many seconds of the run (bounded memory in long runs).
    log_window_s: float = 600.0
    #: ``inprocess``: the recorder node on the loop's executor, fed by the nodes' publishers
    #: (intra-process, :mod:`~lipschitz_ctl.harness.intra_recorder`: records this process's publishers);
    #: ``dds``: the same node subscribing to every topic over DDS (also records other processes'
    #: publishers; ~110-130 µs more per lockstep cycle); ``process``: the colcon ``recorder``
    #: executable as its own process (:class:`~lipschitz_ctl.harness.recorder_process.RecorderProcess`).
    recorder: str = "inprocess"
    #: Hand the estimate, the observer's state and the command to this process's subscribers directly,
    #: run to completion after the publishing callback (:mod:`~lipschitz_ctl.harness.intra_delivery`;
    #: the joint states still cross DDS once per sample). False: every message over DDS.
    intra_process: bool = True


class Loop:
    """Context manager owning the context, the executor and the nodes of one run."""

    def __init__(self, scenario: str, cfg: Mapping[str, Any], opts: LoopOptions) -> None:
        if opts.mode not in ("lockstep", "realtime"):
            raise HarnessError(f"mode must be 'lockstep' or 'realtime', got {opts.mode!r}")
        if not opts.seconds > 0:
            raise HarnessError(f"seconds must be > 0, got {opts.seconds}")
        if opts.recorder not in RECORDER_CHOICES:
            raise HarnessError(f"recorder must be one of {list(RECORDER_CHOICES)}, got {opts.recorder!r}")
        self.scenario = scenario
        self.cfg = cfg
        self.opts = opts
        self.runtime = get_runtime(scenario)
        self.setup = self.runtime.setup(cfg)  # one design for every node of the run
        self.law = str(node_parameters(scenario, "controller", opts.node_overrides.get("controller")).get("law", ""))
        self.law_name = self.runtime.law_name(self.law)
        self.controller_inputs = self.runtime.controller_inputs(self.law)
        self.dt = self.setup.period
        self.nodes: dict[str, Any] = {}
        self._ctx_cm: Any = None
        self.context: Any = None
        self.executor: Any = None
        self.bag: Path | None = None
        self.tap: IntraProcessTap | None = None
        self.delivery: IntraProcessDelivery | None = None
        #: Lockstep: TimeSource subscriptions to /clock in this process (1 when shared).
        self.clock_subscriptions = 0
        self.wall_s = 0.0
        self._diagnostics_before_recorder = 0

    # ------------------------------------------------------------------ build / teardown
    def log_capacity(self) -> int:
        """Rows the in-process logs keep: the whole run, or its last ``log_window_s``."""
        return int(min(self.opts.seconds, self.opts.log_window_s) / self.dt) + 2

    def _params(self, node: str, extra: Mapping[str, Any]) -> list[Any]:
        base = dict(extra)
        base.update(self.opts.node_overrides.get(node, {}))
        return as_overrides(node_parameters(self.scenario, node, base))

    def __enter__(self) -> Loop:
        from rclpy.experimental import EventsExecutor

        self._ctx_cm = ros_context(self.opts.domain_id)
        self.context = self._ctx_cm.__enter__()
        try:
            lock = self.opts.mode == "lockstep"
            common: dict[str, Any] = {"mode": self.opts.mode, "use_sim_time": lock, "scenario": self.scenario}
            if lock and self.opts.record and self.opts.recorder == "process":
                # A recorder process can fall behind the loop; a reliable keep-last writer then overwrites
                # what it has not acknowledged (measured: 3.3 % of every per-tick topic lost in a 30-s run
                # at load 8 with depth 20). The recorder's own depth as slack (bag metadata unchanged).
                common["qos_depth"] = RECORDER_DEPTH
            kw = {"context": self.context, "setup": self.setup}
            cap = self.log_capacity()
            self.nodes["plant"] = PlantNode(
                **kw, log_capacity=cap, parameter_overrides=self._params(
                    "plant", {**common, "duration_s": float(self.opts.seconds), "autostart": False}
                )
            )
            self._transition("configure")
            if self.runtime.has_observer:
                self.nodes["observer"] = ObserverNode(
                    **kw, keep_log=True, log_capacity=cap, parameter_overrides=self._params("observer", common)
                )
            if self.runtime.has_estimator:
                self.nodes["estimator"] = EstimatorNode(
                    **kw, keep_log=True, log_capacity=cap, parameter_overrides=self._params("estimator", common)
                )
            self.nodes["controller"] = ControllerNode(**kw, parameter_overrides=self._params("controller", common))
            if self.opts.intra_process:  # before the recorder's tap, which then records what it delivers
                self.delivery = IntraProcessDelivery()
                self.delivery.attach(self.nodes.values())
            if self.opts.record:
                name = self.opts.bag_name or default_bag_name(f"{self.scenario}-{self.opts.mode}")
                rec_params = {"mode": self.opts.mode, "use_sim_time": lock, "bag_dir": str(self.opts.bag_dir),
                              "bag_name": name}
                if self.opts.recorder == "process":
                    from .recorder_process import RecorderProcess

                    self.nodes["recorder"] = RecorderProcess(
                        context=self.context, mode=self.opts.mode, bag_dir=self.opts.bag_dir, bag_name=name,
                        params=dict(self.opts.node_overrides.get("recorder", {})),
                    )
                elif self.opts.recorder == "dds":
                    self.nodes["recorder"] = RecorderNode(
                        context=self.context, parameter_overrides=self._params("recorder", rec_params)
                    )
                else:  # intra-process: its log times come from the /clock it records, not from a TimeSource
                    params = self._params("recorder", {**rec_params, "use_sim_time": False})
                    rec = RecorderNode(context=self.context, intra_process=True, sim_time=lock,
                                       parameter_overrides=params)
                    self.nodes["recorder"] = rec
                    self.tap = IntraProcessTap(rec)
                    for name, node in self.nodes.items():
                        if name != "recorder":
                            self.tap.attach(node)
                    self.nodes["plant"].idle_hooks.append(rec.flush_pending)  # writes off the sample->command path
                self.bag = self.nodes["recorder"].path
            if lock:  # the plant sets the process's sim-time clocks as it publishes /clock (harness/sim_time.py)
                set_time = drive_sim_time(list(self.nodes.values()))
                if set_time is not None:
                    self.nodes["plant"].clock_hooks.append(set_time)
                else:  # another rclpy: one /clock subscription for all of them
                    self.clock_subscriptions = share_sim_time(list(self.nodes.values()))
            self.executor = EventsExecutor(context=self.context)
            for node in self.nodes.values():
                self.executor.add_node(node)
            if self.delivery is not None:
                self.delivery.bind_executor(self.executor)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _transition(self, name: str) -> None:
        """Drive the plant's lifecycle transition ``name`` (configure, activate, deactivate, cleanup)."""
        plant = self.nodes["plant"]
        from rclpy.lifecycle import TransitionCallbackReturn

        ret = getattr(plant, f"trigger_{name}")()
        if ret != TransitionCallbackReturn.SUCCESS:
            raise HarnessError(f"the plant's {name} transition failed ({ret.to_label()}); "
                               f"lifecycle state {plant.lifecycle_state}")

    def _wind_down(self) -> None:
        """Deactivate (zero torque) and clean the plant up, whatever state it reached."""
        plant = self.nodes.get("plant")
        if plant is None:
            return
        for name, state in (("deactivate", "active"), ("cleanup", "inactive")):
            if plant.lifecycle_state == state:
                self._transition(name)

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        rec = self.nodes.get("recorder")
        if rec is not None:
            rec.close()
        if self.tap is not None:
            self.tap.detach()
            self.tap = None
        if self.delivery is not None:
            self.delivery.detach()
            self.delivery = None
        wind_down_error: HarnessError | None = None
        try:
            self._wind_down()
        except HarnessError as err:  # raised after the teardown below (unless something failed before)
            wind_down_error = err
        if self.executor is not None:
            for node in list(self.nodes.values()):
                try:
                    self.executor.remove_node(node)
                except Exception:  # the executor may already be shut down
                    pass
            self.executor.shutdown(timeout_sec=2.0)
            self.executor = None
        for node in self.nodes.values():
            node.destroy_node()
        self.nodes.clear()
        if self._ctx_cm is not None:
            self._ctx_cm.__exit__(exc_type, exc, tb)
            self._ctx_cm = None
        if wind_down_error is not None and exc_type is None:
            raise wind_down_error

    # --------------------------------------------------------------------------- running
    def spin_for(self, seconds: float) -> None:
        """Spin the executor for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(1e-3, end - time.monotonic())))

    def spin_until(self, cond: Any, timeout_s: float, what: str) -> None:
        """Spin until ``cond()`` holds; raise :class:`HarnessError` naming ``what`` after ``timeout_s``."""
        spin_executor_until(self.executor, cond, timeout_s, what)

    def expected_matches(self) -> list[tuple[str, Any, int]]:
        """(label, publisher, number of subscribers it must see) for every link of the topology."""
        # the recorder: one subscriber of every recorded topic (intra-process: the tap counts it as one)
        rec = 1 if "recorder" in self.nodes else 0
        n = self.nodes
        # observer, estimator, controller, recorder
        state_subs = (1 if "observer" in n else 0) + (1 if "estimator" in n else 0) + 1 + rec
        links = [
            ("plant /joint_states", n["plant"].pub_state, state_subs),
            ("plant /plant/origin", n["plant"].pub_origin, state_subs),
            ("plant /plant/ground_truth", n["plant"].pub_truth, rec),
            ("controller /joint_commands", n["controller"].pub, 1 + rec),
        ]
        if "observer" in n:
            links.append(("observer /observer/state", n["observer"].pub,
                          rec + (1 if "observer" in self.controller_inputs else 0)))
        if n["plant"].pub_clock is not None:
            # the nodes' TimeSource subscription(s) (one when shared), the DDS recorder's raw one
            links.append(("plant /clock", n["plant"].pub_clock, self.clock_subscriptions + rec))
        if "estimator" in n:
            links.append(("estimator /estimator/estimate", n["estimator"].pub,
                          rec + (1 if "estimate" in self.controller_inputs else 0)))
        for name, node in n.items():
            if hasattr(node, "health"):
                links.append((f"{name} /diagnostics", node.health.pub, rec))
        return links

    def wait_matched(self) -> None:
        """Spin until every publisher has discovered all its subscribers (bounded)."""
        links = self.expected_matches()
        wait_for_links(self.spin_until, links, self.opts.match_timeout_s)
        rec = self.nodes.get("recorder")
        if rec is not None and hasattr(rec, "matched"):  # a recorder process: its own view of the matches
            need: dict[str, int] = {}
            for _, pub, want in links:
                if want:
                    need[pub.topic_name] = need.get(pub.topic_name, 0) + 1

            def rec_ok() -> bool:
                return all(rec.matched.get(t, 0) >= n for t, n in need.items())

            self.spin_until(rec_ok, self.opts.match_timeout_s + 15.0, f"the recorder process to match {need}")
            # /diagnostics published while the process was starting never reached it (volatile QoS)
            self._diagnostics_before_recorder = sum(
                node.health.published for node in self.nodes.values() if hasattr(node, "health"))
        if "controller" in self.nodes:
            cmd_sub_ok = lambda: self.nodes["plant"].count_publishers("/joint_commands") >= 1  # noqa: E731
            self.spin_until(cmd_sub_ok, self.opts.match_timeout_s, "the command publisher")

    def run(self) -> None:
        """Start the plant, spin until it has run ``seconds``, then drain the recorder."""
        self.wait_matched()
        plant = self.nodes["plant"]
        # Real time: no cyclic-GC pause inside the 2 ms loop. Freeze what start-up allocated and
        # disable the cyclic collector for the run (reference counting still frees every acyclic
        # message); measured over 10 s: missed ticks 51 -> 10, tick-interval p99 2.40 -> 2.25 ms.
        import gc

        realtime = self.opts.mode == "realtime"
        if realtime:
            gc.collect()
            gc.freeze()
            gc.disable()
        try:
            self._run_started(plant)
        finally:
            if realtime:
                gc.enable()
                gc.unfreeze()

    def _run_started(self, plant: Any) -> None:
        t0 = time.monotonic()
        self._transition("activate")  # autostart false: the run starts at activation
        limit = self.opts.wall_timeout_s
        if limit is None:
            limit = 60.0 + (self.opts.seconds * (40.0 if self.opts.mode == "lockstep" else 3.0))
        self.executor.spin_until_future_complete(plant.done, timeout_sec=limit)
        if not plant.finished:
            raise HarnessError(f"the {self.opts.mode} run did not finish {self.opts.seconds} s within {limit:.0f} s")
        self.wall_s = time.monotonic() - t0
        for node in self.nodes.values():
            h = getattr(node, "health", None)
            if h is not None and h.timer is not None:
                h.timer.cancel()
        if "recorder" in self.nodes:
            try:
                self.spin_until(self.recorder_complete, 10.0 if self.opts.mode == "lockstep" else 2.0,
                                "the recorder to receive every message")
            except HarnessError as exc:
                if self.opts.mode == "lockstep":  # reliable QoS: a missing message is a bug
                    counts = self.nodes["recorder"].counts
                    short = {t: f"{counts.get(t, 0)}/{c}" for t, c in self.published_counts().items()
                             if counts.get(t, 0) < c}
                    raise HarnessError(f"{exc} (recorded/published: {short})") from exc
                # real time: best-effort topics may lose samples; the deficit is reported, not hidden

    def published_counts(self) -> dict[str, int]:
        """Messages each topic's publisher sent (what the bag must hold)."""
        n = self.nodes
        plant = n["plant"]
        out = {
            "/joint_states": plant.ticks,
            "/joint_commands": n["controller"].published,
            "/plant/ground_truth": plant.truth_published,
            "/plant/origin": 1 if plant.origin_stamp is not None else 0,
            "/diagnostics": sum(node.health.published for node in n.values() if hasattr(node, "health"))
            - self._diagnostics_before_recorder,
        }
        if plant.pub_clock is not None:
            out["/clock"] = plant.ticks
        if "observer" in n:
            out["/observer/state"] = n["observer"].published
        if "estimator" in n:
            out["/estimator/estimate"] = n["estimator"].published
        return out

    def recorder_complete(self) -> bool:
        counts = self.nodes["recorder"].counts
        return all(counts.get(t, 0) >= c for t, c in self.published_counts().items())
