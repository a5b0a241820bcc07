"""Decentralized design (Chapter 3): time and memory versus the number of subsystems N.

Random controllable/observable subsystems of order 2-5 (single input/output,
Hurwitz, spectral abscissa <= -1), one normalised bounding row Hᵢ each and
αᵢ = 0.05/√N (so γ of (3.53) stays 0.05·√2 whatever N is). The ARE route
(§3.3) is per subsystem, so its time must grow linearly in N; the LMI route
(§3.2) solves two SDPs over the whole system and is run up to the N where
it takes about a minute (or the largest N listed).
"""

from __future__ import annotations

import resource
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


def run(quick: bool = False) -> BenchResult:
    rows: list[list[Any]] = []
    summary: dict[str, float] = {}
    for N in (10, 100) if quick else (10, 100, 1000):
        s = random_system(N, seed=N, check_are=True)
        sec, mib, d = measure(lambda s=s: design_are(s, TUNING))
        assert all(c.satisfied for c in d.conditions if c.required)
        rows.append(["ARE (3.58)/(3.59)", N, s.n, sec, sec / N * 1e3, mib, peak_rss_mib(), "all conditions hold", "-"])
        summary[f"are_N{N}_s"] = sec
    budget = 60.0
    for N in (2, 5) if quick else (2, 5, 10, 20, 30, 40):
        s = random_system(N, seed=1000 + N, check_are=False)
        t0 = time.perf_counter()
        try:
            d = design_lmi(s, LmiOptions(margin=0.5))
            status, alpha = d.status, d.alpha_certified
        except Exception as exc:  # report, do not hide: the table shows the failure
            status, alpha = f"failed: {type(exc).__name__}", float("nan")
        sec = time.perf_counter() - t0
        rows.append(["LMI (3.40)/(3.41)", N, s.n, sec, sec / N * 1e3, float("nan"), peak_rss_mib(), status, alpha])
        summary[f"lmi_N{N}_s"] = sec
        if sec > budget:
            break
    return BenchResult(
        title="Decentralized design vs number of subsystems N (orders 2-5)",
        columns=["route", "N", "n = Σnᵢ", "time [s]", "per subsystem [ms]", "traced peak [MiB]",
                 "process peak RSS [MiB]", "status", "LMI α certified"],
        rows=rows,
        summary={"decentralized": summary},
        notes=[
            "ARE route: one (3.58) + one (3.59) + two δ evaluations per subsystem; linear in N.",
            "LMI route: Clarabel, two SDPs with matrices of size n + N and 3n + N; stops after the first N over 60 s.",
            "memory: 'traced peak' = Python/numpy allocations of one ARE design under tracemalloc (second run); "
            "'process peak RSS' = ru_maxrss so far (monotone; the solver's own allocations show only there).",
        ],
    )


if __name__ == "__main__":
    print_result(run())
