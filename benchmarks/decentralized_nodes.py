"""Benchmark: the decentralized controller over ROS, one controller node per subsystem, N = 2 vs N = 10.

    .venv/bin/python benchmarks/decentralized_nodes.py [--seconds 1.0] [--repeats 3]

Lockstep cycles per wall second of the in-process graph (the plant node + N ``controller_<i>``
nodes on one EventsExecutor, no recorder) for Example 3.1 (N = 2, ARE gains) and five copies of it
(N = 10), next to the offline sampled loop (``simulate_loop``, same plant, same gains) in the same
process as the baseline. Every ROS run is also checked bit for bit against the offline loop.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from lipschitz_ctl.bench import BenchResult, print_result


def measure(seconds: float, repeats: int) -> list[tuple[int, float, float, bool, int]]:
    """(N, best ROS cycles/s, offline cycles/s, bit for bit, lockstep timeouts) for N = 2 and N = 10."""
    from lipschitz_ctl.config import load_scenario_config
    from lipschitz_ctl.harness.large_scale import DecentralizedLoop, DecentralizedOptions
    from lipschitz_ctl.models.large_scale import replicated
    from lipschitz_ctl.scenarios.large_scale import decentralized_gains, simulate_loop

    cfg = load_scenario_config("large-scale-are")
    plant2, K2, L2 = decentralized_gains(cfg, "are")
    rows = []
    for copies in (1, 5):
        plant = replicated(plant2, copies) if copies > 1 else plant2
        K, L = K2 * copies, L2 * copies
        opts = DecentralizedOptions(seconds=seconds, dt=float(cfg["sim"]["dt"]), x0=5.0, xhat0=0.0)
        steps = round(seconds / opts.dt)
        t0 = time.perf_counter()
        off = simulate_loop(plant, K, L, t_final=steps * opts.dt, dt=opts.dt, x0=5.0, xhat0=0.0)
        off_rate = (steps + 1) / (time.perf_counter() - t0)
        best = 0.0
        same = True
        timeouts = 0
        for _ in range(repeats):
            with DecentralizedLoop(plant, K, L, opts) as loop:
                loop.run()
                best = max(best, loop.cycles_per_s())
                tr = loop.trace()
                timeouts += loop.plant.loop.lockstep_timeouts
                same = same and bool(np.array_equal(tr.x, off.x) and np.array_equal(tr.u, off.u))
        rows.append((len(plant.A), best, off_rate, same, timeouts))
    return rows


def run(quick: bool = False, *, seconds: float | None = None, repeats: int | None = None) -> BenchResult:
    secs = seconds if seconds is not None else (0.2 if quick else 1.0)
    reps = repeats if repeats is not None else (1 if quick else 3)
    rows = measure(secs, reps)
    base = rows[0][1]
    table: list[list[Any]] = [[n, n + 1, rate, rate / base, off_rate, rate / off_rate, same, timeouts]
                              for n, rate, off_rate, same, timeouts in rows]
    return BenchResult(
        title=f"Decentralized lockstep over ROS: one controller node per subsystem ({secs:g} s, dt 1 ms, "
              f"best of {reps})",
        columns=["N", "nodes", "ROS cycles/s", "vs N = 2", "offline cycles/s", "ROS / offline", "bit for bit",
                 "lockstep timeouts"],
        rows=table,
        summary={"decentralized_nodes": {f"cycles_per_s_N{n}": rate for n, rate, *_ in rows}},
        notes=["bit for bit: x and u of every sample equal the offline loop's; a lockstep timeout (the "
               "watchdog advancing after 0.5 s of wall time on a starved machine) breaks it by design"],
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="simulated seconds per run (dt = 1 ms)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per N (best reported)")
    args = ap.parse_args(argv)
    print_result(run(seconds=args.seconds, repeats=args.repeats))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
