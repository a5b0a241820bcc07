"""Chapter 6 trace bounds: tightness (bound / actual) on random cases, violations, and cost per call.

For each bound: the ratios upper/actual and actual/lower over seeded random
cases (sizes 2–10, ill-conditioned ones included), the worst relative
violation (should be rounding only, <= 1e-9), how often the *printed* form of
the corrected statements fails, and the time per call.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from lipschitz_ctl.bench import BenchResult, print_result
from lipschitz_ctl.design.bounds import (
    TraceBounds,
    are_trace_bounds,
    lde_trace_bounds,
    lyapunov_trace_bounds,
    mu_max,
    mu_min,
    transition_trace_bounds,
)
from lipschitz_ctl.design.riccati import Solution, solve_are, solve_lyapunov
from lipschitz_ctl.errors import NumericalError


def _psd(rng: np.random.Generator, n: int, rank: int | None = None, spread: float = 2.0) -> np.ndarray:
    r = int(rng.integers(1, n + 1)) if rank is None else rank
    G = rng.standard_normal((n, r)) * 10.0 ** rng.uniform(-spread, spread, size=r)
    return G @ G.T


def _spd(rng: np.random.Generator, n: int, decades: float) -> np.ndarray:
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return (U * 10.0 ** rng.uniform(-decades / 2, decades / 2, size=n)) @ U.T


def _mu_negative(rng: np.random.Generator, n: int) -> np.ndarray:
    G = rng.standard_normal((n, n))
    return -_spd(rng, n, rng.uniform(0, 6)) + (G - G.T) * 10.0 ** rng.uniform(-3, 2)


class _Stats:
    def __init__(self) -> None:
        self.up: list[float] = []
        self.low: list[float] = []
        self.violation = -math.inf
        self.printed_fail = 0
        self.cases = 0
        self.seconds = 0.0

    def add(self, b: TraceBounds, actual: float, seconds: float, printed_ok: bool | None = None) -> None:
        self.cases += 1
        self.seconds += seconds
        if math.isfinite(b.upper) and actual > 0:
            self.up.append(b.upper / actual)
        if b.lower > 0:
            self.low.append(actual / b.lower)
        scale = max(abs(actual), 1e-300)
        self.violation = max(self.violation, (actual - b.upper) / scale, (b.lower - actual) / scale)
        if printed_ok is False:
            self.printed_fail += 1

    def row(self, name: str, printed: str) -> list[Any]:
        def q(v: list[float]) -> str:
            if not v:
                return "—"
            a = np.asarray(v)
            return f"{a.min():.4g} / {np.median(a):.4g} / {a.max():.4g}"

        fail = f"{self.printed_fail}/{self.cases}" if printed else "—"
        return [name, self.cases, q(self.up), q(self.low), f"{self.violation:.2g}", printed or "—", fail,
                1e6 * self.seconds / max(self.cases, 1)]


def _timed(fn: Callable[..., TraceBounds], *args: Any) -> tuple[TraceBounds, float]:
    t0 = time.perf_counter()
    b = fn(*args)
    return b, time.perf_counter() - t0


def run(quick: bool = False) -> BenchResult:
    rng = np.random.default_rng(2024)
    cases = 100 if quick else 400
    rows = []

    s = _Stats()
    for _ in range(cases):
        n = int(rng.integers(2, 11))
        A, Q = _mu_negative(rng, n), _psd(rng, n)
        tr = float(np.trace(solve_lyapunov(A, Q)))
        b, dt = _timed(lyapunov_trace_bounds, A, Q)
        printed = -np.trace(Q) / (2 * mu_max(A)) <= tr <= -np.trace(Q) / (2 * mu_min(A))
        s.add(b, tr, dt, bool(printed))
    rows.append(s.row("(6.68) Lyapunov, corrected", "(6.68) as printed"))

    s_pos, s_zero = _Stats(), _Stats()
    for _ in range(cases):
        n = int(rng.integers(2, 11))
        P = _spd(rng, n, rng.uniform(0, 5))
        zero = rng.random() < 0.5
        R = _psd(rng, n, rank=int(rng.integers(0, n)) if zero else n, spread=1.0)
        Q = _psd(rng, n)
        G = rng.standard_normal((n, n))
        A = np.linalg.solve(P, (G - G.T) * 10.0 ** rng.uniform(-2, 1) - 0.5 * (Q + P @ R @ P))
        b, dt = _timed(are_trace_bounds, A, R, Q)
        tr = float(np.trace(P))
        if zero:
            s_zero.add(b, tr, dt, bool(tr <= -np.trace(Q) / (2 * mu_min(A))))
        else:
            s_pos.add(b, tr, dt)
    rows.append(s_pos.row("(6.89a) ARE, λmin(R) > 0, constructed P", ""))
    rows.append(s_zero.row("(6.89b) ARE, λmin(R) = 0, constructed P", "(6.89b) as printed"))

    s = _Stats()
    for _ in range(cases):
        n = int(rng.integers(2, 11))
        A = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-1, 1) - rng.uniform(0, 3) * np.eye(n)
        R, Q = _psd(rng, n, spread=1.0), _psd(rng, n)
        solutions: tuple[Solution, ...] = ("stabilizing", "antistabilizing")
        for which in solutions:
            try:
                P = solve_are(A, R, Q, solution=which)
            except NumericalError:
                continue
            if np.linalg.eigvalsh(P)[0] < 0:
                continue
            b, dt = _timed(are_trace_bounds, A, R, Q)
            s.add(b, float(np.trace(P)), dt)
    rows.append(s.row("(6.89) ARE, solve_are solutions ≥ 0", ""))

    s = _Stats()
    for _ in range(cases):
        n = int(rng.integers(2, 11))
        A = rng.standard_normal((n, n)) - rng.uniform(-1, 3) * np.eye(n)
        X = _psd(rng, n)
        t = rng.uniform(0.05, 2.0)
        Phi = sla.expm(A * t)
        b, dt = _timed(transition_trace_bounds, A, X, t)
        s.add(b, float(np.trace(Phi @ X @ Phi.T)), dt)
    rows.append(s.row("(6.36) Lemma 6.2, constant A", ""))

    s = _Stats()
    for _ in range(cases // 10 if quick else cases // 8):
        n = int(rng.integers(2, 6))
        A0, A1, G0, G1 = (rng.standard_normal((n, n)) for _ in range(4))
        w = rng.uniform(0.5, 4)

        def A_of(t: float, A0: np.ndarray = A0, A1: np.ndarray = A1, n: int = n, w: float = w) -> np.ndarray:
            return A0 - np.eye(n) + np.sin(w * t) * A1

        def Q_of(t: float, G0: np.ndarray = G0, G1: np.ndarray = G1, w: float = w) -> np.ndarray:
            G = G0 + np.cos(w * t) * G1
            return G @ G.T

        P0 = _psd(rng, n)
        T = rng.uniform(0.2, 1.5)

        def rhs(s_: float, y: np.ndarray, n: int = n, A_of: Any = A_of, Q_of: Any = Q_of) -> np.ndarray:
            P = y.reshape(n, n)
            A = A_of(s_)
            return (A.T @ P + P @ A + Q_of(s_)).ravel()

        sol = solve_ivp(rhs, (0.0, T), P0.ravel(), method="DOP853", rtol=1e-12, atol=1e-14)
        t0 = time.perf_counter()
        lb = lde_trace_bounds(A_of, Q_of, P0, [0.0, T])
        dt = time.perf_counter() - t0
        s.add(TraceBounds(float(lb.lower[-1]), float(lb.upper[-1])), float(np.trace(sol.y[:, -1].reshape(n, n))), dt)
    rows.append(s.row("(6.49) time-varying LDE", ""))

    return BenchResult(
        title="Chapter 6 trace bounds: tightness on random cases (min / median / max)",
        columns=["bound", "cases", "upper / actual", "actual / lower", "worst violation (rel.)", "printed form",
                 "printed fails", "µs per call"],
        rows=rows,
        summary={"bounds_worst_violation": max(float(r[4]) for r in rows)},
        notes=[
            "violation = max((actual − upper)/actual, (lower − actual)/actual); < 0: every case strictly inside",
            "(6.89b) λmin(R) = 0: no finite upper bound (the printed upper bound is the true lower bound)",
        ],
    )


if __name__ == "__main__":
    print_result(run())
