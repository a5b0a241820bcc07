"""CAREX (SLICOT's CARE collection, as in scipy's tests): solve_are vs scipy.linalg.solve_continuous_are.

Each case AᵀX + XA − XGX + Q = 0, G = BR⁻¹Bᵀ, goes through ``solve_are(A, −G, Q)``
(thesis sign (2.4)) and through ``scipy.linalg.solve_continuous_are(A, B, Q, R)``
in the same process. A case counts as solved when the relative residual
‖AᵀX + XA − XGX + Q‖₁ / (‖Q‖₁ + ‖X‖₁(2‖A‖₁ + ‖G‖₁‖X‖₁)) is below 1e-10.
Times are the best of a few calls each; the ratio is scipy's time over ours.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import scipy.linalg as sla

from lipschitz_ctl.bench import BenchResult, best_time, data_module, print_result
from lipschitz_ctl.design.riccati import solve_are_details


def _attempt(fn: Any) -> tuple[Any, str]:
    try:
        return fn(), ""
    except np.linalg.LinAlgError as exc:  # NumericalError is a LinAlgError too
        return None, str(exc)


def _short(reason: str, width: int = 70) -> str:
    return reason if len(reason) <= width else reason[: width - 1] + "…"


def run(quick: bool = False) -> BenchResult:
    load = os.getloadavg()[0]
    cc = data_module("carex_cases")
    target = cc.RESIDUAL_TARGET
    rows = []
    solved = {"ours": [], "scipy": []}
    per_case: dict[str, Any] = {}
    t_ours = t_scipy = 0.0
    for c in cc.cases():
        G = c.G()
        ours, why_ours = _attempt(lambda c=c, G=G: solve_are_details(c.A, -G, c.Q))
        theirs, why_scipy = _attempt(lambda c=c: sla.solve_continuous_are(c.A, c.B, c.Q, c.R))
        repeat = 1 if quick or c.n > 200 else 3
        to = best_time(lambda c=c, G=G: _attempt(lambda: solve_are_details(c.A, -G, c.Q)), repeat=repeat)
        ts = best_time(lambda c=c: _attempt(lambda: sla.solve_continuous_are(c.A, c.B, c.Q, c.R)), repeat=repeat)
        t_ours, t_scipy = t_ours + to, t_scipy + ts
        r_ours = cc.relative_residual(c.A, G, c.Q, ours.P) if ours is not None else float("nan")
        r_scipy = cc.relative_residual(c.A, G, c.Q, theirs) if theirs is not None else float("nan")
        for who, r in (("ours", r_ours), ("scipy", r_scipy)):
            if r < target:
                solved[who].append(c.index)
        note = why_ours or why_scipy
        if ours is not None and not note:
            note = f"{ours.refinement_steps} Newton step(s)" if ours.refinement_steps else ""
        rows.append([
            c.index, c.carex, c.n, r_ours, r_scipy, to * 1e3, ts * 1e3, ts / to,
            ours.axis_distance if ours is not None else float("nan"),
            _short(("ours: " + why_ours if why_ours else "") + ("scipy: " + why_scipy if why_scipy else "") or note),
        ])
        per_case[str(c.index)] = {"ours": r_ours, "scipy": r_scipy, "ours_ms": to * 1e3, "scipy_ms": ts * 1e3}
    missed = sorted(set(solved["scipy"]) - set(solved["ours"]))
    return BenchResult(
        title=f"CAREX (scipy's 20 cases): solve_are vs scipy solve_continuous_are, solved = residual < {target:g}",
        columns=["case", "CAREX #", "n", "ours residual", "scipy residual", "ours [ms]", "scipy [ms]",
                 "scipy/ours time", "axis distance", "refusal / note"],
        rows=rows,
        summary={"carex": {"solved_ours": len(solved["ours"]), "solved_scipy": len(solved["scipy"]),
                           "scipy_solved_we_missed": missed, "total_ms_ours": t_ours * 1e3,
                           "total_ms_scipy": t_scipy * 1e3, "cases": per_case}},
        notes=[
            f"solved: ours {len(solved['ours'])}/20, scipy {len(solved['scipy'])}/20; scipy-solved cases we miss: "
            f"{missed or 'none'}; total time ours {t_ours * 1e3:.0f} ms, scipy {t_scipy * 1e3:.0f} ms",
            "target: every case scipy solves, and more; >= 19/20 at residual < 1e-10",
            "axis distance: min |Re λ| of the balanced Hamiltonian / its 1-norm; case 10 (CAREX 11) has exact "
            "double eigenvalues ±i, so its solution is stabilizing only to working precision (as scipy's)",
            f"times: best of 3 calls (1 for n > 200), both solvers interleaved in one process; 1-min load average "
            f"at the start {load:.1f} on {os.cpu_count()} cores (a loaded machine slows scipy's small cases most)",
        ],
    )


if __name__ == "__main__":
    print_result(run())
