"""The ARE route to decentralized output feedback (§3.3).

Per subsystem i, with γ from (3.53):

1. solve (3.58) AᵢᵀPᵢ + PᵢAᵢ + 2Pᵢ(I − Πᵢ)Pᵢ + (γ² + ηᵢ)I = 0, Πᵢ = Bᵢ(BᵢᵀBᵢ)⁻¹Bᵢᵀ
   (its Hamiltonian is hyperbolic iff (3.64));
2. Kᵢ = −(BᵢᵀBᵢ)⁻¹BᵢᵀPᵢ (3.55) and Q̃ᵢ₁ = KᵢᵀBᵢᵀBᵢKᵢ;
3. solve (3.59) AᵢᵀP̃ᵢ + P̃ᵢAᵢ + P̃ᵢP̃ᵢ + Q̃ᵢ₁ + η̃ᵢI − εᵢCᵢᵀCᵢ = 0 (hyperbolic if (3.71));
4. Lᵢ = ½εᵢP̃ᵢ⁻¹Cᵢᵀ (3.56).

Options: the ε-weighted inequalities of Remark 3.13 ((3.55′), (3.58′),
(3.59′), conditions (3.64′)/(3.71′)); the pre-feedback of Remark 3.7
((3.61)/(3.62)) for unstable Aᵢ; Lemma 3.7 (invertible Bᵢ: (3.58) is a
Lyapunov equation) and Lemma 3.8 (invertible Cᵢ: condition (3.74)); the gain
amplification of Remark 3.12. The work is per subsystem, so the design is
linear in N; the only global quantity is γ.

Chapter 3 prints the *stabilizing* solution of (3.58)/(3.59) (A + RP
Hurwitz); all solutions are positive definite there (see DESIGN.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import AssumptionError, NumericalError, ValidationError
from ...validation import as_matrix, positive, spectral_abscissa, symmetrize
from ..delta import delta
from ..riccati import solve_are_details, solve_lyapunov
from .conditions import ConditionCheck
from .system import LargeScaleSystem, Subsystem, block_diag_of

FloatArray = NDArray[np.float64]

#: Relative rank tolerance for "Bᵢ has full column rank" / "Bᵢ, Cᵢ invertible".
RANK_RTOL = 1e-10


@dataclass(frozen=True)
class AreTuning:
    """Design constants of one subsystem for the ARE route.

    Attributes
    ----------
    eta, eta_tilde
        ηᵢ > 0 of (3.58) and η̃ᵢ > 0 of (3.59).
    eps
        εᵢ > 0 of the observer gain (3.56).
    eps1, eps2, eps3
        εᵢ₁, εᵢ₂, εᵢ₃ > 0 of Remark 3.13 (all 1: the plain design (3.55)-(3.59)).
    amplification
        ε′ᵢ/εᵢ ≥ 1 of Remark 3.12: the observer gain used is ½ε′ᵢP̃ᵢ⁻¹Cᵢᵀ.
    K_bar, L_bar
        Pre-feedback gains of Remark 3.7 (Aᵢ − BᵢK̄ᵢ and Aᵢ − L̄ᵢCᵢ Hurwitz), or None.
    """

    eta: float
    eta_tilde: float
    eps: float
    eps1: float = 1.0
    eps2: float = 1.0
    eps3: float = 1.0
    amplification: float = 1.0
    K_bar: FloatArray | None = None
    L_bar: FloatArray | None = None

    @property
    def primed(self) -> bool:
        """Whether Remark 3.13's weights differ from 1."""
        return not (self.eps1 == 1.0 and self.eps2 == 1.0 and self.eps3 == 1.0)

    def validated(self, i: int, sub: Subsystem) -> AreTuning:
        """A copy with checked numbers and pre-feedback shapes (``i`` 0-based, messages 1-based)."""
        j = i + 1
        for name in ("eta", "eta_tilde", "eps", "eps1", "eps2", "eps3"):
            positive(f"{name} of subsystem {j}", getattr(self, name))
        amp = positive(f"amplification of subsystem {j}", self.amplification)
        if amp < 1.0:
            raise ValidationError(
                f"Remark 3.12 needs eps'_{j} >= eps_{j} (amplification >= 1), got amplification {amp}"
            )
        Kb = None if self.K_bar is None else as_matrix(f"K_bar_{j}", self.K_bar, rows=sub.m, cols=sub.n)
        Lb = None if self.L_bar is None else as_matrix(f"L_bar_{j}", self.L_bar, rows=sub.n, cols=sub.p)
        return AreTuning(
            float(self.eta), float(self.eta_tilde), float(self.eps), float(self.eps1), float(self.eps2),
            float(self.eps3), amp, Kb, Lb,
        )


@dataclass(frozen=True)
class SubsystemAreDesign:
    """The ARE-route design of one subsystem.

    Attributes
    ----------
    P, Pt
        Solutions Pᵢ of (3.58)/(3.58′) and P̃ᵢ of (3.59)/(3.59′).
    K
        Controller gain (3.55)/(3.55′)/(3.61).
    L
        Observer gain used: (3.56)/(3.62) times the Remark 3.12 amplification.
    L_nominal
        (3.56)/(3.62) without amplification.
    Qt1, Qt
        Q̃ᵢ₁ and Q̃ᵢ = Q̃ᵢ₁ + η̃ᵢI − εᵢCᵢᵀCᵢ.
    Ac, Ao
        Aᵢ − BᵢK̄ᵢ and Aᵢ − L̄ᵢCᵢ (= Aᵢ without pre-feedback).
    controller_case, observer_case
        How Pᵢ and P̃ᵢ were obtained (ARE or the Lemma 3.7/3.8 special cases).
    residuals
        Relative residuals of the two equations.
    """

    index: int
    P: FloatArray
    Pt: FloatArray
    K: FloatArray
    L: FloatArray
    L_nominal: FloatArray
    Qt1: FloatArray
    Qt: FloatArray
    Ac: FloatArray
    Ao: FloatArray
    conditions: tuple[ConditionCheck, ...]
    controller_case: str
    observer_case: str
    residuals: tuple[float, float]


@dataclass(frozen=True)
class AreDesign:
    """The decentralized ARE-route design of the whole system."""

    gamma: float
    subsystems: tuple[SubsystemAreDesign, ...]
    primed: bool
    conditions: tuple[ConditionCheck, ...] = field(default=())

    @property
    def K_D(self) -> FloatArray:
        """diag(K₁, …, K_N) (3.12)."""
        return block_diag_of([s.K for s in self.subsystems])

    @property
    def L_D(self) -> FloatArray:
        """diag(L₁, …, L_N) (3.13), amplified gains."""
        return block_diag_of([s.L for s in self.subsystems])

    def as_dict(self) -> dict[str, Any]:
        """JSON-able summary: ``gamma``, ``P1``, ``Pt1``, ``K1``, ``L1``, … (1-based) and ``conditions``."""
        out: dict[str, Any] = {"gamma": self.gamma, "primed": self.primed}
        for s in self.subsystems:
            k = s.index + 1
            out[f"P{k}"] = s.P
            out[f"Pt{k}"] = s.Pt
            out[f"K{k}"] = s.K
            out[f"L{k}"] = s.L_nominal
            out[f"L{k}_used"] = s.L
            out[f"cases{k}"] = {"controller": s.controller_case, "observer": s.observer_case}
            out[f"residuals{k}"] = list(s.residuals)
        out["conditions"] = [c.as_dict() for c in self.conditions]
        out["all_conditions_satisfied"] = all(c.satisfied for c in self.conditions if c.required)
        return out


def gamma_are(system: LargeScaleSystem, tunings: Sequence[AreTuning]) -> float:
    """γ of (3.53), γ² = Σ 2αᵢ²νᵢ; with Remark 3.13's weights γ² = Σ (1/εᵢ₂ + 1/εᵢ₃) αᵢ²νᵢ.

    The primed form follows from (3.51′b)/(3.51′c): the two interconnection
    terms of subsystem i contribute (1/εᵢ₂ + 1/εᵢ₃)hᵢᵀhᵢ instead of 2hᵢᵀhᵢ.
    With εᵢ₂ = εᵢ₃ = 1 both agree.
    """
    w = np.array([1.0 / t.eps2 + 1.0 / t.eps3 for t in tunings])
    return float(np.sqrt(np.sum(w * system.alphas**2 * system.nus)))


def _inv_sqrt_spd(M: FloatArray) -> FloatArray:
    w, V = np.linalg.eigh(symmetrize(M))
    return np.asarray((V * w**-0.5) @ V.T, dtype=float)


def _rank_ratio(M: FloatArray) -> float:
    s = np.linalg.svd(M, compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def _hurwitz_check(name: str, i: int, M: FloatArray, what: str) -> ConditionCheck:
    a = spectral_abscissa(M)
    return ConditionCheck(name, i, a, 0.0, "<", f"max Re λ({what}) = {a:.6g} < 0")


def _pd_solution(
    A: FloatArray, R: FloatArray, Q: FloatArray, *, what: str
) -> tuple[FloatArray, str, float]:
    """A positive definite solution of (2.4), preferring the stabilizing one (Ch. 3 convention)."""
    errors = []
    for sol in ("stabilizing", "antistabilizing"):
        try:
            res = solve_are_details(A, R, Q, solution=sol)  # type: ignore[arg-type]
        except NumericalError as exc:
            errors.append(f"{sol}: {exc}")
            continue
        lam = float(np.min(np.linalg.eigvalsh(res.P)))
        if lam > 0:
            return res.P, sol, res.residual
        errors.append(f"{sol} solution not positive definite (λ_min = {lam:.3g})")
    raise NumericalError(f"{what} has no symmetric positive definite solution: " + "; ".join(errors))


def design_subsystem_are(
    i: int, sub: Subsystem, gamma: float, tuning: AreTuning, *, strict: bool = True
) -> tuple[SubsystemAreDesign | None, list[ConditionCheck]]:
    """Design Kᵢ, Lᵢ of subsystem i by (3.55)-(3.59) and check (3.64)/(3.71).

    Implements (3.55)/(3.55′)/(3.61), (3.56)/(3.62), (3.58)/(3.58′), (3.59)/(3.59′),
    the conditions (3.64)/(3.64′), (3.71)/(3.71′), Lemma 3.7 (Bᵢ invertible:
    (3.58) is a Lyapunov equation) and Lemma 3.8 (Cᵢ invertible: (3.74)).

    Returns
    -------
    (design, conditions)
        ``design`` is None when ``strict=False`` and a required condition
        failed before both equations could be solved.

    Raises
    ------
    AssumptionError
        Bᵢ without full column rank (Remark 3.6); with ``strict`` (default),
        any failing required condition, named with its numbers.
    NumericalError
        An equation has no positive definite solution.
    """
    j = i + 1  # thesis numbering in messages
    t = tuning.validated(i, sub)
    A, B, C = sub.A, sub.B, sub.C
    n = sub.n
    checks: list[ConditionCheck] = []

    def record(c: ConditionCheck) -> bool:
        checks.append(c)
        if strict and c.required:
            c.require()
        return c.satisfied or not c.required

    if sub.m > n or _rank_ratio(B) <= RANK_RTOL:
        raise AssumptionError(
            "Remark 3.6 (B_i full column rank)",
            f"subsystem {j}: B_{j} ({B.shape[0]}x{B.shape[1]}) must have full column rank for (3.55); "
            f"σ_min/σ_max = {_rank_ratio(B):.3g}; combine the dependent input columns",
            subsystem=j,
        )
    primed = t.primed
    k = t.eps1 + t.eps2  # (3.55'): K = -(k/2)(BᵀB)⁻¹BᵀP
    Ac = A if t.K_bar is None else A - B @ t.K_bar
    Ao = A if t.L_bar is None else A - t.L_bar @ C
    pre_c = "Remark 3.7 (A_i - B_i K_bar_i Hurwitz)" if t.K_bar is not None else "A3.2 (A_i Hurwitz)"
    pre_o = "Remark 3.7 (A_i - L_bar_i C_i Hurwitz)" if t.L_bar is not None else "A3.2 (A_i Hurwitz)"
    ok = record(_hurwitz_check(pre_c, j, Ac, f"A_{j} - B_{j} K_bar_{j}" if t.K_bar is not None else f"A_{j}"))
    BtB = B.T @ B
    Pi = B @ np.linalg.solve(BtB, B.T)
    q = gamma**2 + t.eta
    b_invertible = sub.m == n
    if b_invertible:
        # Lemma 3.7: I − Πᵢ = 0 and (3.58) is the Lyapunov equation AᵀP + PA + qI = 0.
        case_c = "Lemma 3.7 (B_i invertible: Lyapunov equation)"
    else:
        case_c = "(3.58')" if primed else "(3.58)"
        Nmat = np.sqrt(q * k) * _inv_sqrt_spd(BtB) @ B.T
        d = delta(Ac.T, Nmat)
        name = "(3.64')" if primed else "(3.64)"
        rhs = float(np.sqrt(q * k))
        ok = record(
            ConditionCheck(
                name, j, d, rhs, ">",
                f"δ(A_{j}ᵀ, √({q:.6g}·{k:.6g})(BᵀB)^(-1/2)Bᵀ) = {d:.6g} > √((γ²+η_{j})(ε1+ε2)) = {rhs:.6g}",
            )
        ) and ok
    if not ok:
        return None, checks
    if b_invertible:
        P = solve_lyapunov(Ac, q * np.eye(n))
        if float(np.min(np.linalg.eigvalsh(P))) <= 0:
            raise NumericalError(f"subsystem {j}: Lemma 3.7 Lyapunov solution is not positive definite")
        res_c = float(np.linalg.norm(Ac.T @ P + P @ Ac + q * np.eye(n))) / max(float(np.linalg.norm(P)), 1e-300)
    else:
        P, _sol, res_c = _pd_solution(Ac, k * (np.eye(n) - Pi), q * np.eye(n), what=f"{case_c} of subsystem {j}")
    K: FloatArray = np.asarray(-(k / 2.0) * np.linalg.solve(BtB, B.T @ P), dtype=float)
    if t.K_bar is not None:
        K = K - t.K_bar  # (3.61)
    # Q̃ᵢ₁ = (1/εᵢ₁) KᵢᵀBᵢᵀBᵢKᵢ: the cross term (3.51′a) with the full gain (incl. pre-feedback).
    Qt1 = symmetrize(K.T @ BtB @ K) / t.eps1
    Qt = symmetrize(Qt1 + t.eta_tilde * np.eye(n) - t.eps * (C.T @ C))
    lam_q1 = float(np.max(np.linalg.eigvalsh(Qt1)))
    if t.L_bar is not None or t.K_bar is not None:  # else Ao = Ac = A, checked above
        what_o = f"A_{j} - L_bar_{j} C_{j}" if t.L_bar is not None else f"A_{j}"
        ok = record(_hurwitz_check(pre_o, j, Ao, what_o)) and ok
    c_invertible = sub.p == n and _rank_ratio(C) > RANK_RTOL
    case_o = "(3.59')" if primed else "(3.59)"
    used_374 = False
    if c_invertible:
        lam_qt = float(np.max(np.linalg.eigvalsh(Qt)))
        c374 = ConditionCheck(
            "(3.74)", j, lam_qt, 0.0, "<",
            f"Lemma 3.8 (C_{j} invertible): λ_max(Q̃_{j}1 + η̃_{j}I − ε_{j}CᵀC) = {lam_qt:.6g} < 0",
            required=False,
        )
        checks.append(c374)
        if c374.satisfied:
            used_374 = True
            case_o = "Lemma 3.8 (C_i invertible, (3.74))"
    lhs = float(np.sqrt(t.eps3 * (lam_q1 + t.eta_tilde)))
    d_o = delta(Ao, np.sqrt(t.eps3 * t.eps) * C)
    name71 = "(3.71')" if primed else "(3.71)"
    c371 = ConditionCheck(
        name71, j, lhs, d_o, "<",
        f"√(ε3(λ_max(Q̃_{j}1) + η̃_{j})) = {lhs:.6g} < δ(A_{j}, √(ε3·ε_{j}) C_{j}) = {d_o:.6g}",
        required=not used_374,
    )
    ok = record(c371) and ok
    if not primed:
        d_printed = delta(Ao, C)
        lhs_p = float(np.sqrt(lam_q1 + t.eta_tilde))
        checks.append(
            ConditionCheck(
                "(3.71) as printed", j, lhs_p, d_printed, "<",
                f"√(λ_max(Q̃_{j}1) + η̃_{j}) = {lhs_p:.6g} < δ(A_{j}, C_{j}) = {d_printed:.6g} "
                "(printed form without √ε_i; reported for information)",
                required=False,
            )
        )
    lam_min_qt = float(np.min(np.linalg.eigvalsh(Qt)))
    checks.append(
        ConditionCheck(
            "Lemma 3.6 (Q̃_i > 0)", j, lam_min_qt, 0.0, ">",
            f"λ_min(Q̃_{j}) = {lam_min_qt:.6g} > 0 (the choice of η̃_{j}, ε_{j} in Lemma 3.6)",
            required=False,
        )
    )
    if not ok:
        return None, checks
    Pt, _sol_o, res_o = _pd_solution(Ao, t.eps3 * np.eye(n), Qt, what=f"{case_o} of subsystem {j}")
    L_nom: FloatArray = np.asarray(0.5 * t.eps * np.linalg.solve(Pt, C.T), dtype=float)
    L_used: FloatArray = t.amplification * L_nom
    if t.L_bar is not None:
        L_nom = L_nom + t.L_bar  # (3.62)
        L_used = L_used + t.L_bar
    design = SubsystemAreDesign(
        index=i, P=P, Pt=Pt, K=K, L=L_used, L_nominal=L_nom, Qt1=Qt1, Qt=Qt, Ac=Ac, Ao=Ao,
        conditions=tuple(checks), controller_case=case_c, observer_case=case_o, residuals=(res_c, res_o),
    )
    return design, checks


def _tunings(system: LargeScaleSystem, tunings: AreTuning | Sequence[AreTuning]) -> list[AreTuning]:
    if isinstance(tunings, AreTuning):
        return [tunings] * system.N
    tl = list(tunings)
    if len(tl) != system.N:
        raise ValidationError(f"need one AreTuning per subsystem ({system.N}), got {len(tl)}")
    return tl


def design_are(system: LargeScaleSystem, tunings: AreTuning | Sequence[AreTuning]) -> AreDesign:
    """Decentralized controller/observer (3.43)/(3.44) by the ARE route (§3.3, Theorem 3.2).

    γ by (3.53) (or its Remark 3.13 form), then :func:`design_subsystem_are`
    for each subsystem; O(N) work.

    Raises
    ------
    AssumptionError
        The first failing required condition ((3.64), (3.71), Hurwitz, Remark 3.6), with numbers.
    NumericalError
        An equation has no positive definite solution.
    """
    tl = _tunings(system, tunings)
    tl = [t.validated(i, s) for i, (t, s) in enumerate(zip(tl, system.subsystems, strict=True))]
    gamma = gamma_are(system, tl)
    designs = []
    conds: list[ConditionCheck] = []
    for i, (sub, t) in enumerate(zip(system.subsystems, tl, strict=True)):
        d, c = design_subsystem_are(i, sub, gamma, t, strict=True)
        assert d is not None  # strict mode raises instead
        designs.append(d)
        conds.extend(c)
    return AreDesign(gamma=gamma, subsystems=tuple(designs), primed=any(t.primed for t in tl), conditions=tuple(conds))


def are_conditions(
    system: LargeScaleSystem, tunings: AreTuning | Sequence[AreTuning]
) -> tuple[bool, list[ConditionCheck]]:
    """Evaluate the ARE route's conditions without raising on a failing one.

    Returns ``(all required conditions hold, conditions)``; Remark 3.6 and
    numerical failures still raise.
    """
    tl = _tunings(system, tunings)
    gamma = gamma_are(system, [t.validated(i, s) for i, (t, s) in enumerate(zip(tl, system.subsystems, strict=True))])
    conds: list[ConditionCheck] = []
    ok = True
    for i, (sub, t) in enumerate(zip(system.subsystems, tl, strict=True)):
        d, c = design_subsystem_are(i, sub, gamma, t, strict=False)
        conds.extend(c)
        ok = ok and d is not None and all(x.satisfied for x in c if x.required)
    return ok, conds


def largest_alpha_are(
    system: LargeScaleSystem,
    tunings: AreTuning | Sequence[AreTuning],
    *,
    alpha_max: float = 100.0,
    rtol: float = 1e-4,
) -> float:
    """Largest uniform α (all αᵢ = α) for which the ARE route's conditions hold.

    Bisection on α: γ of (3.53) grows with α, (3.64) and (3.71) tighten.
    Returns 0.0 if they fail for every α > 0 tried (down to ``alpha_max·1e-9``).
    """

    def holds(a: float) -> bool:
        try:
            ok, _ = are_conditions(system.with_alphas(a), tunings)
        except NumericalError:
            return False
        return ok

    hi = alpha_max
    if holds(hi):
        return hi
    lo = 0.1 * hi
    while not holds(lo):  # decade search for a point where the conditions hold
        hi, lo = lo, 0.1 * lo
        if lo < alpha_max * 1e-9:
            return 0.0
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if holds(mid):
            lo = mid
        else:
            hi = mid
    return lo


def prefeedback_gains(
    sub: Subsystem, controller_poles: Sequence[complex], observer_poles: Sequence[complex]
) -> tuple[FloatArray, FloatArray]:
    """Pre-feedback gains K̄ᵢ, L̄ᵢ of Remark 3.7 by pole placement (python-control ``place``).

    Returns K̄ᵢ with eig(Aᵢ − BᵢK̄ᵢ) = ``controller_poles`` and L̄ᵢ with
    eig(Aᵢ − L̄ᵢCᵢ) = ``observer_poles``.

    Raises
    ------
    ValidationError
        Wrong number of poles, poles not in the open left half plane, or a
        placement python-control refuses (e.g. a pole repeated more than rank B times).
    """
    import control

    for name, poles in (("controller_poles", controller_poles), ("observer_poles", observer_poles)):
        p = np.asarray(poles, dtype=complex)
        if p.shape != (sub.n,):
            raise ValidationError(f"{name} must list {sub.n} poles, got {p.size}")
        if np.any(p.real >= 0):
            raise ValidationError(f"Remark 3.7 needs Hurwitz pre-feedback: {name} {p.tolist()} has Re >= 0")
    try:
        Kb = np.asarray(control.place(sub.A, sub.B, list(controller_poles)), dtype=float)
        Lb = np.asarray(control.place(sub.A.T, sub.C.T, list(observer_poles)), dtype=float).T
    except ValueError as exc:
        raise ValidationError(f"pre-feedback pole placement failed: {exc}") from exc
    return Kb, Lb
