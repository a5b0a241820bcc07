"""Real-time soak of the Megatorque loop: five processes and in-process (issue 10).

    .venv/bin/python benchmarks/soak.py [--minutes 30] [--only five|inprocess] [--json]
    lipschitz-ctl bench --only soak            # 30 min each (--quick: 1 min each)

For each mode, over the whole run: achieved tick rate, missed ticks (periods without the
command computed for their sample), watchdog trips, command latency p50/p99/max over every
command that answered a sample (late ones included), saturated commands, RSS of every process
sampled every 10 s and its slope after warm-up (least squares, KB/min; the target is < 50),
CPU % of a core, and bag completeness (messages the recorder wrote / messages published).

* **five processes**: recorder, observer, estimator, controller and plant as their colcon
  executables (``lipschitz_ctl.harness.processes``) with ``config/ros.yaml`` +
  ``config/megatorque_nodes.yaml``; the numbers come from the plant's /diagnostics, RSS and CPU
  from ``/proc/<pid>``; SIGINT at the end (exit statuses reported).
* **in-process**: ``harness.Loop`` (the four nodes + recorder on one EventsExecutor), logs bounded
  to the last 10 s.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: Not part of a plain ``lipschitz-ctl bench`` (an hour): run it with ``--only soak``.
SLOW = True
PAGE_KB = os.sysconf("SC_PAGE_SIZE") / 1024
CLK_TCK = os.sysconf("SC_CLK_TCK")


def rss_kb(pid: int | str = "self") -> float:
    with open(f"/proc/{pid}/statm") as f:
        return int(f.read().split()[1]) * PAGE_KB


def cpu_s(pid: int | str = "self") -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def slope_kb_per_min(samples: list[tuple[float, float]], warmup_s: float) -> float | None:
    """Least-squares slope of RSS [KB] over time [min] after ``warmup_s``."""
    pts = [(t, r) for t, r in samples if t >= warmup_s]
    if len(pts) < 3:
        return None
    t = np.array([p[0] for p in pts]) / 60.0
    r = np.array([p[1] for p in pts])
    return float(np.polyfit(t, r, 1)[0])


class Sampler(threading.Thread):
    """RSS of some pids every ``period_s`` (a daemon thread; /proc reads only)."""

    def __init__(self, pids: dict[str, int | str], period_s: float = 10.0) -> None:
        super().__init__(daemon=True)
        self.pids = pids
        self.period_s = period_s
        self.samples: dict[str, list[tuple[float, float]]] = {n: [] for n in pids}
        self.t0 = time.monotonic()
        self._halt = threading.Event()

    def run(self) -> None:
        while not self._halt.is_set():
            t = time.monotonic() - self.t0
            for name, pid in self.pids.items():
                try:
                    self.samples[name].append((t, rss_kb(pid)))
                except OSError:
                    pass
            self._halt.wait(self.period_s)

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5)


def bag_completeness(bag: Path, published: dict[str, int]) -> dict[str, Any]:
    from msg_utils import bags

    rec = bags.read_raw(bag, recover=True)
    counts = bags.topic_counts(rec.messages)
    ratio = {t: counts.get(t, 0) / n for t, n in published.items() if n}
    return {"complete_file": rec.complete, "recorded": counts, "worst_topic_ratio": min(ratio.values(), default=None)}


def diag_values(diags: list[tuple[float, Any]], node: str) -> dict[str, str]:
    for _, arr in reversed(diags):
        for st in arr.status:
            if st.name == f"lipschitz_ctl: {node}":
                return {kv.key: kv.value for kv in st.values}
    return {}


def five_processes(minutes: float, workdir: Path) -> dict[str, Any]:
    from lipschitz_ctl.harness.processes import Graph, domain_lease

    seconds = minutes * 60.0
    with domain_lease() as did, Graph(workdir, did, mode="realtime") as g:
        probe = g.probe()
        diags = probe.subscribe("/diagnostics")
        procs = {"recorder": g.start("recorder", bag_dir=str(workdir), bag_name="soak")}
        procs |= {n: g.start(n) for n in ("observer", "estimator", "controller")}
        procs["plant"] = g.start("plant", duration_s=seconds,
                                 start_nodes=["observer", "estimator", "controller", "recorder"])
        probe.spin_until(lambda: float(diag_values(diags, "plant").get("ticks", 0)) > 0, 120, "the plant running")
        cpu0 = {n: cpu_s(p.pid) for n, p in procs.items()}
        sampler = Sampler({n: p.pid for n, p in procs.items()})
        sampler.start()
        t0 = time.monotonic()
        probe.spin_until(lambda: float(diag_values(diags, "plant").get("run_time_s", 0)) >= seconds - 0.01,
                         seconds * 3 + 120, "the end of the run")
        probe.spin_for(2.5)  # the last diagnostics of every node
        wall = time.monotonic() - t0
        cpu = {n: 100.0 * (cpu_s(p.pid) - cpu0[n]) / wall for n, p in procs.items()}
        sampler.stop()
        plant = diag_values(diags, "plant")
        for p in procs.values():
            p.send(signal.SIGINT)
        rcs = {n: p.wait(30) for n, p in procs.items()}
    ticks = int(plant["ticks"])
    published = {"/joint_states": ticks, "/plant/ground_truth": ticks}
    out = _common(plant, ticks, seconds)
    out.update(
        mode="five processes", wall_s=wall,
        cpu_percent={n: round(c, 1) for n, c in cpu.items()}, cpu_percent_total=sum(cpu.values()),
        rss_slope_kb_per_min={n: slope_kb_per_min(s, min(120.0, seconds / 5)) for n, s in sampler.samples.items()},
        rss_mb_final={n: s[-1][1] / 1024 for n, s in sampler.samples.items() if s},
        rss_kb_series={n: [(round(t), round(r)) for t, r in s] for n, s in sampler.samples.items()},
        exit_codes=rcs, bag=bag_completeness(workdir / "soak", published),
    )
    return out


def _common(plant: dict[str, str], ticks: int, seconds: float) -> dict[str, Any]:
    fresh = int(plant["fresh_commands"])
    return {
        "seconds": seconds,
        "ticks": ticks,
        "rate_hz": ticks / seconds,
        "missed_ticks": ticks - fresh,
        "late_commands": int(plant["late_commands"]),
        "watchdog_trips": int(plant["watchdog_trips"]),
        "held_periods": int(plant["held_periods"]),
        "saturated_commands": int(plant["saturated_commands"]),
        "latency_p99_ms": float(plant["latency_p99_ms"]),
        "latency_max_ms": float(plant["latency_max_ms"]),
        "overruns": int(plant["overruns"]),
        "skipped_periods": int(plant["skipped_periods"]),
    }


def in_process(minutes: float, workdir: Path) -> dict[str, Any]:
    from lipschitz_ctl.config import load_scenario_config
    from lipschitz_ctl.harness import Loop, LoopOptions
    from lipschitz_ctl.harness.results import timing_metrics

    seconds = minutes * 60.0
    cfg = load_scenario_config("megatorque")
    opts = LoopOptions(mode="realtime", seconds=seconds, bag_dir=workdir, bag_name="soak-inprocess",
                       log_window_s=10.0, wall_timeout_s=seconds * 3 + 120)
    sampler = Sampler({"harness": "self"})
    with Loop("megatorque", cfg, opts) as loop:
        c0 = resource.getrusage(resource.RUSAGE_SELF)
        sampler.start()
        loop.run()
        sampler.stop()
        c1 = resource.getrusage(resource.RUSAGE_SELF)
        m = timing_metrics(loop)
        plant = {k: str(v) for k, v in loop.nodes["plant"].health_values().items()}
        published = loop.published_counts()
        bag = loop.bag
    cpu = (c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime) / loop.wall_s * 100.0
    out = _common(plant, int(m["ticks"]), seconds)
    out.update(
        mode="in-process", wall_s=loop.wall_s, cpu_percent_total=cpu, latency_p50_ms=m["latency_p50_ms"],
        rss_slope_kb_per_min={"harness": slope_kb_per_min(sampler.samples["harness"], min(120.0, seconds / 5))},
        rss_mb_final={"harness": sampler.samples["harness"][-1][1] / 1024},
        rss_kb_series={"harness": [(round(t), round(r)) for t, r in sampler.samples["harness"]]},
        bag=bag_completeness(bag, published) if bag is not None else None,
    )
    return out


def run(quick: bool = False, minutes: float | None = None, only: str | None = None) -> Any:
    from lipschitz_ctl.bench import BenchResult

    mins = minutes if minutes is not None else (1.0 if quick else 30.0)
    results = []
    with tempfile.TemporaryDirectory(prefix="soak-") as tmp:
        if only in (None, "five"):
            (Path(tmp) / "five").mkdir()
            results.append(five_processes(mins, Path(tmp) / "five"))
        if only in (None, "inprocess"):
            (Path(tmp) / "in").mkdir()
            results.append(in_process(mins, Path(tmp) / "in"))
    rows = []
    for r in results:
        slopes = [v for v in r["rss_slope_kb_per_min"].values() if v is not None]
        rows.append([
            r["mode"], f"{mins:g}", r["rate_hz"], r["missed_ticks"], r["late_commands"], r["watchdog_trips"],
            r["latency_p99_ms"], r["latency_max_ms"], r["saturated_commands"], r["cpu_percent_total"],
            max(slopes) if slopes else None, max(r["rss_mb_final"].values()),
            r["bag"]["worst_topic_ratio"] if r["bag"] else None,
        ])
    return BenchResult(
        title="Real-time soak (Megatorque, 500 Hz, recorder on)",
        columns=["mode", "minutes", "rate [Hz]", "missed ticks", "late cmds", "watchdog trips",
                 "latency p99 [ms]", "latency max [ms]", "saturated cmds", "CPU % (all)",
                 "RSS slope max [KB/min]", "RSS max [MB]", "bag: worst topic recorded/published"],
        rows=rows,
        summary={"soak": results},
        notes=["missed ticks: periods whose command was not there when the period ended (late ones "
               "applied a period later count as missed); RSS slope after warm-up (min(2 min, run/5)); "
               "target < 50 KB/min"],
    )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--only", choices=["five", "inprocess"])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    res = run(minutes=args.minutes, only=args.only)
    if args.json:
        from lipschitz_ctl.scenarios.base import dumps

        print(dumps(res.summary))
    else:
        from lipschitz_ctl.bench import print_result

        print_result(res)
        print(json.dumps(res.summary, indent=1, default=str)[:4000])
