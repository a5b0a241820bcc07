"""Largest certified γ by bracketing + bisection.

Every probe is a full certificate (solver + eigenvalue re-check), so the
returned value is certified *at itself*; that nothing above it is certified
relies on feasibility being monotone in γ, which holds when the families are
nested (sΦ's bounds grow with s: 0 inside every Jacobian interval, ψ = 0) —
true for every example here. The bisection stops at relative width ``rtol``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

from ...errors import ValidationError

T = TypeVar("T")


@dataclass(frozen=True)
class SearchResult(Generic[T]):
    """Largest certified γ (0.0 and ``None`` if even the smallest probe failed) and its certificate."""

    gamma: float
    result: T | None
    upper: float
    probes: int


def largest_gamma(
    probe: Callable[[float], T | None],
    *,
    start: float = 1.0,
    lower: float = 0.0,
    cap: float = 1e5,
    floor: float = 1e-4,
    rtol: float = 2e-3,
) -> SearchResult[T]:
    """Largest γ in [floor, cap] with ``probe(γ)`` not ``None``.

    Brackets geometrically from ``start`` (doubling up / halving down), then
    bisects. ``lower`` > 0 is a γ already known to be certified (probed once
    to get its certificate).
    """
    if not (start > 0 and cap > floor > 0 and 0 < rtol < 1):
        raise ValidationError(f"bad search settings: start={start}, floor={floor}, cap={cap}, rtol={rtol}")
    probes = 0

    def p(g: float) -> T | None:
        nonlocal probes
        probes += 1
        return probe(g)

    lo, best = 0.0, None
    if lower > 0:
        best = p(lower)
        if best is not None:
            lo = lower
    hi = max(start, 2 * lo) if lo else start
    res = p(hi)
    if res is not None:
        lo, best = hi, res
        while lo < cap:
            hi = min(2 * lo, cap)
            res = p(hi)
            if res is None:
                break
            lo, best = hi, res
        else:
            return SearchResult(lo, best, lo, probes)
    elif lo == 0.0:
        g = start
        while g > floor:
            g /= 4
            res = p(g)
            if res is not None:
                lo, best = g, res
                break
            hi = g
        else:
            return SearchResult(0.0, None, hi, probes)
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        res = p(mid)
        if res is not None:
            lo, best = mid, res
        else:
            hi = mid
    return SearchResult(lo, best, hi, probes)
