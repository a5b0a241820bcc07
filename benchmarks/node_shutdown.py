"""Exit status of every node executable on SIGINT / SIGTERM, many times, at different moments.

    .venv/bin/python benchmarks/node_shutdown.py [--runs 20] [--install PATH]

Five real node processes (colcon install, isolated domain) per run; all five get the signal at
once, ``runs`` times for each signal and moment:

* ``any moment``: 0-3 s after the processes were started, uniformly at random (imports,
  parameter loading, discovery, start-up wait or the first ticks);
* ``start-up wait``: the plant waits for subscribers that never come;
* ``real time`` / ``lockstep``: the 500 Hz loop runs (signal 0-0.5 s after it was seen running);
* ``after the run``: the plant finished its 0.2 s run and idles.

A run is *clean* when the exit status is 0 and the output holds no ``Traceback``. ``--install``
points at another colcon install (e.g. of main, for a before/after comparison).
"""

from __future__ import annotations

import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from _processes import bench_main, launcher  # noqa: E402

MOMENTS = ("any moment", "start-up wait", "real time", "lockstep", "after the run")
SIGNALS = {"SIGINT": signal.SIGINT, "SIGTERM": signal.SIGTERM}



def one_run(L: Any, moment: str, sig: int, workdir: Path, rng: np.random.Generator) -> dict[str, tuple[int, bool]]:
    """Exit status and 'traceback printed' of each node for one run."""
    mode = "lockstep" if moment in ("lockstep", "after the run") else "realtime"
    plant: dict[str, Any] = {"start_subscribers": 5, "start_delay_s": 0.3}  # 4 nodes + the probe
    if moment == "start-up wait":
        plant = {"start_subscribers": 99, "startup_timeout_s": 600.0}
    elif moment == "after the run":
        plant["duration_s"] = 0.2
    with L.domain_lease() as did, L.Graph(workdir, did, mode=mode) as g:
        probe = g.probe()
        states = probe.subscribe("/joint_states", mode=mode)
        procs = [g.start(n) for n in ("observer", "estimator", "controller")]
        procs.append(g.start("recorder", bag_dir=str(workdir), bag_name="bag"))
        procs.append(g.start("plant", **plant))
        if moment == "any moment":
            probe.spin_for(float(rng.uniform(0.0, 3.0)))
        elif moment == "start-up wait":
            probe.wait_for_nodes([p.name for p in procs], 60)
            probe.spin_for(float(rng.uniform(0.0, 0.5)))
        elif moment == "after the run":
            probe.spin_until(lambda: len(states) >= 100, 60, "the 0.2 s run")
            probe.spin_for(0.3)
        else:
            probe.spin_until(lambda: len(states) >= 100, 60, "the loop running")
            probe.spin_for(float(rng.uniform(0.0, 0.5)))
        for p in procs:
            p.send(sig)
        out = {}
        for p in procs:
            try:
                rc = p.wait(30)
            except AssertionError:  # still running: a hang counts as unclean
                rc = 999
            out[p.name] = (rc, "Traceback" in p.output())
        return out


def run(quick: bool = False, *, runs: int | None = None, install: Path | None = None) -> Any:
    """``lipschitz-ctl bench`` entry: clean exits per node, signal and moment."""
    from lipschitz_ctl.bench import BenchResult

    L = launcher(install)
    runs = runs if runs is not None else (1 if quick else 10)
    rng = np.random.default_rng(20261214)
    tally: dict[tuple[str, str, str], list[tuple[int, bool]]] = {}
    t0 = time.monotonic()
    setup_failures: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        k = 0
        for _ in range(runs):
            for moment in MOMENTS:
                for sname, sig in SIGNALS.items():
                    k += 1
                    wd = Path(tmp) / f"r{k}"
                    wd.mkdir()
                    try:
                        result = one_run(L, moment, sig, wd, rng)
                    except L.LaunchTimeout as exc:  # the graph never got to the moment: not a shutdown result
                        setup_failures.append(f"{moment}/{sname}: {str(exc).splitlines()[0]}")
                        continue
                    for node, res in result.items():
                        tally.setdefault((node, sname, moment), []).append(res)
    rows = []
    for moment in MOMENTS:
        for sname in SIGNALS:
            row: list[Any] = [moment, sname]
            for node in ("plant", "observer", "estimator", "controller", "recorder"):
                res = tally.get((node, sname, moment), [])
                clean = sum(rc == 0 and not tb for rc, tb in res)
                bad = sorted({rc for rc, tb in res if rc != 0 or tb})
                row.append(f"{clean}/{len(res)}" + (f" (rc {bad})" if bad else ""))
            rows.append(row)
    total = sum(len(v) for v in tally.values())
    clean_total = sum(rc == 0 and not tb for v in tally.values() for rc, tb in v)
    notes = [f"{clean_total}/{total} clean exits (status 0, no traceback) in {time.monotonic() - t0:.0f} s"
             + (f"; install {install}" if install else "")]
    if setup_failures:
        notes.append(f"{len(setup_failures)} runs never reached their moment (not counted): {setup_failures}")
    return BenchResult("Node executables: clean exits on SIGINT / SIGTERM (clean / runs)",
                       ["moment", "signal", "plant", "observer", "estimator", "controller", "recorder"], rows,
                       summary={"node_shutdown": {"clean": clean_total, "runs": total}}, notes=notes)


def main() -> int:
    return bench_main(__doc__, run, {"runs": (int, None, "runs per signal and moment"),
                                     "install": (Path, None, "another colcon install base (its install/)")})


if __name__ == "__main__":
    raise SystemExit(main())
