"""DDS transport of the node executables: Fast DDS defaults (shared memory + UDP) vs the shipped UDPv4 profile.

    .venv/bin/python benchmarks/dds_transport.py [--kills 20] [--seconds 20] [--quick]

Both transports in the same run, five real node processes (colcon install) on an isolated domain:

* **lockstep** (plant, observer, estimator, controller): cycles per wall second — every cycle is
  three sequential DDS hops, so this is the transport's latency with the numerics around it.
* **real time** (+ recorder): CPU of the five processes [% of one core], state → command
  latency at the recorder (its receive time of the command for sample k minus that of sample k:
  p50 / p99), commands the plant received too late for their sample, per second.
* **recorder SIGKILL**: the recorder is killed ``kills`` times mid-run (and restarted); a probe
  process measures how long ``/joint_states`` stop arriving after each kill (the stall of the
  surviving graph): median, max, and the number of kills followed by a stall > 0.5 s.
* shared-memory files the node processes have mapped.

Result recorded in docs/decisions.md ("DDS transport of the node executables").
"""

from __future__ import annotations

import signal
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from _processes import bench_main, launcher, proc_cpu_s  # noqa: E402

TRANSPORTS = {
    "Fast DDS default (SHM + UDP)": {"LIPSCHITZ_CTL_DDS_TRANSPORT": "fastdds"},
    "shipped profile (UDPv4 only)": {},
}
STALL_S = 0.5




def shm_maps(pid: int) -> int:
    try:
        return sum(1 for line in Path(f"/proc/{pid}/maps").read_text().splitlines() if "/dev/shm/fast" in line)
    except OSError:
        return -1


def lockstep_rate(L: Any, env: dict[str, str], samples: int, workdir: Path) -> float:
    workdir.mkdir(parents=True)
    with L.domain_lease() as did, L.Graph(workdir, did, mode="lockstep", env=env) as g:
        for n in ("observer", "estimator", "controller"):
            g.start(n)
        plant = g.start("plant", duration_s=samples * 0.002, start_subscribers=3, start_delay_s=1.0,
                        shutdown_when_done=True)
        probe = g.probe()
        clock = probe.subscribe("/clock", mode="lockstep")
        probe.spin_until(lambda: len(clock) > 0, 60, "lockstep start")
        t0 = clock[0][0]
        rc = plant.wait(timeout=samples * 0.05 + 60)
        wall = time.monotonic() - t0
        if rc != 0:
            raise RuntimeError(plant.tail())
        return samples / wall


def realtime(L: Any, env: dict[str, str], seconds: float, kills: int, workdir: Path) -> dict[str, Any]:
    from msg_utils import bags
    from msg_utils.batch_decode import decode_arrays, decode_joint_states

    workdir.mkdir(parents=True)
    out: dict[str, Any] = {}
    with L.domain_lease() as did, L.Graph(workdir, did, env=env) as g:
        for n in ("observer", "estimator", "controller"):
            g.start(n)
        rec = g.start("recorder", name="rec-steady", bag_dir=str(workdir), bag_name="steady")
        plant = g.start("plant", start_subscribers=4, start_delay_s=1.0)
        probe = g.probe()
        js = probe.subscribe("/joint_states")
        diag = probe.subscribe("/diagnostics")
        probe.spin_until(lambda: len(js) > 250, 60, "joint states flowing")
        probe.spin_for(1.0)

        def plant_value(key: str) -> float:
            for _t, m in reversed(diag):
                for st in m.status:
                    if st.hardware_id == "plant":
                        vals = {kv.key: kv.value for kv in st.values}
                        if key in vals:
                            return float(vals[key])
            return float("nan")

        pids = [p.pid for p in g.procs.values()]
        c0, w0, late0 = sum(proc_cpu_s(p) for p in pids), time.monotonic(), plant_value("late_commands")
        probe.spin_for(seconds)
        c1, w1, late1 = sum(proc_cpu_s(p) for p in pids), time.monotonic(), plant_value("late_commands")
        out["cpu_percent"] = 100.0 * (c1 - c0) / (w1 - w0)
        out["late_commands_per_s"] = (late1 - late0) / (w1 - w0)
        out["shm_maps"] = sum(max(shm_maps(p), 0) for p in pids)
        rec.send(signal.SIGINT)
        rec.wait(20)
        msgs = bags.read_raw(workdir / "steady").messages
        st = [m for m in msgs if m.topic == "/joint_states"]
        cm = [m for m in msgs if m.topic == "/joint_commands"]
        t_state = dict(zip(np.round(decode_joint_states([m.data for m in st]).stamp, 6), (m.timestamp_ns for m in st)))
        lat = [1e-6 * (m.timestamp_ns - t_state[s])
               for m, s in zip(cm, np.round(decode_arrays([m.data for m in cm]).stamp, 6)) if s in t_state]
        out["latency_p50_ms"] = float(np.percentile(lat, 50))
        out["latency_p99_ms"] = float(np.percentile(lat, 99))
        stalls: list[float] = []
        skipped: list[float] = []
        for i in range(kills):
            r = g.start("recorder", name=f"rec{i}", bag_dir=str(workdir), bag_name=f"k{i}")
            r.wait_for_output("recording", 30)
            probe.spin_for(1.0)
            skipped0 = plant_value("skipped_periods")
            t_kill = time.monotonic()
            r.kill()
            probe.spin_for(3.0)
            arr = [t for t, _ in js if t >= t_kill - 0.01]
            stalls.append(max(np.diff(arr), default=3.0))
            skipped.append(plant_value("skipped_periods") - skipped0)
        out["stalls"] = stalls
        out["skipped"] = skipped
        out["plant_alive"] = plant.alive
    return out


def run(quick: bool = False, *, kills: int | None = None, seconds: float | None = None, rounds: int = 2) -> Any:
    """``lipschitz-ctl bench`` entry: the table described in the module docstring.

    The transports alternate (A B A B …, ``rounds`` times) so that load from other processes
    on the machine hits both alike; steady-state numbers are medians over the rounds, the kills
    are pooled.
    """
    from lipschitz_ctl.bench import BenchResult

    L = launcher()
    kills = kills if kills is not None else (2 if quick else 20)
    seconds = seconds if seconds is not None else (3.0 if quick else 15.0)
    samples = 500 if quick else 2500
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in TRANSPORTS}
    with tempfile.TemporaryDirectory() as tmp:
        for rnd in range(rounds):
            for k, (name, env) in enumerate(TRANSPORTS.items()):
                share = kills // rounds + (1 if rnd < kills % rounds else 0)
                r = realtime(L, env, seconds, share, Path(tmp) / f"rt{rnd}-{k}")
                r["lockstep_cycles_per_s"] = lockstep_rate(L, env, samples, Path(tmp) / f"ls{rnd}-{k}")
                runs[name].append(r)
    res: dict[str, dict[str, Any]] = {}
    for name, rs in runs.items():
        agg: dict[str, Any] = {key: statistics.median(r[key] for r in rs) for key in (
            "lockstep_cycles_per_s", "cpu_percent", "latency_p50_ms", "latency_p99_ms", "late_commands_per_s")}
        stalls = [s for r in rs for s in r["stalls"]]
        skipped = [s for r in rs for s in r["skipped"]]
        agg.update(plant_skipped_max=max(skipped, default=float("nan")), plant_skipped_total=sum(skipped),
                   kills=len(stalls), stalls_over_limit=sum(s > STALL_S for s in stalls),
                   stall_median_ms=1e3 * statistics.median(stalls) if stalls else float("nan"),
                   stall_max_ms=1e3 * max(stalls) if stalls else float("nan"),
                   shm_maps=max(r["shm_maps"] for r in rs), rounds=len(rs))
        res[name] = agg
    cols = ["transport", "lockstep cycles/s", "CPU % (5 nodes)", "latency p50 [ms]", "latency p99 [ms]",
            "late commands/s", f"kills → stall > {STALL_S} s", "stall median [ms]", "stall max [ms]",
            "plant skipped periods after a kill: max / total", "SHM maps"]
    rows = [[name, r["lockstep_cycles_per_s"], r["cpu_percent"], r["latency_p50_ms"], r["latency_p99_ms"],
             r["late_commands_per_s"], f"{r['stalls_over_limit']} / {r['kills']}", r["stall_median_ms"],
             r["stall_max_ms"], f"{r['plant_skipped_max']:g} / {r['plant_skipped_total']:g}", r["shm_maps"]]
            for name, r in res.items()]
    base, ours = (res[n] for n in TRANSPORTS)
    notes = [
        f"UDP / SHM ratios: lockstep cycles/s {ours['lockstep_cycles_per_s'] / base['lockstep_cycles_per_s']:.3f}, "
        f"CPU {ours['cpu_percent'] / base['cpu_percent']:.3f}, "
        f"latency p50 {ours['latency_p50_ms'] / base['latency_p50_ms']:.3f}, "
        f"p99 {ours['latency_p99_ms'] / base['latency_p99_ms']:.3f}",
        f"medians over {rounds} alternating rounds of {seconds:g} s (real time) and {samples} samples (lockstep)",
        "stall: longest gap between /joint_states arrivals at a probe process in the 3 s after a recorder SIGKILL",
        "plant skipped periods: 2-ms periods the plant's timer fell behind (its own count) in those 3 s",
    ]
    return BenchResult("DDS transport of the node executables: Fast DDS default vs UDPv4 profile", cols, rows,
                       summary={"dds_transport": res}, notes=notes)


def main() -> int:
    return bench_main(__doc__, run, {"kills": (int, None, "recorder SIGKILLs per transport"),
                                     "seconds": (float, None, "steady real-time window [s]"),
                                     "rounds": (int, 2, "alternating rounds")})


if __name__ == "__main__":
    raise SystemExit(main())
