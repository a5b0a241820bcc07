"""The decentralized controller of Chapter 3 over ROS, in-process: one controller node per subsystem.

:class:`DecentralizedLoop` builds the interconnected plant as one lifecycle
node (:class:`~lipschitz_ctl.nodes.large_scale_plant.LargeScalePlantNode`
behind :class:`~lipschitz_ctl.drivers.large_scale.LargeScaleDriver`) and N
:class:`~lipschitz_ctl.nodes.subsystem_controller.SubsystemControllerNode`
(``controller_1`` … ``controller_N``), each subscribed to its own output only,
on one EventsExecutor; optionally a recorder of every topic. It configures the
plant, waits until every link is matched, activates it, spins until the run's
N samples are done, and returns the trajectory in the offline
:class:`~lipschitz_ctl.scenarios.large_scale.Trace` form. In lockstep it is
the offline sampled loop (:func:`~lipschitz_ctl.scenarios.large_scale.simulate_loop`)
bit for bit: the same operations on the same numbers, with the messages in
between carrying float64 exactly.

:func:`run_large_scale` is the ``lipschitz-ctl run large-scale-are|large-scale-lmi`` runner.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from ..controllers.decentralized import LocalController
from ..drivers.large_scale import LargeScaleDriver
from ..models.large_scale import LargeScalePlant
from ..scenarios.large_scale import Trace
from .loop import HarnessError, spin_executor_until, wait_for_links
from .ros_env import ros_context


@dataclass
class DecentralizedOptions:
    """How to run the decentralized loop."""

    mode: str = "lockstep"
    seconds: float = 1.0
    dt: float = 0.001
    x0: float = 5.0
    xhat0: float = 0.0
    record: bool = False
    bag_dir: Path = Path("bags")
    bag_name: str | None = None
    domain_id: int | None = None
    match_timeout_s: float = 30.0
    wall_timeout_s: float | None = None
    lockstep_timeout_s: float = 0.5
    diagnostics_period_s: float = 1.0
    scenario: str = "large-scale"


class DecentralizedLoop:
    """Context manager: the plant node, N controller nodes (and a recorder) on one executor."""

    def __init__(self, plant: LargeScalePlant, K: Sequence[Any], L: Sequence[Any], opts: DecentralizedOptions) -> None:
        if opts.mode not in ("lockstep", "realtime"):
            raise HarnessError(f"mode must be 'lockstep' or 'realtime', got {opts.mode!r}")
        if not opts.seconds > 0:
            raise HarnessError(f"seconds must be > 0, got {opts.seconds}")
        if not (len(K) == len(L) == len(plant.A)):
            raise HarnessError(f"{len(plant.A)} subsystems but {len(K)} K and {len(L)} L blocks")
        self.plant_model = plant
        self.K = [np.asarray(k, dtype=float) for k in K]
        self.L = [np.asarray(v, dtype=float) for v in L]
        self.opts = opts
        #: samples t_k = k dt, k = 0 .. steps (as the offline loop with t_final = seconds)
        self.steps = round(opts.seconds / opts.dt)
        self.nodes: dict[str, Any] = {}
        self.controllers: list[Any] = []
        self.plant: Any = None
        self.executor: Any = None
        self.context: Any = None
        self._ctx_cm: Any = None
        self.bag: Path | None = None
        self.wall_s = 0.0

    @property
    def N(self) -> int:
        """Number of subsystems (= controller nodes)."""
        return len(self.plant_model.A)

    def __enter__(self) -> DecentralizedLoop:
        from rclpy.experimental import EventsExecutor
        from rclpy.parameter import Parameter

        from ..nodes.large_scale_plant import LargeScalePlantNode
        from ..nodes.subsystem_controller import SubsystemControllerNode

        o = self.opts
        self._ctx_cm = ros_context(o.domain_id)
        self.context = self._ctx_cm.__enter__()
        try:
            lock = o.mode == "lockstep"
            sim_time = [Parameter("use_sim_time", value=lock)]
            pm = self.plant_model
            driver = LargeScaleDriver(pm.A, pm.B, pm.C, pm.interconnection(), pm.x0(o.x0), o.dt)
            self.plant = LargeScalePlantNode(
                driver=driver, mode=o.mode, n_ticks=self.steps + 1, lockstep_timeout_s=o.lockstep_timeout_s,
                log_capacity=self.steps + 2, diagnostics_period_s=o.diagnostics_period_s, scenario=o.scenario,
                context=self.context,
            )
            self.nodes["large_scale_plant"] = self.plant
            self._transition("configure")
            for i in range(self.N):
                local = LocalController(pm.A[i], pm.B[i], pm.C[i], self.K[i], self.L[i],
                                        xhat0=np.full(pm.sizes[i], float(o.xhat0)))
                node = SubsystemControllerNode(index=i + 1, local=local, dt=o.dt, mode=o.mode, context=self.context,
                                               diagnostics_period_s=o.diagnostics_period_s,
                                               parameter_overrides=sim_time)
                self.controllers.append(node)
                self.nodes[node.get_name()] = node
            if o.record:
                from msg_utils.topics import large_scale_topic_types

                from ..nodes.recorder import RecorderNode, default_bag_name

                name = o.bag_name or default_bag_name(f"{o.scenario}-{o.mode}")
                rec = RecorderNode(context=self.context, topic_types=large_scale_topic_types(self.N),
                                   parameter_overrides=[*sim_time, Parameter("mode", value=o.mode),
                                                        Parameter("bag_dir", value=str(o.bag_dir)),
                                                        Parameter("bag_name", value=name)])
                self.nodes["recorder"] = rec
                self.bag = rec.path
            self.executor = EventsExecutor(context=self.context)
            for node in self.nodes.values():
                self.executor.add_node(node)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _transition(self, name: str) -> None:
        from rclpy.lifecycle import TransitionCallbackReturn

        if getattr(self.plant, f"trigger_{name}")() != TransitionCallbackReturn.SUCCESS:
            raise HarnessError(f"the large-scale plant's {name} transition failed "
                               f"(lifecycle state {self.plant.lifecycle_state})")

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        rec = self.nodes.get("recorder")
        if rec is not None:
            rec.close()
        if self.plant is not None:
            for name, state in (("deactivate", "active"), ("cleanup", "inactive")):
                if self.plant.lifecycle_state == state:
                    getattr(self.plant, f"trigger_{name}")()
        if self.executor is not None:
            for node in self.nodes.values():
                try:
                    self.executor.remove_node(node)
                except Exception:  # the executor may already be shut down
                    pass
            self.executor.shutdown(timeout_sec=2.0)
            self.executor = None
        for node in self.nodes.values():
            node.destroy_node()
        self.nodes.clear()
        self.controllers.clear()
        if self._ctx_cm is not None:
            self._ctx_cm.__exit__(exc_type, exc, tb)
            self._ctx_cm = None

    # ------------------------------------------------------------------------- running
    def spin_until(self, cond: Any, timeout_s: float, what: str) -> None:
        """Spin until ``cond()``; :class:`HarnessError` naming ``what`` after ``timeout_s``."""
        spin_executor_until(self.executor, cond, timeout_s, what)

    def links(self) -> list[tuple[str, Any, int]]:
        """(label, publisher, subscribers it must see) of every link of the graph."""
        rec = 1 if "recorder" in self.nodes else 0
        out = []
        for i, c in enumerate(self.controllers):
            out.append((f"large_scale_plant /subsystem_{i + 1}/y", self.plant.pub_y[i], 1 + rec))
            out.append((f"controller_{i + 1} /subsystem_{i + 1}/u", c.pub, 1 + rec))
        if self.plant.pub_clock is not None:
            out.append(("large_scale_plant /clock", self.plant.pub_clock, self.N + rec))
        return out

    def wait_matched(self) -> None:
        """Spin until every publisher sees its subscribers (bounded)."""
        wait_for_links(self.spin_until, self.links(), self.opts.match_timeout_s)
        self.spin_until(lambda: all(s.get_publisher_count() >= 1 for s in self.plant.sub_u),
                        self.opts.match_timeout_s, "every subsystem input publisher")

    def run(self) -> None:
        """Activate the plant, spin until its ``steps + 1`` samples are done."""
        self.wait_matched()
        t0 = time.monotonic()
        self._transition("activate")
        limit = self.opts.wall_timeout_s
        if limit is None:
            limit = 60.0 + self.opts.seconds * (200.0 if self.opts.mode == "lockstep" else 3.0) * max(1, self.N // 2)
        end = time.monotonic() + limit
        while not self.plant.done.done():
            if time.monotonic() > end:
                raise HarnessError(f"the decentralized {self.opts.mode} run did not finish within {limit:.0f} s")
            self.executor.spin_once(timeout_sec=0.05)
        self.wall_s = time.monotonic() - t0
        if "recorder" in self.nodes:
            want = self.published_counts()
            rec = self.nodes["recorder"]
            self.spin_until(lambda: all(rec.counts.get(t, 0) >= c for t, c in want.items()), 30.0,
                            "the recorder to receive every message")

    def published_counts(self) -> dict[str, int]:
        """Messages per topic the run published (what its bag must hold; /diagnostics excluded)."""
        p = self.plant
        out = {f"/subsystem_{i + 1}/y": p.loop.ticks for i in range(self.N)}
        out.update({f"/subsystem_{i + 1}/u": c.published for i, c in enumerate(self.controllers)})
        out["/plant/ground_truth"] = p.loop.ticks
        if p.pub_clock is not None:
            out["/clock"] = p.loop.ticks
        return out

    def trace(self) -> Trace:
        """The run as the offline :class:`Trace`: t_k, x(t_k), x̂(t_k) before the step, u applied over [t_k, t_k+1)."""
        lg = self.plant.loop.log
        t = np.asarray(lg.tick, dtype=float) * self.opts.dt
        x = np.asarray(lg.truth, dtype=float)
        u = np.asarray(lg.commanded, dtype=float)
        k = min(len(t), len(u))
        stamps = lg.stamp.tolist()[:k]
        # x̂ᵢ of the sample each controller answered, matched by stamp (real time: a controller may have
        # missed a sample — NaN there); in lockstep every controller answers every sample
        cols = []
        for c in self.controllers:
            by_stamp = dict(zip(c.stamps, c.xhat_log, strict=True))
            nan = np.full(c.local.n, np.nan)
            cols.append(np.array([by_stamp.get(s, nan) for s in stamps]).reshape(k, c.local.n))
        xhat = np.hstack(cols)
        return Trace(t[:k], x[:k], xhat, u[:k], diverged=False)

    def cycles_per_s(self) -> float:
        """Samples per wall second of the run."""
        return self.plant.loop.ticks / self.wall_s if self.wall_s > 0 else 0.0


def _ms(v: float | None) -> float | None:
    return None if v is None else float(v) * 1e3


def run_large_scale(name: str, cfg: Mapping[str, Any], mode: str, seconds: float, *, bag_dir: Path | None,
                    domain_id: int | None, out_dir: Path) -> Any:
    """``lipschitz-ctl run large-scale-are|large-scale-lmi``: the closed loop over N + 1 nodes.

    Metrics: the offline closed-loop keys (:func:`~lipschitz_ctl.scenarios.large_scale.trace_metrics`)
    of the ROS run, ``equals_offline`` (every sample of x, x̂, u identical to the offline sampled
    loop of the same length, lockstep), ``controller_nodes``, ``cycles_per_s``, ``wall_time_s``,
    ``fresh_commands``, ``lockstep_timeouts``, ``bag``.
    """
    from ..config import get
    from ..scenarios.base import ScenarioResult
    from ..scenarios.large_scale import decentralized_gains, simulate_loop, trace_metrics

    route = {"large-scale-are": "are", "large-scale-lmi": "lmi"}[name]
    plant, K, L = decentralized_gains(cfg, route)
    opts = DecentralizedOptions(
        mode=mode, seconds=float(seconds), dt=float(get(cfg, "sim.dt")), x0=float(get(cfg, "plant.x0")),
        xhat0=float(get(cfg, "plant.xhat0")), record=bag_dir is not None,
        bag_dir=Path(bag_dir) if bag_dir is not None else Path("bags"), domain_id=domain_id, scenario=name,
    )
    with DecentralizedLoop(plant, K, L, opts) as loop:
        loop.run()
        tr = loop.trace()
        pol = loop.plant.loop.policy
        metrics: dict[str, Any] = {
            "closed_loop": trace_metrics(tr),
            "controller_nodes": [c.get_name() for c in loop.controllers],
            "subsystems": loop.N,
            "samples": int(loop.plant.loop.ticks),
            "cycles_per_s": loop.cycles_per_s(),
            "wall_time_s": loop.wall_s,
            "fresh_commands": int(pol.fresh),
            "lockstep_timeouts": int(loop.plant.loop.lockstep_timeouts),
            "watchdog_trips": int(pol.trips),
            "missed_ticks": int(np.count_nonzero(~loop.plant.loop.log.fresh)),
            "latency_p50_ms": _ms(loop.plant.loop.latency.percentile(50)),
            "latency_p99_ms": _ms(loop.plant.loop.latency.percentile(99)),
        }
        bag = loop.bag
    off = simulate_loop(plant, K, L, t_final=loop.steps * opts.dt, dt=opts.dt, x0=opts.x0, xhat0=opts.xhat0)
    same = (tr.t.shape == off.t.shape and np.array_equal(tr.x, off.x) and np.array_equal(tr.xhat, off.xhat)
            and np.array_equal(tr.u, off.u))
    metrics["equals_offline"] = bool(same)
    metrics["max_abs_diff_x_vs_offline"] = (float(np.max(np.abs(tr.x - off.x))) if tr.x.shape == off.x.shape
                                           else None)
    result = ScenarioResult(metrics=metrics)
    if bag is not None:
        result.artifacts["bag"] = bag
    out_dir.mkdir(parents=True, exist_ok=True)
    return result
