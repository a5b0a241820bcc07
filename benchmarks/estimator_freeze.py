"""Benchmark: what the estimator's adaptation freeze costs per lockstep cycle (freeze on vs off).

    .venv/bin/python benchmarks/estimator_freeze.py [--seconds 6] [--rounds 4]

The in-process Megatorque loop (lockstep, no recorder), run alternately with the estimator's
``freeze_when_open_loop`` off (the baseline) and on (its second subscription, ``/joint_commands``,
judged by :class:`~lipschitz_ctl.runtime.closed_loop.ClosedLoopJudge`), in the same process. CPU
per cycle is the process's CPU time over the run / cycles; the ratio is taken within each round
(the machine's speed moves between minutes) and its median reported.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

from lipschitz_ctl.bench import BenchResult, print_result


def one(freeze: bool, seconds: float) -> tuple[float, float]:
    """(cycles per wall second, CPU µs per cycle) of one lockstep run."""
    from lipschitz_ctl.config import load_scenario_config
    from lipschitz_ctl.harness import Loop, LoopOptions

    cfg = load_scenario_config("megatorque", overrides=[f"sim.t_final={seconds}"])
    opts = LoopOptions(mode="lockstep", seconds=seconds, record=False,
                       node_overrides={"estimator": {"freeze_when_open_loop": freeze}})
    with Loop("megatorque", cfg, opts) as loop:
        if (loop.nodes["estimator"].judge is not None) != freeze:
            raise RuntimeError(f"estimator judge present != freeze_when_open_loop {freeze}")
        wall0, cpu0 = time.perf_counter(), time.process_time()
        loop.run()
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        n = loop.nodes["plant"].ticks
    return n / wall, cpu / n * 1e6


def run(quick: bool = False, *, seconds: float | None = None, rounds: int | None = None) -> BenchResult:
    secs = seconds if seconds is not None else (1.0 if quick else 6.0)
    n_rounds = rounds if rounds is not None else (1 if quick else 4)
    rows: list[list[Any]] = []
    ratios = []
    for r in range(n_rounds):
        off = one(False, secs)
        on = one(True, secs)
        ratios.append(on[1] / off[1])
        rows.append([r, off[0], off[1], on[0], on[1], on[1] / off[1]])
    med = statistics.median(ratios)
    return BenchResult(
        title=f"Estimator adaptation freeze: lockstep cost per cycle ({secs:g} s runs, {n_rounds} rounds)",
        columns=["round", "off cycles/s", "off CPU us/cycle", "on cycles/s", "on CPU us/cycle", "on / off CPU"],
        rows=rows,
        summary={"estimator_freeze": {"cpu_ratio_on_off_median": med, "cpu_ratio_on_off": ratios}},
        notes=["off is the baseline in the same process; on adds the /joint_commands subscription"],
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--seconds", type=float, default=6.0, help="simulated seconds per run")
    ap.add_argument("--rounds", type=int, default=4, help="alternating off/on rounds")
    args = ap.parse_args(argv)
    print_result(run(seconds=args.seconds, rounds=args.rounds))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
