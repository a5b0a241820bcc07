"""Chapter 2: observer, full-state and output feedback design for Lipschitz systems.

System (2.1): ẋ = Ax + Bu + Φ(x, u), y = Cx with ||Φ(x₁,u) − Φ(x₂,u)|| ≤ γ||x₁ − x₂||.

* Full-state feedback (Sec. 2.2): u = −K x/||B||² (2.6), K = ½BᵀP_c (2.13),
  P_c from the ARE (2.14); sufficient condition (2.16)/(2.22).
* Observer (Sec. 2.3): (2.25) with L = ½P_o⁻¹Cᵀ (2.30), P_o from (2.33);
  condition (2.35)/(2.36).
* Output feedback (Sec. 2.4): u = −K x̂/||B||² (2.37) — separation (Thm. 2.4).
* The procedure of Sec. 2.5 with a preliminary pole placement (python-control
  ``place``) and a similarity transformation, giving the gains for the
  original system (2.51), (2.58).

The AREs (2.14), (2.33) have two positive definite solutions when A is
Hurwitz (see :func:`~lipschitz_ctl.design.riccati.solve_are_details`); the
thesis's Example 2.1 prints the anti-stabilizing one, which is the default
here. Both satisfy the Lyapunov argument of Theorems 2.1/2.3 (only P > 0 and
the ARE are used), so either gives a valid design.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import AssumptionError, ValidationError
from ..validation import as_matrix, as_square, positive, spectral_abscissa
from .delta import delta
from .riccati import Solution, solve_are_details

FloatArray = NDArray[np.float64]


# ----------------------------------------------------------------------------- checks


def check_hurwitz(name: str, A: FloatArray, *, what: str = "A2.4 (A Hurwitz)", rtol: float = 1e-9) -> None:
    """Raise :class:`AssumptionError` naming ``what`` unless ``A`` is Hurwitz.

    An eigenvalue with real part above ``-rtol·max(1, ||A||₂)`` counts as not
    stable (a rigid-body mode computed as −1e-16 is still a zero eigenvalue).
    """
    a = spectral_abscissa(A)
    if a >= -rtol * max(1.0, float(np.linalg.norm(A, 2))):
        raise AssumptionError(
            what,
            f"{name} has an eigenvalue with real part {a:.3g} (not < 0 within {rtol:.0e}·||{name}||); "
            "use a preliminary pole placement (Sec. 2.5: pass poles=...) to make it Hurwitz",
            spectral_abscissa=a,
        )


def _rank_tol(M: FloatArray) -> float:
    s = np.linalg.svd(M, compute_uv=False)
    return float(s[0]) * max(M.shape) * np.finfo(float).eps * 1e3


def check_controllable(A: FloatArray, B: FloatArray) -> None:
    """A2.3: raise unless (A, B) is controllable (rank of python-control's ``ctrb``)."""
    import control  # lazily: python-control pulls in scipy.signal and matplotlib (~1 s of imports)

    W = np.asarray(control.ctrb(A, B))
    r = int(np.linalg.matrix_rank(W, tol=_rank_tol(W)))
    if r < A.shape[0]:
        raise AssumptionError(
            "A2.3 ((A, B) controllable)",
            f"controllability matrix has rank {r} < n = {A.shape[0]}",
            rank=r,
        )


def check_observable(A: FloatArray, C: FloatArray) -> None:
    """A2.5: raise unless (C, A) is observable (rank of python-control's ``obsv``)."""
    import control  # lazily: python-control pulls in scipy.signal and matplotlib (~1 s of imports)

    W = np.asarray(control.obsv(A, C))
    r = int(np.linalg.matrix_rank(W, tol=_rank_tol(W)))
    if r < A.shape[0]:
        raise AssumptionError(
            "A2.5 ((C, A) observable)",
            f"observability matrix has rank {r} < n = {A.shape[0]}",
            rank=r,
        )


def require_delta_condition(condition: str, lhs_text: str, lhs: float, rhs_text: str, d: float) -> float:
    """Check ``lhs < δ²`` (the form of (2.16), (2.35), (2.48), (2.56)); return the margin δ² − lhs.

    Raises
    ------
    AssumptionError
        Naming ``condition`` with both sides and δ.
    """
    margin = d**2 - lhs
    if margin <= 0:
        raise AssumptionError(
            condition,
            f"{lhs_text} = {lhs:.6g} is not < {rhs_text} = {d**2:.6g} (δ = {d:.6g})",
            lhs=lhs,
            rhs=d**2,
            delta=d,
        )
    return margin


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class ObserverDesign:
    """Observer gains of Sec. 2.3 / 2.5.1 for the (transformed) system.

    Attributes
    ----------
    P
        P_o, solution of (2.33)/(2.49).
    L_prime
        L′ = ½P_o⁻¹C′ᵀ (2.30).
    gain_factor
        (γ′² + ε_o)/||C′||², the scalar in front of L′ in (2.25)/(2.47).
    delta
        δ(A′, √(γ′²+ε_o)/||C′|| C′).
    margin
        δ² − (γ′² + η_o): > 0 is condition (2.48)/(2.35).
    residual
        Relative ARE residual.
    """

    P: FloatArray
    L_prime: FloatArray
    gain_factor: float
    delta: float
    margin: float
    residual: float
    gamma: float
    eps: float
    eta: float


@dataclass(frozen=True)
class StateFeedbackDesign:
    """Controller gains of Sec. 2.2 / 2.5.2 for the (transformed) system.

    Attributes
    ----------
    P
        P_c, solution of (2.14)/(2.57).
    K_prime
        K′ = ½B′ᵀP_c (2.13); the control is u = −K′x′/||B′||² (2.6).
    delta
        δ(A′ᵀ, √(γ′²+η_c)/||B′|| B′ᵀ).
    margin
        δ² − (γ′² + η_c): > 0 is condition (2.56)/(2.16).
    """

    P: FloatArray
    K_prime: FloatArray
    delta: float
    margin: float
    residual: float
    gamma: float
    eta: float


# ----------------------------------------------------------------------------- core designs


def design_observer(
    A: object,
    C: object,
    gamma: float,
    *,
    eps: float,
    eta: float,
    solution: Solution = "antistabilizing",
) -> ObserverDesign:
    """Observer (2.25) for Hurwitz A: solve (2.33) and L = ½P_o⁻¹Cᵀ (2.30).

    Checks A2.4 (A Hurwitz), A2.5 (observable), ε_o ≥ −γ² and
    η_o > max(ε_o, 0) (after (2.25) and (2.31)), and condition (2.35)/(2.48)
    γ² + η_o < δ²(A, √(γ²+ε_o)/||C|| C).

    Raises
    ------
    AssumptionError
        The violated condition, with its numbers.
    """
    Am = as_square("A", A)
    Cm = as_matrix("C", C, cols=Am.shape[0])
    g = positive("gamma", gamma, allow_zero=True)
    if eps < -(g**2):
        raise AssumptionError("ε_o >= −γ² (2.25)", f"ε_o = {eps:.6g} < −γ² = {-(g**2):.6g}", eps=eps)
    if eta <= max(eps, 0.0):
        raise AssumptionError("η_o > max(ε_o, 0) (2.31)", f"η_o = {eta:.6g}, ε_o = {eps:.6g}", eta=eta, eps=eps)
    check_hurwitz("A", Am)
    check_observable(Am, Cm)
    nC = float(np.linalg.norm(Cm, 2))
    d = delta(Am, np.sqrt(g**2 + eps) / nC * Cm)
    margin = require_delta_condition("(2.48)", "γ′² + η_o", g**2 + eta, "δ²(A′, √(γ′²+ε_o)/||C′|| C′)", d)
    n = Am.shape[0]
    Q = (g**2 + eta) * np.eye(n) - (g**2 + eps) / nC**2 * (Cm.T @ Cm)
    sol = solve_are_details(Am, np.eye(n), Q, solution=solution)
    L_prime = np.asarray(0.5 * np.linalg.solve(sol.P, Cm.T), dtype=float)
    return ObserverDesign(
        P=sol.P,
        L_prime=L_prime,
        gain_factor=(g**2 + eps) / nC**2,
        delta=d,
        margin=margin,
        residual=sol.residual,
        gamma=g,
        eps=eps,
        eta=eta,
    )


def design_state_feedback(
    A: object, B: object, gamma: float, *, eta: float, solution: Solution = "antistabilizing"
) -> StateFeedbackDesign:
    """Full-state feedback (2.6) for Hurwitz A: solve (2.14) and K = ½BᵀP_c (2.13).

    Checks A2.4, A2.3, η_c > 0 and condition (2.16)/(2.56)
    γ² + η_c < δ²(Aᵀ, √(γ²+η_c)/||B|| Bᵀ).

    Raises
    ------
    AssumptionError
        The violated condition, with its numbers.
    """
    Am = as_square("A", A)
    Bm = as_matrix("B", B, rows=Am.shape[0])
    g = positive("gamma", gamma, allow_zero=True)
    if eta <= 0:
        raise AssumptionError("η_c > 0 (2.10)", f"η_c = {eta:.6g}", eta=eta)
    check_hurwitz("A", Am)
    check_controllable(Am, Bm)
    nB = float(np.linalg.norm(Bm, 2))
    d = delta(Am.T, np.sqrt(g**2 + eta) / nB * Bm.T)
    margin = require_delta_condition("(2.56)", "γ′² + η_c", g**2 + eta, "δ²(A′ᵀ, √(γ′²+η_c)/||B′|| B′ᵀ)", d)
    n = Am.shape[0]
    R = np.eye(n) - (Bm @ Bm.T) / nB**2
    sol = solve_are_details(Am, R, (g**2 + eta) * np.eye(n), solution=solution)
    return StateFeedbackDesign(
        P=sol.P,
        K_prime=0.5 * Bm.T @ sol.P,
        delta=d,
        margin=margin,
        residual=sol.residual,
        gamma=g,
        eta=eta,
    )


# ----------------------------------------------------------------------------- Sec. 2.5 procedure


@dataclass(frozen=True)
class ObserverProcedure:
    """Result of Sec. 2.5.1: preliminary gain L₁, transformed design, and L (2.51)."""

    L1: FloatArray
    T: FloatArray
    A_prime: FloatArray
    C_prime: FloatArray
    design: ObserverDesign
    L: FloatArray
    placed_poles: NDArray[np.complex128]


@dataclass(frozen=True)
class ControllerProcedure:
    """Result of Sec. 2.5.2: preliminary gain K₁, transformed design, and K (2.58)."""

    K1: FloatArray
    T: FloatArray
    A_prime: FloatArray
    B_prime: FloatArray
    design: StateFeedbackDesign
    K: FloatArray
    placed_poles: NDArray[np.complex128]


def _transform(T: object | None, n: int) -> FloatArray:
    if T is None:
        return np.eye(n)
    Tm = as_square("T", T, n=n)
    if np.linalg.cond(Tm) > 1e12:
        raise ValidationError(f"similarity transformation T is singular (cond = {np.linalg.cond(Tm):.3g})")
    return Tm


def _check_poles(poles: Sequence[complex], n: int) -> NDArray[np.complex128]:
    p = np.asarray(poles, dtype=complex)
    if p.shape != (n,):
        raise ValidationError(f"need {n} poles, got {p.size}")
    if np.any(p.real >= 0):
        raise ValidationError(f"poles must be in the open left half plane, got {p.tolist()}")
    return p


def _preliminary_gain(
    name: str,
    gain: object | None,
    poles: Sequence[complex] | None,
    shape: tuple[int, int],
    what: str,
    *,
    n: int,
    check: Callable[[], None],
    place: Callable[[NDArray[np.complex128]], FloatArray],
) -> FloatArray:
    """The pre-feedback gain of Sec. 2.5 step 1: given, placed at ``poles``, or zero.

    Zero (neither given) means no pre-feedback, so A itself must be Hurwitz
    (A2.4, checked by the design that follows). ``check`` runs the
    controllability/observability assumption before placing.
    """
    if poles is not None and gain is not None:
        raise ValidationError(f"give at most one of poles= or {name}= for the preliminary {what} gain")
    if gain is not None:
        return as_matrix(name, gain, rows=shape[0], cols=shape[1])
    if poles is None:
        return np.zeros(shape)
    check()
    return place(_check_poles(poles, n))


def observer_procedure(
    A: object,
    C: object,
    gamma_prime: float,
    *,
    eps: float,
    eta: float,
    poles: Sequence[complex] | None = None,
    L1: object | None = None,
    T: object | None = None,
    solution: Solution = "antistabilizing",
) -> ObserverProcedure:
    """Sec. 2.5.1: pole placement (2.44), similarity transform (2.45), (2.48)/(2.49), L (2.51).

    Parameters
    ----------
    A, C
        The original system (2.1); A need not be Hurwitz.
    gamma_prime
        Lipschitz constant γ′ of T⁻¹Φ(Tx) (2.46).
    eps, eta
        ε_o and η_o.
    poles
        Poles of A − L₁C; L₁ from python-control's ``place`` (pole placement
        with several outputs is not unique: pass ``L1`` to use a given gain).
    L1
        Preliminary gain instead of ``poles`` (e.g. the printed one).
    T
        T_o of x = T_o x′ (identity if omitted).
    """
    import control  # lazily: python-control pulls in scipy.signal and matplotlib (~1 s of imports)

    Am = as_square("A", A)
    n = Am.shape[0]
    Cm = as_matrix("C", C, cols=n)
    L1m = _preliminary_gain(
        "L1", L1, poles, (n, Cm.shape[0]), "observer", n=n,
        check=lambda: check_observable(Am, Cm),
        place=lambda p: np.asarray(control.place(Am.T, Cm.T, p)).T,  # dual of (2.52)
    )
    Tm = _transform(T, n)
    Ti = np.linalg.inv(Tm)
    A_cl = Am - L1m @ Cm
    Ap = Ti @ A_cl @ Tm
    Cp = Cm @ Tm
    des = design_observer(Ap, Cp, gamma_prime, eps=eps, eta=eta, solution=solution)
    L = L1m + des.gain_factor * (Tm @ des.L_prime)
    return ObserverProcedure(
        L1=L1m, T=Tm, A_prime=Ap, C_prime=Cp, design=des, L=L,
        placed_poles=np.asarray(np.linalg.eigvals(A_cl), dtype=complex),
    )


def controller_procedure(
    A: object,
    B: object,
    gamma_prime: float,
    *,
    eta: float,
    poles: Sequence[complex] | None = None,
    K1: object | None = None,
    T: object | None = None,
    solution: Solution = "antistabilizing",
) -> ControllerProcedure:
    """Sec. 2.5.2: pole placement (2.52), transform (2.53), (2.56)/(2.57), K (2.58).

    The resulting control for the original system is u = −Kx (or −Kx̂, (2.37)).
    """
    import control  # lazily: python-control pulls in scipy.signal and matplotlib (~1 s of imports)

    Am = as_square("A", A)
    n = Am.shape[0]
    Bm = as_matrix("B", B, rows=n)
    K1m = _preliminary_gain(
        "K1", K1, poles, (Bm.shape[1], n), "control", n=n,
        check=lambda: check_controllable(Am, Bm),
        place=lambda p: np.asarray(control.place(Am, Bm, p)),
    )
    Tm = _transform(T, n)
    Ti = np.linalg.inv(Tm)
    A_cl = Am - Bm @ K1m
    Ap = Ti @ A_cl @ Tm
    Bp = Ti @ Bm
    des = design_state_feedback(Ap, Bp, gamma_prime, eta=eta, solution=solution)
    nBp = float(np.linalg.norm(Bp, 2))
    K = K1m + (des.K_prime @ Ti) / nBp**2
    return ControllerProcedure(
        K1=K1m, T=Tm, A_prime=Ap, B_prime=Bp, design=des, K=K,
        placed_poles=np.asarray(np.linalg.eigvals(A_cl), dtype=complex),
    )


def separation_constant(controller: StateFeedbackDesign, observer: ObserverDesign) -> float:
    """ζ = η_c η_o / ζ_c² with ζ_c = ||P_c||² (2.40)–(2.43), the weight in W = ζV_c + V_o (2.41)."""
    zc = float(np.linalg.norm(controller.P, 2)) ** 2
    return controller.eta * observer.eta / zc**2
