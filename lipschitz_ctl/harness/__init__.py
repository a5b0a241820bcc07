"""Launch-free, in-process harness: a scenario's ROS 2 nodes in one process, lockstep or real time.

``run_scenario`` is what ``lipschitz-ctl run <scenario>`` calls (for every scenario with a
runtime, :mod:`lipschitz_ctl.runtime.registry`); tests use :class:`Loop` directly.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..runtime.registry import DECENTRALIZED_RUNS, get_runtime
from ..runtime.spec import RunRecord
from ..scenarios.base import ScenarioResult
from .loop import HarnessError, Loop, LoopOptions
from .results import run_logs, timing_metrics

__all__ = ["HarnessError", "Loop", "LoopOptions", "RunRecord", "run_once", "run_scenario"]

#: Default run length of the decentralized runs (:data:`~lipschitz_ctl.runtime.registry.DECENTRALIZED_RUNS`).
DECENTRALIZED_SECONDS = 1.0


def run_once(name: str, cfg: Mapping[str, Any], opts: LoopOptions) -> RunRecord:
    """Run scenario ``name``'s loop once; the logs are read before teardown."""
    with Loop(name, cfg, opts) as loop:
        loop.run()
        bag = loop.bag
        if "recorder" in loop.nodes:
            loop.nodes["recorder"].close()
        logs = run_logs(loop)
        timing = timing_metrics(loop)
        law = loop.law
    return RunRecord(timing=timing, logs=logs, bag=bag, law=law, setup=loop.setup)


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
    intra_process: bool = True,
) -> ScenarioResult:
    """Run scenario ``name``'s nodes in-process for ``seconds`` and return metrics, figures and the bag.

    What runs and what is measured is the scenario runtime's ``ros_result`` (looked up by
    name): the offline simulation's keys for the same scenario (for the megatorque, an
    adaptive run recorded to the bag plus an ideal-controller run, as offline), plus
    ``rate_hz``, ``tick_interval_p99_ms``, ``latency_p50_ms``, ``latency_p99_ms``,
    ``latency_max_ms``, ``missed_ticks`` and ``bag``. Without ``seconds``: the runtime's
    ``default_seconds``. ``recorder``:
    ``inprocess`` (on the loop's executor, intra-process), ``dds`` (on the loop's executor, subscribing
    over DDS) or ``process`` (the colcon ``recorder`` executable beside it, :attr:`LoopOptions.recorder`).
    ``intra_process``: :attr:`LoopOptions.intra_process` (False: every message between the nodes over DDS;
    the decentralized runs always use DDS).
    """
    if name in DECENTRALIZED_RUNS:  # one controller node per subsystem: its own loop (harness/large_scale.py)
        if recorder not in ("inprocess", "dds") and bag_dir is not None:
            raise HarnessError(f"scenario {name!r}: recorder {recorder!r} is not wired for the decentralized "
                               "runs (their own loop records in-process); use recorder 'inprocess'")
        from .large_scale import run_large_scale

        result: ScenarioResult = run_large_scale(
            name, cfg, mode, float(seconds) if seconds is not None else DECENTRALIZED_SECONDS,
            bag_dir=bag_dir, domain_id=domain_id, out_dir=out_dir,
        )
        bag = result.artifacts.get("bag")
        result.metrics["bag"] = str(bag) if bag is not None else None
        return result
    runtime = get_runtime(name)
    secs = float(seconds) if seconds is not None else runtime.default_seconds
    opts = LoopOptions(
        mode=mode,
        seconds=secs,
        record=bag_dir is not None,
        bag_dir=Path(bag_dir) if bag_dir is not None else Path("bags"),
        domain_id=domain_id,
        node_overrides=dict(node_overrides or {}),
        recorder=recorder,
        intra_process=intra_process,
    )

    def run(*, overrides: Mapping[str, Mapping[str, Any]] | None = None, record: bool | None = None) -> RunRecord:
        merged = {k: dict(v) for k, v in opts.node_overrides.items()}
        for node, params in (overrides or {}).items():
            merged.setdefault(node, {}).update(params)
        run_opts = replace(opts, node_overrides=merged, record=opts.record if record is None else record)
        return run_once(name, cfg, run_opts)

    result = runtime.ros_result(run, cfg, out_dir)
    metrics = result.metrics
    bag = result.artifacts.get("bag")
    metrics["bag"] = str(bag) if bag is not None else None
    result.notes.append(
        f"{mode} run of {secs} s over the ROS 2 nodes; missed ticks {metrics['missed_ticks']}, "
        f"latency p99 {metrics['latency_p99_ms']} ms"
    )
    return result
