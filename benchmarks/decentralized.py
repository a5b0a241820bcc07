"""Decentralized design (Chapter 3): time and memory versus the number of subsystems N.

Random controllable/observable subsystems of order 2-5 (single input/output,
Hurwitz, spectral abscissa <= -1), one normalised bounding row Hᵢ each and
αᵢ = 0.05/√N (so γ of (3.53) stays 0.05·√2 whatever N is). The ARE route
(§3.3) is per subsystem, so its time must grow linearly in N; the LMI route
(§3.2) solves two SDPs over the whole system. It is run in its default
``formulation="auto"`` (the per-subsystem structured form from 3n + r > 100 on)
up to N = 100, and as the cvxpy formulation (3.40)/(3.41) as written up to the
first N over a minute, each N in a fresh subprocess (``--lmi-one``) so that the
peak RSS printed is that N's own. The subprocesses run with one BLAS thread:
on the shared 2-core machine a two-thread OpenBLAS Cholesky of order 950 took
0.32 s against 0.022 s with one.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np

from lipschitz_ctl.bench import BenchResult, print_result
from lipschitz_ctl.design.decentralized import AreTuning, LargeScaleSystem, LmiOptions, design_are, design_lmi
from lipschitz_ctl.design.decentralized.are_route import design_subsystem_are
from lipschitz_ctl.design.decentralized.system import Subsystem

TUNING = AreTuning(eta=1e-3, eta_tilde=1e-3, eps=1.0)


def random_system(N: int, seed: int, *, check_are: bool) -> LargeScaleSystem:
    """N random subsystems; with ``check_are`` each is re-drawn until the ARE conditions hold for it."""
    rng = np.random.default_rng(seed)
    alpha = 0.05 / np.sqrt(N)
    gamma = float(np.sqrt(2 * N * alpha**2))  # (3.53) with νᵢ = 1
    orders = rng.integers(2, 6, size=N)
    n_total = int(orders.sum())
    A, B, C, H = [], [], [], []
    for i, k in enumerate(orders):
        while True:
            S = rng.standard_normal((k, k)) / np.sqrt(k)
            Ai = S - (np.max(np.linalg.eigvals(S).real) + 1.0 + rng.uniform(0, 1)) * np.eye(k)
            Bi = rng.standard_normal((k, 1))
            Ci = rng.standard_normal((1, k))
            Hi = rng.standard_normal((1, n_total))
            Hi /= np.linalg.norm(Hi)
            if not check_are:
                break
            sub = Subsystem(Ai, Bi, Ci, alpha, Hi)
            d, _ = design_subsystem_are(i, sub, gamma, TUNING, strict=False)
            if d is not None:
                break
        A.append(Ai)
        B.append(Bi)
        C.append(Ci)
        H.append(Hi)
    return LargeScaleSystem.from_matrices(A, B, C, [alpha] * N, H)


def measure(fn: Callable[[], Any]) -> tuple[float, float, Any]:
    """(seconds of an untraced run, peak traced MiB of a second run, result)."""
    t0 = time.perf_counter()
    out = fn()
    seconds = time.perf_counter() - t0
    tracemalloc.start()
    fn()
    _cur, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return seconds, peak / 2**20, out


def peak_rss_mib() -> float:
    """Peak resident set size of this process so far (Linux: ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def lmi_one(N: int, formulation: str) -> dict[str, Any]:
    """One LMI design of the seeded N-subsystem system, in this process: seconds, status, certificate, peak RSS."""
    s = random_system(N, seed=1000 + N, check_are=False)
    t0 = time.perf_counter()
    try:
        d = design_lmi(s, LmiOptions(margin=0.5, formulation=formulation))
        out: dict[str, Any] = {
            "status": d.status, "alpha": d.alpha_certified, "step1": f"{d.step1.solver}: {d.step1.status}",
            "step2": f"{d.step2.solver}: {d.step2.status}", "seconds_step1": d.step1.seconds,
            "seconds_step2": d.step2.seconds, "max_eig_3_21": d.max_eig_closed_loop,
        }
    except Exception as exc:  # report, do not hide: the table shows the failure
        out = {"status": f"failed: {type(exc).__name__}: {str(exc)[:120]}", "alpha": float("nan"), "step1": "-",
               "step2": "-", "seconds_step1": float("nan"), "seconds_step2": float("nan"),
               "max_eig_3_21": float("nan")}
    out.update(N=N, n=s.n, seconds=time.perf_counter() - t0, formulation=formulation,
               resolved=LmiOptions(formulation=formulation).resolved_formulation(s), peak_rss_mib=peak_rss_mib())
    return out


def lmi_in_subprocess(N: int, formulation: str) -> dict[str, Any]:
    """:func:`lmi_one` in a fresh interpreter (one BLAS thread), so its peak RSS is this N's alone."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, __file__, "--lmi-one", str(N), "--formulation", formulation],
                          capture_output=True, text=True, env=env, check=False)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        return {"N": N, "n": float("nan"), "seconds": float("nan"),
                "status": f"subprocess failed: {proc.stderr[-200:]}",
                "alpha": float("nan"), "peak_rss_mib": float("nan"), "formulation": formulation, "resolved": "-",
                "step1": "-", "step2": "-", "seconds_step1": float("nan"), "seconds_step2": float("nan"),
                "max_eig_3_21": float("nan")}
    return dict(json.loads(lines[-1]))


def run(quick: bool = False) -> BenchResult:
    rows: list[list[Any]] = []
    summary: dict[str, float] = {}
    for N in (10, 100) if quick else (10, 100, 1000):
        s = random_system(N, seed=N, check_are=True)
        sec, mib, d = measure(lambda s=s: design_are(s, TUNING))
        assert all(c.satisfied for c in d.conditions if c.required)
        rows.append(["ARE (3.58)/(3.59)", N, s.n, sec, sec / N * 1e3, mib, peak_rss_mib(), "all conditions hold", "-",
                     "-"])
        summary[f"are_N{N}_s"] = sec
    lmi_seconds: dict[int, float] = {}
    for N in (2, 5) if quick else (2, 5, 10, 20, 30, 40, 50, 70, 100):
        r = lmi_in_subprocess(N, "auto")
        rows.append([f"LMI (3.40)/(3.41), {r['resolved']}", N, r["n"], r["seconds"], r["seconds"] / N * 1e3,
                     float("nan"), r["peak_rss_mib"], r["status"], r["alpha"],
                     f"{r['step1']} {r['seconds_step1']:.3g} s; {r['step2']} {r['seconds_step2']:.3g} s"])
        summary[f"lmi_N{N}_s"] = r["seconds"]
        lmi_seconds[N] = r["seconds"]
    budget = 60.0
    for N in (2, 5) if quick else (2, 5, 10, 20, 30, 40):
        r = lmi_in_subprocess(N, "cvxpy")
        rows.append(["LMI (3.40)/(3.41), cvxpy", N, r["n"], r["seconds"], r["seconds"] / N * 1e3, float("nan"),
                     r["peak_rss_mib"], r["status"], r["alpha"],
                     f"{r['step1']} {r['seconds_step1']:.3g} s; {r['step2']} {r['seconds_step2']:.3g} s"])
        summary[f"lmi_cvxpy_N{N}_s"] = r["seconds"]
        if not r["seconds"] <= budget:
            break
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    return BenchResult(
        title="Decentralized design vs number of subsystems N (orders 2-5)",
        columns=["route", "N", "n = Σnᵢ", "time [s]", "per subsystem [ms]", "traced peak [MiB]",
                 "peak RSS [MiB]", "status", "LMI α certified", "steps (solver: status, seconds)"],
        rows=rows,
        summary={"decentralized": summary, "lmi_route_seconds": lmi_seconds},
        notes=[
            "ARE route: one (3.58) + one (3.59) + two δ evaluations per subsystem; linear in N.",
            "LMI route, auto: the cvxpy formulation while 3n + r <= 100, else the exactly equivalent per-subsystem "
            "form (N blocks of size <= 4nᵢ, one r × r block) by the structured interior-point method "
            "(lipschitz_ctl/design/decentralized/structured_sdp.py), Clarabel on the same form as fallback.",
            "LMI route, cvxpy: (3.40)/(3.41) as written, Clarabel (SCS fallback), two SDPs with matrices of size "
            "n + N and 3n + N; stops after the first N over 60 s.",
            "memory: 'traced peak' = Python/numpy allocations of one ARE design under tracemalloc (second run); "
            "'peak RSS' = ru_maxrss (ARE rows: this process so far; LMI rows: a fresh subprocess per N).",
            f"machine load (1-min load average) at the end of the run: {load:.2f} on {os.cpu_count()} cores.",
        ],
    )


def _main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--lmi-one", type=int, metavar="N", help="one LMI design in this process, JSON on stdout")
    ap.add_argument("--formulation", default="auto")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    if a.lmi_one is not None:
        print(json.dumps(lmi_one(a.lmi_one, a.formulation)))
    else:
        print_result(run(quick=a.quick))


if __name__ == "__main__":
    _main()
