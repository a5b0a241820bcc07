"""Solving the LMIs of §3.2 with cvxpy: Clarabel first, SCS as fallback.

An interior-point solver (Clarabel) is accurate enough for a certificate; SCS
(first order) is tried only when Clarabel fails outright or reports an
inaccurate solution. A problem that no solver reports as solved raises
:class:`~lipschitz_ctl.errors.InfeasibleError` with every solver's status, so
no caller ever reads gains from an unsolved problem. Whatever the status, the
callers re-check the solution by eigenvalues before using it.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from ...errors import InfeasibleError, ValidationError

FloatArray = NDArray[np.float64]

#: Statuses whose variable values may be used (after the caller's eigenvalue re-check).
SOLVED = ("optimal", "optimal_inaccurate")

DEFAULT_SOLVERS: tuple[str, ...] = ("CLARABEL", "SCS")


@dataclass(frozen=True)
class SolveInfo:
    """Which solver answered, with what status, in how many seconds."""

    status: str
    solver: str
    seconds: float
    attempts: tuple[tuple[str, str], ...]


def solve(problem: cp.Problem, *, what: str, solvers: Sequence[str] = DEFAULT_SOLVERS) -> SolveInfo:
    """Solve ``problem``, trying ``solvers`` in order.

    The first ``"optimal"`` answer is taken; an ``"optimal_inaccurate"`` one
    only if no later solver does better. A definite ``"infeasible"`` /
    ``"unbounded"`` answer of an interior-point solver ends the search.

    Raises
    ------
    ValidationError
        An unknown or uninstalled solver name.
    InfeasibleError
        No solver solved the problem; the message lists each solver's status.
    """
    installed = set(cp.installed_solvers())
    for s in solvers:
        if s not in installed:
            raise ValidationError(f"LMI solver {s!r} is not installed (installed: {sorted(installed)})")
    attempts: list[tuple[str, str]] = []
    fallback: SolveInfo | None = None
    fallback_values: list[object] = []
    t0 = time.perf_counter()
    for s in solvers:
        try:
            problem.solve(solver=s)
            status = str(problem.status)
        except cp.error.SolverError as exc:
            status = f"solver_error ({str(exc).splitlines()[0]})"
        attempts.append((s, status))
        if status == "optimal":
            return SolveInfo(status, s, time.perf_counter() - t0, tuple(attempts))
        if status == "optimal_inaccurate" and fallback is None:
            fallback = SolveInfo(status, s, time.perf_counter() - t0, tuple(attempts))
            fallback_values = [v.value for v in problem.variables()]
        if status in ("infeasible", "unbounded") and s == "CLARABEL":
            break
    if fallback is not None:
        # Restore the inaccurate-but-usable values (a later failing solver may have cleared them).
        for v, val in zip(problem.variables(), fallback_values, strict=True):
            v.value = val
        return SolveInfo(fallback.status, fallback.solver, time.perf_counter() - t0, tuple(attempts))
    summary = ", ".join(f"{s}: {st}" for s, st in attempts)
    raise InfeasibleError(f"{what} was not solved ({summary})", status=attempts[-1][1] if attempts else "none")


def max_eig(M: FloatArray) -> float:
    """Largest eigenvalue of the symmetric part of ``M``."""
    return float(np.max(np.linalg.eigvalsh(0.5 * (M + M.T))))


def sym(X: cp.Expression) -> cp.Expression:
    """Symmetric part of a cvxpy expression (so ``<<`` sees a symmetric matrix)."""
    return 0.5 * (X + X.T)


def selectors(sizes: Sequence[int]) -> list[FloatArray]:
    """Column-selection matrices Eᵢ (Σsizes × sizesᵢ) with ``x = Σ Eᵢ xᵢ``."""
    total = int(sum(sizes))
    out = []
    off = 0
    for k in sizes:
        E = np.zeros((total, k))
        E[off : off + k, :] = np.eye(k)
        out.append(E)
        off += k
    return out


def block_diag_expr(blocks: Sequence[cp.Expression], rows: Sequence[int], cols: Sequence[int]) -> cp.Expression:
    """diag(X₁, …, X_N) of cvxpy blocks, as Σ Eᵢ Xᵢ Fᵢᵀ (no N² zero blocks)."""
    Er, Ec = selectors(rows), selectors(cols)
    expr: cp.Expression = Er[0] @ blocks[0] @ Ec[0].T
    for E, X, F in zip(Er[1:], blocks[1:], Ec[1:], strict=True):
        expr = expr + E @ X @ F.T
    return expr
