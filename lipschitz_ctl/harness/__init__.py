"""Launch-free, in-process harness: a scenario's ROS 2 nodes in one process, lockstep or real time.

``run_scenario`` is what ``lipschitz-ctl run <scenario>`` calls (through
``Scenario.run = ros_run(name)``); tests use :class:`Loop` directly.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..scenarios.base import ScenarioResult
from .loop import HarnessError, Loop, LoopOptions
from .results import SCENARIO_METRICS, timing_metrics

__all__ = ["HarnessError", "Loop", "LoopOptions", "run_scenario"]

#: Default run length when ``--seconds`` is not given.
DEFAULT_SECONDS = {"megatorque": 30.0, "flexible-link": 10.0}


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
) -> ScenarioResult:
    """Run scenario ``name``'s nodes in-process for ``seconds`` and return metrics + the bag.

    Metrics: the offline simulation's keys for the same scenario, plus
    ``rate_hz``, ``tick_interval_p99_ms``, ``latency_p50_ms``,
    ``latency_p99_ms``, ``latency_max_ms``, ``missed_ticks`` and ``bag``.
    """
    if name not in SCENARIO_METRICS:
        raise HarnessError(f"scenario {name!r} has no ROS wiring; wired: {sorted(SCENARIO_METRICS)}")
    secs = float(seconds) if seconds is not None else DEFAULT_SECONDS[name]
    opts = LoopOptions(
        mode=mode,
        seconds=secs,
        record=bag_dir is not None,
        bag_dir=Path(bag_dir) if bag_dir is not None else Path("bags"),
        domain_id=domain_id,
        node_overrides=dict(node_overrides or {}),
    )
    with Loop(name, cfg, opts) as loop:
        loop.run()
        bag = loop.bag
        if "recorder" in loop.nodes:
            loop.nodes["recorder"].close()
        metrics: dict[str, Any] = SCENARIO_METRICS[name](loop, cfg)
        metrics.update(timing_metrics(loop))
    metrics["bag"] = str(bag) if bag is not None else None
    result = ScenarioResult(metrics=metrics)
    if bag is not None:
        result.artifacts["bag"] = bag
    result.notes.append(
        f"{mode} run of {secs} s over the ROS 2 nodes; missed ticks {metrics['missed_ticks']}, "
        f"latency p99 {metrics['latency_p99_ms']} ms"
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    return result
