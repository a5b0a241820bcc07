"""Benchmark: the decentralized controller over ROS, one controller node per subsystem, N = 2 vs N = 10.

    .venv/bin/python benchmarks/decentralized_nodes.py [--seconds 1.0] [--repeats 2]

Lockstep cycles per wall second of the in-process graph (the plant node + N ``controller_<i>``
nodes on one EventsExecutor, no recorder) for Example 3.1 (N = 2, ARE gains) and five copies of it
(N = 10), next to the offline sampled loop (``simulate_loop``, same plant, same gains) in the same
process as the baseline. Every ROS run is also checked bit for bit against the offline loop.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv: list[str] | None = None) -> int:
    import numpy as np

    from lipschitz_ctl.config import load_scenario_config
    from lipschitz_ctl.harness.large_scale import DecentralizedLoop, DecentralizedOptions
    from lipschitz_ctl.models.large_scale import replicated
    from lipschitz_ctl.scenarios.large_scale import decentralized_gains, simulate_loop

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="simulated seconds per run (dt = 1 ms)")
    ap.add_argument("--repeats", type=int, default=2, help="runs per N (best reported)")
    args = ap.parse_args(argv)
    cfg = load_scenario_config("large-scale-are")
    plant2, K2, L2 = decentralized_gains(cfg, "are")
    rows = []
    for copies in (1, 5):
        plant = replicated(plant2, copies) if copies > 1 else plant2
        K, L = K2 * copies, L2 * copies
        opts = DecentralizedOptions(seconds=args.seconds, dt=float(cfg["sim"]["dt"]), x0=5.0, xhat0=0.0)
        steps = round(args.seconds / opts.dt)
        t0 = time.perf_counter()
        off = simulate_loop(plant, K, L, t_final=steps * opts.dt, dt=opts.dt, x0=5.0, xhat0=0.0)
        off_rate = (steps + 1) / (time.perf_counter() - t0)
        best = 0.0
        same = True
        timeouts = 0
        for _ in range(args.repeats):
            with DecentralizedLoop(plant, K, L, opts) as loop:
                loop.run()
                best = max(best, loop.cycles_per_s())
                tr = loop.trace()
                timeouts += loop.plant.loop.lockstep_timeouts
                same = same and bool(np.array_equal(tr.x, off.x) and np.array_equal(tr.u, off.u))
        rows.append((len(plant.A), best, off_rate, same, timeouts))
    base = rows[0][1]
    print(f"Decentralized lockstep over ROS, {args.seconds:g} s simulated (dt 1 ms), best of {args.repeats}")
    print(f"{'N':>3} {'nodes':>6} {'ROS cycles/s':>13} {'vs N=2':>7} {'offline cycles/s':>17} {'ROS/offline':>12} "
          f"{'bit for bit':>12} {'timeouts':>9}")
    for n, rate, off_rate, same, timeouts in rows:
        print(f"{n:>3} {n + 1:>6} {rate:>13.0f} {rate / base:>7.2f} {off_rate:>17.0f} {rate / off_rate:>12.4f} "
              f"{same!s:>12} {timeouts:>9}")
    print("(bit for bit: x and u of every sample equal the offline loop's; a lockstep timeout — the watchdog "
          "advancing after 0.5 s of wall time on a starved machine — breaks it by design)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
