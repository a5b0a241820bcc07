"""Per-tick breakdown of the Megatorque ROS loop in one process: µs per node and part.

    .venv/bin/python benchmarks/profile_loop.py [--mode lockstep|realtime] [--seconds 10] [--no-record]
                                                [--cprofile out.prof]

Runs ``harness.Loop`` with timing wrappers (``time.thread_time``, the CPU time of the executor's
thread, around each function below: a shared, loaded machine's preemption does not count;
installed on the classes and node modules before the nodes are built, removed afterwards) and
prints µs per tick for every node:

* **callback** — the node's subscription/timer callbacks, all of them (lockstep: the plant's
  command callback runs the next tick too);
* **conversion** — message ↔ validated arrays (``msg_utils.conversions`` as each node module calls it);
* **publish** — ``rclpy`` ``Publisher.publish`` by topic (CDR serialization + the DDS write);
* **numerics** — the library classes' ``step()``/``compute()`` (plant: the driver's write + read);
* **admission / checks** — ``admit`` (future/age/order bounds), the plant's publisher-count check
  and command policy;
* **other** — the rest of the callback (dispatch, bookkeeping, logs);
* **diagnostics** — the ``/diagnostics`` timers, the start-up handshake timers, the sim-time
  ``/clock`` callbacks of the TimeSource;
* **recorder** — the raw-message callback (receive stamp + MCAP write; ``--recorder dds``), the
  intra-process ``record`` the publishers call (the default; counted in the publishing node's
  callback too) and its flush timer.

``executor`` is the CPU time of the executor's thread no Python callback accounts for: rclpy's C++
EventsExecutor taking and deserializing messages. The DDS threads' CPU (Fast DDS receive and
delivery) is the process CPU minus that thread's; waits (lockstep: the delivery of the next hop)
are the wall time minus the process CPU.
Each wrapper costs ~0.3 µs; ~35 wrapped calls per tick. ``--cprofile`` additionally runs the loop
under cProfile (a second run; cProfile inflates small Python calls ~2×: for the hot functions only).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: Which node publishes each topic (the breakdown's rows).
TOPIC_NODE = {"/clock": "plant", "/joint_states": "plant", "/plant/ground_truth": "plant", "/plant/origin": "plant",
              "/observer/state": "observer", "/estimator/estimate": "estimator", "/joint_commands": "controller"}
CLASS_NODE = {"PlantNode": "plant", "ObserverNode": "observer", "EstimatorNode": "estimator",
              "ControllerNode": "controller", "RecorderNode": "recorder"}


class Timers:
    """Accumulated seconds and calls per (node, part)."""

    def __init__(self) -> None:
        self.s: dict[tuple[str, str], float] = defaultdict(float)
        self.n: dict[tuple[str, str], int] = defaultdict(int)

    def wrap(self, fn: Callable[..., Any], key: Callable[[tuple[Any, ...]], tuple[str, str]]) -> Callable[..., Any]:
        s, n, clock = self.s, self.n, time.thread_time

        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                k = key(args)
                s[k] += clock() - t0
                n[k] += 1

        return timed


@contextmanager
def instrumented(timers: Timers) -> Iterator[None]:
    """Install the timing wrappers (see the module docstring); restore the originals on exit."""
    from rclpy.publisher import Publisher
    from rclpy.time_source import TimeSource

    from lipschitz_ctl.drivers.base import LifecycleDriver
    from lipschitz_ctl.nodes import (
        common,
        controller,
        estimator,
        observer,
        plant,
        readiness,
        recorder,
        sample_consumer,
        suite_node,
    )
    from lipschitz_ctl.pipelines import megatorque as arm

    saved: list[tuple[Any, str, Any]] = []

    def patch(owner: Any, name: str, key: Callable[[tuple[Any, ...]], tuple[str, str]]) -> None:
        orig = owner.__dict__[name] if isinstance(owner, type) else getattr(owner, name)
        saved.append((owner, name, orig))
        setattr(owner, name, timers.wrap(orig, key))

    def by_self(part: str) -> Callable[[tuple[Any, ...]], tuple[str, str]]:
        return lambda a: (CLASS_NODE.get(type(a[0]).__name__, type(a[0]).__name__), part)

    def fixed(node: str, part: str) -> Callable[[tuple[Any, ...]], tuple[str, str]]:
        return lambda a: (node, part)

    patch(plant.PlantNode, "on_command", fixed("plant", "callback"))
    patch(plant.PlantNode, "_realtime_tick", fixed("plant", "callback"))
    patch(plant.PlantNode, "_lockstep_check", fixed("plant", "callback"))
    patch(plant.PlantNode, "_check_publishers", fixed("plant", "admission / checks"))
    patch(sample_consumer.SampleConsumer, "_on_state", by_self("callback"))
    patch(sample_consumer.SampleConsumer, "_on_origin", by_self("callback"))
    patch(controller.ControllerNode, "_on_array", fixed("controller", "callback"))
    patch(suite_node.SuiteNode, "admit", by_self("admission / checks"))
    # the conversion functions each node module imported (message objects before issue 13, CDR after)
    conv = ("make_joint_state", "make_array", "read_array", "read_joint_state", "joint_state_cdr", "array_cdr",
            "read_array_cdr", "read_joint_state_cdr", "stamp_cdr")
    for module, node in ((plant, "plant"), (controller, "controller"), (estimator, "estimator"),
                         (observer, "observer"), (sample_consumer, "consumers (3)")):
        for name in conv:
            if hasattr(module, name):
                patch(module, name, fixed(node, "conversion"))
    patch(Publisher, "publish", lambda a: (TOPIC_NODE.get(a[0].topic_name, "diagnostics"), "publish"))
    patch(LifecycleDriver, "write", fixed("plant", "numerics"))
    patch(LifecycleDriver, "read", fixed("plant", "numerics"))
    patch(arm.ArmVelocityObserver, "update", fixed("observer", "numerics"))
    patch(arm.ArmEstimator, "update", fixed("estimator", "numerics"))
    patch(arm.ArmAdaptiveLaw, "update", fixed("controller", "numerics"))
    patch(arm.ArmIdealLaw, "update", fixed("controller", "numerics"))
    patch(common.Health, "publish", fixed("diagnostics", "/diagnostics timers"))
    patch(readiness.MatchReporter, "check", fixed("diagnostics", "start-up handshake timers"))
    patch(TimeSource, "clock_callback", fixed("diagnostics", "sim-time /clock callbacks (TimeSource)"))
    patch(recorder.RecorderNode, "_flush_due", fixed("recorder", "flush timer"))
    patch(recorder.RecorderNode, "record", fixed("recorder", "intra-process record (in the publishers)"))
    patch(recorder.RecorderNode, "flush_pending", fixed("recorder", "intra-process writes (plant idle hook, timer)"))
    orig_writer_for = recorder.RecorderNode.__dict__["_writer_for"]
    saved.append((recorder.RecorderNode, "_writer_for", orig_writer_for))

    def writer_for(self: Any, topic: str) -> Any:
        return timers.wrap(orig_writer_for(self, topic), fixed("recorder", "callback"))

    recorder.RecorderNode._writer_for = writer_for  # type: ignore[method-assign]
    try:
        yield
    finally:
        for owner, name, orig in reversed(saved):
            setattr(owner, name, orig)


NODES = ("plant", "observer", "estimator", "controller")
PARTS = ("conversion", "publish", "numerics", "admission / checks")


def table(t: Timers, ticks: int, wall_s: float, thread_s: float, cpu_s: float) -> list[list[Any]]:
    """Rows ``[node, part, µs per tick, calls per tick]``."""
    us = 1e6 / ticks
    s = dict(t.s)
    # read_joint_state runs in each of the three consumers: split evenly (same code, same message)
    conv3 = s.pop(("consumers (3)", "conversion"), 0.0) / 3.0
    for node in ("observer", "estimator", "controller"):
        s[(node, "conversion")] = s.get((node, "conversion"), 0.0) + conv3
    rows: list[list[Any]] = []
    accounted = 0.0
    for node in NODES:
        cb = s.get((node, "callback"), 0.0)
        accounted += cb
        rows.append([node, "callback (all)", cb * us, t.n.get((node, "callback"), 0) / ticks])
        inside = 0.0
        for part in PARTS:
            v = s.get((node, part), 0.0)
            inside += v
            rows.append([node, f"  {part}", v * us, t.n.get((node, part), 0) / ticks])
        rows.append([node, "  other", (cb - inside) * us, None])
    for (node, part), v in sorted(s.items()):
        if node in ("diagnostics", "recorder"):
            if not part.startswith("intra-process"):  # runs inside the publishers' callbacks: counted there
                accounted += v
            rows.append([node, part, v * us, t.n.get((node, part), 0) / ticks])
    rows.append(["executor", "executor-thread CPU not in a Python callback", (thread_s - accounted) * us, None])
    rows.append(["DDS threads", "process CPU minus the executor thread's", (cpu_s - thread_s) * us, None])
    rows.append(["total", "process CPU per tick", cpu_s * us, None])
    rows.append(["total", "wall time per tick", wall_s * us, None])
    return rows


def run_loop(mode: str, seconds: float, record: bool, tmp: Path) -> tuple[int, float, float, float]:
    """Ticks, wall time, executor-thread CPU and process CPU [s] of one run."""
    from lipschitz_ctl.config import load_scenario_config
    from lipschitz_ctl.harness import Loop, LoopOptions

    cfg = load_scenario_config("megatorque")
    opts = LoopOptions(mode=mode, seconds=seconds, bag_dir=tmp, record=record, bag_name=f"profile-{time.time_ns()}")
    with Loop("megatorque", cfg, opts) as loop:
        loop.wait_matched()
        th0, cpu0 = time.thread_time(), time.process_time()
        loop.run()
        th, cpu = time.thread_time() - th0, time.process_time() - cpu0
        return int(loop.nodes["plant"].ticks), loop.wall_s, th, cpu


#: A profile, not a figure of the summary table: runs only when named (``lipschitz-ctl bench --only profile_loop``).
SLOW = True


def run(quick: bool = False) -> Any:
    """``lipschitz-ctl bench --only profile_loop``: the breakdown of a lockstep and a real-time run."""
    import os

    from lipschitz_ctl.bench import BenchResult

    seconds = 3.0 if quick else 10.0
    rows: list[list[Any]] = []
    notes = []
    with tempfile.TemporaryDirectory() as tmp:
        for mode in ("lockstep", "realtime"):
            timers = Timers()
            with instrumented(timers):
                ticks, wall, th, cpu = run_loop(mode, seconds, True, Path(tmp))
            notes.append(f"{mode}: {ticks} ticks in {wall:.2f} s, process CPU {100 * cpu / wall:.0f} % of a core, "
                         f"load average {os.getloadavg()[0]:.2f}")
            rows += [[mode, node, part, v] for node, part, v, _n in table(timers, ticks, wall, th, cpu)]
    return BenchResult(
        title=f"Per-tick CPU of the Megatorque ROS loop by node and part (recorder on, {seconds:g} s per mode)",
        columns=["mode", "node", "part", "µs per tick (executor-thread CPU)"],
        rows=rows,
        summary={"profile_loop_us_per_tick": rows},
        notes=notes,
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mode", choices=["lockstep", "realtime"], default="lockstep")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--no-record", action="store_true")
    ap.add_argument("--cprofile", type=Path, help="second run under cProfile; write its stats here, print the top 25")
    args = ap.parse_args()
    import os

    timers = Timers()
    with tempfile.TemporaryDirectory() as tmp:
        with instrumented(timers):
            ticks, wall, th, cpu = run_loop(args.mode, args.seconds, not args.no_record, Path(tmp))
        load = os.getloadavg()[0]
        print(f"{args.mode}, recorder {'off' if args.no_record else 'on'}: {ticks} ticks in {wall:.2f} s "
              f"({ticks / wall:.0f} ticks/s with the timers), process CPU {100 * cpu / wall:.0f} % of a core, "
              f"load average {load:.2f}")
        print("| node | part | µs per tick | calls per tick |")
        print("|---|---|---|---|")
        for node, part, v, n in table(timers, ticks, wall, th, cpu):
            print(f"| {node} | {part} | {v:.1f} | {'' if n is None else f'{n:.2f}'} |")
        if args.cprofile:
            import cProfile
            import pstats

            prof = cProfile.Profile()
            prof.enable()
            ticks, wall, _th, _cpu = run_loop(args.mode, args.seconds, not args.no_record, Path(tmp))
            prof.disable()
            prof.dump_stats(str(args.cprofile))
            print(f"cProfile run: {ticks} ticks in {wall:.2f} s")
            pstats.Stats(prof).sort_stats("tottime").print_stats(25)
    return 0


if __name__ == "__main__":
    sys.exit(main())
