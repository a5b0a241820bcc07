"""Launch-free, in-process harness: a scenario's ROS 2 nodes in one process, lockstep or real time.

``run_scenario`` is what ``lipschitz-ctl run <scenario>`` calls (through
``Scenario.run = ros_run(name)``); tests use :class:`Loop` directly.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from .. import progress
from ..scenarios.base import ScenarioResult
from .loop import HarnessError, Loop, LoopOptions
from .results import timing_metrics

__all__ = ["HarnessError", "Loop", "LoopOptions", "RunRecord", "run_once", "run_scenario"]

#: Default run length when ``--seconds`` is not given.
DEFAULT_SECONDS = {"megatorque": 30.0, "flexible-link": 10.0}


@dataclass
class RunRecord:
    """What one in-process run left behind once its nodes were torn down."""

    timing: dict[str, Any]
    data: Any
    bag: Path | None
    law: str


def run_once(name: str, cfg: Mapping[str, Any], opts: LoopOptions, extract: Callable[[Loop], Any]) -> RunRecord:
    """Run scenario ``name``'s loop once; ``extract(loop)`` reads the logs before teardown."""
    with Loop(name, cfg, opts) as loop:
        loop.run()
        bag = loop.bag
        if "recorder" in loop.nodes:
            loop.nodes["recorder"].close()
        data = extract(loop)
        timing = timing_metrics(loop)
        law = loop.law
    return RunRecord(timing=timing, data=data, bag=bag, law=law)


#: Timing keys of the companion (ideal-law) run reported next to the main run's.
_COMPANION_TIMING = ("rate_hz", "missed_ticks", "latency_p50_ms", "latency_p99_ms", "latency_max_ms", "wall_time_s")


def _megatorque(cfg: Mapping[str, Any], opts: LoopOptions, out_dir: Path) -> ScenarioResult:
    """Sec. 5.2.3 over ROS: the adaptive run (recorded) and the ideal run, the offline metrics and figures."""
    from ..nodes.adapters import controller_law
    from ..scenarios.megatorque import experiment_comparison, experiment_figures, experiment_metrics
    from .results import megatorque_metrics, megatorque_trace, observer_velocity_errors

    main = run_once("megatorque", cfg, opts,
                    lambda loop: (megatorque_trace(loop, cfg), observer_velocity_errors(loop),
                                  megatorque_metrics(loop, cfg)))
    progress.update(0.5, "megatorque: ideal-controller run")
    trace, observer, law_metrics = main.data
    if controller_law("megatorque", main.law) != "adaptive":  # a user-chosen single law: its metrics only
        single = ScenarioResult(metrics={**law_metrics, **main.timing})
        if main.bag is not None:
            single.artifacts["bag"] = main.bag
        return single
    overrides = {k: dict(v) for k, v in opts.node_overrides.items()}
    overrides.setdefault("controller", {})["law"] = "ideal"
    companion_opts = replace(opts, record=False, node_overrides=overrides)
    ideal = run_once("megatorque", cfg, companion_opts, lambda loop: megatorque_trace(loop, cfg))
    metrics: dict[str, Any] = experiment_metrics(cfg, trace, ideal.data)
    metrics.update(main.timing)
    metrics["observer"] = observer
    metrics["ideal_run"] = {k: ideal.timing.get(k) for k in _COMPANION_TIMING}
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = experiment_figures(cfg, trace, ideal.data, out_dir)
    result = ScenarioResult(metrics=metrics, comparison=experiment_comparison(cfg, metrics), figures=figures)
    if main.bag is not None:
        result.artifacts["bag"] = main.bag
    return result


def _flexible_link(cfg: Mapping[str, Any], opts: LoopOptions, out_dir: Path) -> ScenarioResult:
    """Example 2.1 over ROS: the output-feedback loop at the nodes' rate (Figures 2.3-2.4 from the run)."""
    from ..scenarios.flexible_link import flexible_link_figures
    from .results import flexible_link_metrics, flexible_link_trajectory

    main = run_once("flexible-link", cfg, opts,
                    lambda loop: (flexible_link_metrics(loop, cfg), flexible_link_trajectory(loop)))
    metrics, traj = main.data
    metrics = {**metrics, **main.timing}
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = flexible_link_figures({"output_feedback": traj}, out_dir)
    result = ScenarioResult(metrics=metrics, figures=figures)
    if main.bag is not None:
        result.artifacts["bag"] = main.bag
    return result


_RUNNERS: dict[str, Callable[[Mapping[str, Any], LoopOptions, Path], ScenarioResult]] = {
    "megatorque": _megatorque,
    "flexible-link": _flexible_link,
}


def run_scenario(
    name: str,
    cfg: Mapping[str, Any],
    out_dir: Path,
    *,
    mode: str = "lockstep",
    seconds: float | None = None,
    bag_dir: Path | None = None,
    domain_id: int | None = None,
    node_overrides: dict[str, dict[str, Any]] | None = None,
    recorder: str = "inprocess",
) -> ScenarioResult:
    """Run scenario ``name``'s nodes in-process for ``seconds`` and return metrics, figures and the bag.

    Metrics: the offline simulation's keys for the same scenario (for the
    megatorque, an adaptive run recorded to the bag plus an ideal-controller
    run, as offline), plus ``rate_hz``, ``tick_interval_p99_ms``,
    ``latency_p50_ms``, ``latency_p99_ms``, ``latency_max_ms``,
    ``missed_ticks`` and ``bag``. ``recorder``: ``inprocess`` (on the loop's executor) or
    ``process`` (the colcon ``recorder`` executable beside it, :attr:`LoopOptions.recorder`).
    """
    if name not in _RUNNERS:
        raise HarnessError(f"scenario {name!r} has no ROS wiring; wired: {sorted(_RUNNERS)}")
    secs = float(seconds) if seconds is not None else DEFAULT_SECONDS[name]
    opts = LoopOptions(
        mode=mode,
        seconds=secs,
        record=bag_dir is not None,
        bag_dir=Path(bag_dir) if bag_dir is not None else Path("bags"),
        domain_id=domain_id,
        node_overrides=dict(node_overrides or {}),
        recorder=recorder,
    )
    result = _RUNNERS[name](cfg, opts, out_dir)
    metrics = result.metrics
    bag = result.artifacts.get("bag")
    metrics["bag"] = str(bag) if bag is not None else None
    result.notes.append(
        f"{mode} run of {secs} s over the ROS 2 nodes; missed ticks {metrics['missed_ticks']}, "
        f"latency p99 {metrics['latency_p99_ms']} ms"
    )
    return result
