"""Which method certifies more plants: seeded random Lipschitz systems, n = 3..10.

Each plant: A with entries N(0, 1) (not necessarily stable), one input, two
outputs, Φ with q = 2 entries Φᵢ = sin(xⱼ)-like (∂Φᵢ/∂xⱼ ∈ [−1, 1]) at a
nominal scale γ₀ = 0.5. Thesis route: Sec. 2.5 with pre-gains placing
−ρ(A)·(1 … 2) (python-control), T = I, ε_o = 0, η_o = η_c = 1e-3. LMI
methods: gains bounded by 10× the pre-gains' norms. Reported per method:
share of plants whose output-feedback loop is certified at γ₀ (continuous;
structured also at a 1 ms period), and the median largest certified γ.
"""

from __future__ import annotations

import time

import control
import numpy as np

from lipschitz_ctl.bench import BenchResult, print_result
from lipschitz_ctl.design.lmi.explorer import PlantSpec, ThesisRoute, run_method, thesis_route
from lipschitz_ctl.design.lmi.nonlinearity import NonlinearityBounds

NOMINAL = 0.5
METHODS = ("lipschitz", "structured", "one-sided")


def random_plant(n: int, rng: np.random.Generator, k: int) -> PlantSpec:
    while True:
        A = rng.standard_normal((n, n))
        B = rng.standard_normal((n, 1))
        C = rng.standard_normal((2, n))
        if (np.linalg.matrix_rank(control.ctrb(A, B)) == n and np.linalg.matrix_rank(control.obsv(A, C)) == n):
            break
    lo, hi = np.zeros((n, n)), np.zeros((n, n))
    for _ in range(2):
        i, j = rng.integers(0, n, size=2)
        lo[i, j], hi[i, j] = -1.0, 1.0
    rho = max(1.0, float(np.max(np.abs(np.linalg.eigvals(A)))))
    poles = -rho * np.linspace(1.0, 2.0, n)
    K1 = np.asarray(control.place(A, B, poles))
    L1 = np.asarray(control.place(A.T, C.T, poles)).T
    route = ThesisRoute(L1, K1, np.eye(n), np.eye(n), 0.0, 1e-3, 1e-3)
    ref = (float(np.linalg.norm(L1, 2)), float(np.linalg.norm(K1, 2)))
    return PlantSpec(f"random-n{n}-{k}", A, B, C, NonlinearityBounds(n, lo, hi), NOMINAL, 1e-3, ref, route)


def run(quick: bool = False) -> BenchResult:
    rng = np.random.default_rng(2024)
    sizes = range(3, 11)
    per_size = 1 if quick else 3
    plants = [random_plant(n, rng, k) for n in sizes for k in range(per_size)]
    got: dict[str, list[float]] = {m: [] for m in ("thesis", *METHODS)}
    sampled: list[float] = []
    t0 = time.perf_counter()
    for p in plants:
        got["thesis"].append(thesis_route(p, sampled=False).loops["output-feedback"].gamma_cont)
        for m in METHODS:
            r = run_method(p, m, 10.0, rtol=2e-2, sampled=(m == "structured"))  # type: ignore[arg-type]
            got[m].append(r.loops["output-feedback"].gamma_cont)
            if m == "structured":
                sampled.append(r.loops["output-feedback"].gamma_sampled)
    secs = time.perf_counter() - t0
    rows = []
    summary: dict[str, float] = {}
    for m, vals in got.items():
        v = np.asarray(vals)
        share = float(np.mean(v >= NOMINAL))
        beats = float(np.mean(v > np.asarray(got["thesis"]))) if m != "thesis" else float("nan")
        rows.append([m, len(v), share, float(np.median(v)), beats])
        summary[f"certify_share_{m.replace('-', '_')}"] = share
    s = np.asarray(sampled)
    rows.append(["structured @ 1 ms", len(s), float(np.mean(s >= NOMINAL)), float(np.median(s)), float("nan")])
    summary["certify_share_structured_sampled"] = float(np.mean(s >= NOMINAL))
    return BenchResult(
        title=f"Certified output feedback on {len(plants)} random plants (n = 3..10, γ₀ = {NOMINAL})",
        columns=["method", "plants", "share certified at γ₀", "median largest γ", "share with γ > thesis"],
        rows=rows,
        summary=summary,
        notes=[f"{secs:.0f} s in total; gains ≤ 10× the pre-gains' norms; thesis route with T = I (seed 2024)"],
    )


if __name__ == "__main__":
    print_result(run())
