"""δ(M, N): level-set vs bisection time and agreement with a dense-grid reference (n = 4, 20, 100)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar

from lipschitz_ctl.bench import BenchResult, best_time, print_result
from lipschitz_ctl.design.delta import delta_details, sigma_min


def dense_reference(M: np.ndarray, N: np.ndarray, points: int) -> float:
    eig_w = np.abs(np.linalg.eigvals(M).imag)
    wmax = 2.0 * (np.linalg.norm(M, 2) + np.linalg.norm(N, 2)) + eig_w.max()
    grid = np.unique(np.concatenate([np.linspace(0.0, wmax, points), eig_w]))
    vals = np.array([sigma_min(M, N, w) for w in grid])
    best = float(vals.min())
    for i in np.argsort(vals)[:6]:
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        r = minimize_scalar(lambda w: sigma_min(M, N, w), bounds=(lo, hi), method="bounded",
                            options={"xatol": 1e-13})
        best = min(best, float(r.fun))
    return best


def run(quick: bool = False) -> BenchResult:
    rng = np.random.default_rng(7)
    rows = []
    summary: dict[str, float] = {}
    for n in (4, 12, 20) if quick else (4, 20, 100):
        M = rng.standard_normal((n, n)) - 0.5 * np.eye(n)
        N = 0.3 * rng.standard_normal((2, n))
        ls = delta_details(M, N, tol=1e-10)
        t_ls = best_time(lambda M=M, N=N: delta_details(M, N, tol=1e-10), repeat=3 if quick else 7)
        t_bi = best_time(lambda M=M, N=N: delta_details(M, N, tol=1e-10, method="bisection"), repeat=1 if quick
                         else 3)
        ref = dense_reference(M, N, 400 if quick else 4000)
        rows.append([n, ls.delta, abs(ls.delta - ref) / ref, ls.hamiltonian_solves, t_ls * 1e3, t_bi * 1e3,
                     t_bi / t_ls])
        summary[f"delta_n{n}_ms"] = t_ls * 1e3
    return BenchResult(
        title="δ(M, N) to 1e-10: level-set vs bisection (same process)",
        columns=["n", "δ", "rel. diff vs dense grid", "Hamiltonian solves", "level-set [ms]", "bisection [ms]",
                 "speed-up ×"],
        rows=rows,
        summary={"delta_ms": summary},
        notes=["target: n = 100 in <= 150 ms; the dense grid is an independent check, not a timing baseline"],
    )


if __name__ == "__main__":
    print_result(run())
