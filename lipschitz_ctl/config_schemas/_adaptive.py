"""Pieces shared by the Chapter 4 schemas (``example-4-2``, ``lugre-link``): the ``design`` section."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field

from .base import Buffer, Section, fail, samples
from .fields import (
    Invalid,
    check_matrix,
    check_number,
    check_vector,
    custom,
    list_of,
    matrix,
    number,
    optional,
    positive_definite,
    vector,
)


def _gamma(value: Any) -> Any:
    """Γ of (4.37): a number > 0 (Γ = γI), a diagonal (entries > 0) or a symmetric positive definite matrix."""
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, (list, tuple)) for v in value):
        m = check_matrix(value, symmetric=True)
        if not positive_definite(m):
            raise Invalid("must be positive definite (Theorem 4.1: Γ = Γᵀ > 0)", value)
        return m
    if isinstance(value, (list, tuple)):
        return check_vector(value, gt=0)
    try:
        return check_number(value, gt=0)
    except Invalid:
        raise Invalid("must be a number > 0, a list of numbers > 0 (a diagonal) or a symmetric matrix",
                      value) from None


def _label(value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise Invalid("must be a component label such as '1*z2'", value)
    return value


def _sign(value: Any) -> float:
    x = check_number(value)
    if x not in (1.0, -1.0):
        raise Invalid("must be 1 or -1 (the known sign of a θ entry, A4.6)", value)
    return x


SymMatrix = Annotated[list[list[float]], matrix(symmetric=True)]


class AdaptiveDesign(Section):
    """``design`` of (4.36)-(4.39): feedback c (or poles), Q, P_z, Q_z, Γ, σ and the sampling box."""

    c: Annotated[list[float] | None, optional(vector())] = None
    poles: Annotated[list[float] | None, optional(vector(lt=0))] = None
    theta_sign: Annotated[list[float], list_of(_sign, "signs 1 or -1")]
    Q: SymMatrix
    P_z: SymMatrix
    Q_z: Annotated[list[list[float]] | None, optional(matrix(symmetric=True))] = None
    Gamma: Annotated[Any, custom(_gamma)]
    sigma: Annotated[float, number(ge=0)] = 0.0
    keep: Annotated[list[str], list_of(_label, "component labels such as '1*z2'", min_size=0)] = Field(
        default_factory=list
    )
    sample_low: Annotated[list[float] | None, optional(vector())] = None
    sample_high: Annotated[list[float] | None, optional(vector())] = None


def check_design(d: AdaptiveDesign, *, n: int, m: int, p: int, where: str = "design") -> None:
    """Shapes against the system (state n, unmeasured state m, p parameters), (4.39) and A4.5.

    Both Chapter 4 examples have M = [[0, 1], [0, 0]] and h = [0, h2], h2 > 0, so M - h cᵀ
    is Hurwitz exactly when every c_i > 0.
    """
    if (d.c is None) == (d.poles is None):
        fail(f"{where}.c", f"must be given, or {where}.poles instead, not both (exactly one of the two)",
             d.c)
    for key in ("c", "poles", "sample_low", "sample_high"):
        v = getattr(d, key)
        if v is not None and len(v) != n:
            fail(f"{where}.{key}", f"must have n = {n} entries (the state x)", v)
    for i, c in enumerate(d.c or ()):
        if not c > 0:
            fail(f"{where}.c[{i}]", "must be > 0 ((4.39): M - h cᵀ must be Hurwitz, i.e. every c_i > 0 here)", c)
    if len(d.theta_sign) != p:
        fail(f"{where}.theta_sign", f"must have p = {p} entries (one per unknown θ)", d.theta_sign)
    if len(d.Q) != n:
        fail(f"{where}.Q", f"must be {n}x{n} (n x n)", d.Q)
    if not positive_definite(d.Q):
        fail(f"{where}.Q", "must be positive definite ((4.39): Q = Qᵀ > 0)", d.Q)
    for key in ("P_z", "Q_z"):
        v = getattr(d, key)
        if v is not None and len(v) != m:
            fail(f"{where}.{key}", f"must be {m}x{m} (size of the unmeasured state z)", v)
    if not positive_definite(d.P_z):
        fail(f"{where}.P_z", "must be positive definite (A4.5: P_z = P_zᵀ > 0)", d.P_z)
    labels = {f"{c}*z{j}" for c in ["1", *(f"theta{k}" for k in range(1, p + 1))] for j in range(1, m + 1)}
    for i, label in enumerate(d.keep):
        if label not in labels:
            fail(f"{where}.keep[{i}]", f"must name a component of the modified form (4.15), one of {sorted(labels)}",
                 label)
    if d.sample_low is not None and d.sample_high is not None:
        for i, (lo, hi) in enumerate(zip(d.sample_low, d.sample_high)):
            if not hi > lo:
                fail(f"{where}.sample_high[{i}]", f"must be > {where}.sample_low[{i}] = {lo:g} (a non-empty box)", hi)


def trace_buffer(t_key: str, t_final: float, dt_key: str, dt: float, every: int, per_sample: int, what: str,
                 runs: int = 1) -> Buffer:
    """One closed-loop trace kept by a Chapter 4 run (``runs`` of them alive at once)."""
    settings: tuple[tuple[str, Any], ...] = ((t_key, t_final), (dt_key, dt))
    if every != 1:
        settings += (("sim.record_every", every),)
    return Buffer(settings, samples(t_final, dt, every), runs * per_sample, what)
