"""Recorder chunk policy: what a SIGKILL loses and what the time-based flush costs.

    .venv/bin/python benchmarks/recorder_flush.py [--kills 6] [--seconds 10] [--main-install PATH]

* **live** — the five node processes in real time; the recorder is SIGKILLed ``kills`` times
  mid-run (restarted each time) and its bag recovered (``recover_raw``): seconds lost (kill
  time minus the last recovered receive time) and messages lost (that time times the
  recorder's own write rate just before: what it had taken but not flushed — messages still
  queued in DDS when a starved recorder lags are not counted); and the recorder's CPU over a
  steady window. Arms alternate: the *size-only* policy (256 KiB chunks,
  no flush of the file object — main's recorder when ``--main-install`` is given, else
  ``chunk_flush_s`` = 60 s) and the *time-based* one (``chunk_flush_s`` = 0.1 s).
* **offline** — the messages of a recorded run written again through :class:`BagWriter` with
  each policy (the clock replays their receive times): µs per message and bag size, next to the
  size-only policy in the same process.
"""

from __future__ import annotations

import signal
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from _processes import bench_main, launcher, proc_cpu_s  # noqa: E402

FLUSH_S = 0.1




def live(L: Any, recorder_params: dict[str, Any], seconds: float, kills: int, workdir: Path) -> dict[str, Any]:
    from msg_utils import bags

    workdir.mkdir(parents=True)
    with L.domain_lease() as did, L.Graph(workdir, did) as g:
        for n in ("observer", "estimator", "controller"):
            g.start(n)
        rec = g.start("recorder", name="rec-steady", bag_dir=str(workdir), bag_name="steady", **recorder_params)
        g.start("plant", start_subscribers=4, start_delay_s=1.0)
        probe = g.probe()
        js = probe.subscribe("/joint_states")
        probe.spin_until(lambda: len(js) > 250, 60, "joint states flowing")
        probe.spin_for(0.5)
        c0, w0 = proc_cpu_s(rec.pid), time.monotonic()
        probe.spin_for(seconds)
        cpu = 100.0 * (proc_cpu_s(rec.pid) - c0) / (time.monotonic() - w0)
        rec.send(signal.SIGINT)
        rec.wait(30)
        loss_s, loss_msgs = [], []
        not_receiving = 0
        seen_gids = {bytes(e.endpoint_gid) for e in probe.node.get_subscriptions_info_by_topic("/joint_states")}
        for i in range(kills):
            r = g.start("recorder", name=f"rec{i}", bag_dir=str(workdir), bag_name=f"k{i}", **recorder_params)

            def new_sub(known: set[bytes] = seen_gids) -> bool:
                return any(e.node_name == "recorder" and bytes(e.endpoint_gid) not in known
                           for e in probe.node.get_subscriptions_info_by_topic("/joint_states"))

            probe.spin_until(new_sub, 60, "the new recorder's subscription in the graph")
            seen_gids |= {bytes(e.endpoint_gid) for e in probe.node.get_subscriptions_info_by_topic("/joint_states")}
            # the probe sees the subscription up to ~2 s before or after the recorder gets its first
            # message; 3 s later it records (~1.5 MB, several 256 KiB chunks) in either policy
            probe.spin_for(3.0 + 0.1 * i)  # kill at different phases of the chunk cycle
            t_kill_wall = time.time()
            r.kill()
            msgs = bags.recover_raw(workdir / f"k{i}").messages
            if not msgs:  # it never got a message: nothing to lose, not a measurement
                not_receiving += 1
                continue
            last = max(m.timestamp_ns for m in msgs) * 1e-9
            loss_s.append(t_kill_wall - last)
            # messages the recorder had taken but not flushed: the unflushed time times its own recent
            # write rate (messages it had not taken yet, still queued in DDS, are not its loss)
            loss_msgs.append((t_kill_wall - last) * sum(1 for m in msgs if m.timestamp_ns * 1e-9 > last - 1.0))
        return {"recorder_cpu_percent": cpu, "loss_s": loss_s, "loss_msgs": loss_msgs, "steady_bag": workdir / "steady",
                "not_receiving": not_receiving}


def offline(bag: Path) -> list[list[Any]]:
    """µs/message and bag size of each policy over the messages of ``bag`` (their receive times as clock)."""
    from msg_utils import bags, qos
    from msg_utils.topics import TOPIC_TYPES

    msgs = bags.read_raw(bag).messages
    spec = {t: (TOPIC_TYPES[t], qos.reliable_profile()) for t in sorted({m.topic for m in msgs})}
    policies = [("size only, 256 KiB (before)", None), (f"+ age {FLUSH_S:g} s (default)", FLUSH_S),
                ("+ age 0.05 s", 0.05), ("+ age 0.02 s", 0.02)]
    rows, base = [], None
    now = [0.0]

    def clock() -> float:
        return now[0]

    with tempfile.TemporaryDirectory() as tmp:
        for k, (name, age) in enumerate(policies):
            best = float("inf")
            for rep in range(3):
                w = bags.BagWriter(Path(tmp) / f"p{k}-{rep}", spec, chunk_age_s=age, clock=clock).open()
                t0 = time.perf_counter()
                for m in msgs:
                    now[0] = m.timestamp_ns * 1e-9
                    w.write(m.topic, m.timestamp_ns, m.data)
                best = min(best, time.perf_counter() - t0)
                w.close()
                size = bags.mcap_file(w.path).stat().st_size
                chunks = w.chunks_closed + 1
            us = 1e6 * best / len(msgs)
            if base is None:
                base = (us, size)
            rows.append([name, len(msgs), chunks, us, us / base[0], size / 1e6, 100.0 * (size / base[1] - 1.0)])
    return rows


def run(quick: bool = False, *, kills: int | None = None, seconds: float | None = None,
        main_install: Path | None = None) -> Any:
    """``lipschitz-ctl bench`` entry: live loss/CPU of both policies, then the offline cost table."""
    from lipschitz_ctl.bench import BenchResult

    kills = kills if kills is not None else (1 if quick else 6)
    seconds = seconds if seconds is not None else (3.0 if quick else 10.0)
    arms = {
        "size only (before)": (launcher(main_install), {} if main_install else {"chunk_flush_s": 60.0}),
        f"time-based, {FLUSH_S:g} s": (launcher(), {"chunk_flush_s": FLUSH_S}),
    }
    res: dict[str, list[dict[str, Any]]] = {a: [] for a in arms}
    rows: list[list[Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for rnd in range(2):  # alternate the arms, kills split over the rounds
            for k, (arm, (L, params)) in enumerate(arms.items()):
                n = kills // 2 + (1 if rnd < kills % 2 else 0)
                res[arm].append(live(L, params, seconds, n, Path(tmp) / f"{rnd}-{k}"))
        for arm, rs in res.items():
            ls = [x for r in rs for x in r["loss_s"]]
            lm = [x for r in rs for x in r["loss_msgs"]]
            rows.append([f"live: {arm}", statistics.median(r["recorder_cpu_percent"] for r in rs), len(ls),
                         statistics.median(ls) if ls else "-", max(ls) if ls else "-",
                         statistics.median(lm) if lm else "-", max(lm) if lm else "-", "-", "-", "-", "-"])
        for r in offline(res[f"time-based, {FLUSH_S:g} s"][0]["steady_bag"]):
            rows.append([f"offline: {r[0]} ({r[1]} msgs, {r[2]} chunks)", "-", "-", "-", "-", "-", "-", *r[3:]])
    cols = ["policy", "recorder CPU %", "kills", "loss median [s]", "loss max [s]", "lost msgs median",
            "lost msgs max", "µs / message", "× size only", "bag [MB]", "size overhead %"]
    notes = ["live loss [s]: kill time minus the receive time of the last recovered message; lost messages: "
             "(that time) × (the recorder's write rate over the last recovered second); each kill 3-3.7 s "
             "after the new recorder's subscription appeared in the graph",
             "offline: the steady run's messages written again through BagWriter with each policy, best of 3, "
             "ratios to the size-only policy in the same process"]
    for arm, rs in res.items():
        skipped = sum(r["not_receiving"] for r in rs)
        notes.append(f"{arm}: loss per kill [s] " + ", ".join(f"{x:.3f}" for r in rs for x in r["loss_s"])
                     + (f" ({skipped} kills of a recorder that had no message yet not counted)" if skipped else ""))
    summary = {"recorder_flush": {"live": {a: {"loss_s": [x for r in rs for x in r["loss_s"]],
                                               "cpu_percent": [r["recorder_cpu_percent"] for r in rs]}
                                           for a, rs in res.items()}}}
    return BenchResult("Recorder SIGKILL: loss and cost of the time-based chunk flush", cols, rows,
                       summary=summary, notes=notes)


def main() -> int:
    return bench_main(__doc__, run, {"kills": (int, None, "recorder SIGKILLs per policy"),
                                     "seconds": (float, None, "steady window for the CPU [s]"),
                                     "main_install": (Path, None, "colcon install base of main (the 'before')")})


if __name__ == "__main__":
    raise SystemExit(main())
