"""LMI syntheses of observer and state-feedback gains for ẋ = Ax + Bu + sΦ(x), y = Cx.

Observer (x̂' = Ax̂ + Bu + sΦ(x̂) + L(y − Cx̂), (2.50)); V = eᵀPe, Y = PL:

* lipschitz (Rajamani 1998, IEEE TAC 43:397, Thm. 1 in LMI form):
  [[He(PA − YC) + 2αP + τs²ℓ²I, P], [P, −τI]] ≺ 0;
* structured (Zemouche & Boutayeb 2013, Automatica 49:585; Phanomchoeng &
  Rajamani 2010, ACC — DMVT / bounded Jacobian, LPV vertex form):
  He(P(A + sH_v) − YC) + 2αP ≺ 0 at every vertex H_v of the Jacobian box;
* one-sided (Abbaszadeh & Marquez 2010, Automatica 46:1227, Thm. 1):
  [[He(PA − YC) + 2αP + (ε₁ρ + ε₂β)I, P + ½(ψε₂ − ε₁)I], [·, −ε₂I]] ≺ 0.

State feedback u = −Kx; X = P⁻¹, W = KX:

* lipschitz: [[He(AX − BW) + 2αX + aI, sℓX], [sℓX, −aI]] ≺ 0 (τ = 1/a);
* structured: He((A + sH_v)X − BW) + 2αX ≺ 0 at every vertex;
* one-sided: for a fixed ratio r = ε₁/ε₂ ≥ 0 (line search),
  [[He(AX − BW) + (2α + ψ − r)X + aI, √κ_r X], [·, −aI]] ≺ 0 with
  κ_r = rρ + β + (ψ − r)²/4, ε₂ = 1/a, ε₁ = r/a (the congruence diag(X, I)
  of the observer-type inequality with A − BK; derived here, the scalar
  search replaces the bilinear term).

Normalization P ⪰ I (observer) / X ⪰ I (feedback); the gain bound ‖L‖ ≤ κ
is imposed as [[κ²I, Yᵀ], [Y, P]] ⪰ 0 (then LᵀPL ⪯ κ²I and P ⪰ I give
LᵀL ⪯ κ²I), ‖K‖ ≤ κ as [[κ²I, W], [Wᵀ, X]] ⪰ 0 (KXKᵀ ⪯ κ²I, X ⪰ I) — both
convex and far less conservative than ‖Y‖ ≤ κ. Every result is re-checked by
eigenvalues in the P-form at the returned (gain, P, multipliers), solver-free
(:func:`check_design`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from ...errors import InfeasibleError, ValidationError
from ..decentralized.sdp import solve, sym
from .loops import observer_loop, state_feedback_loop
from .nonlinearity import Method, NonlinearityBounds
from .qc import EIG_RTOL, PROBE_SOLVERS, channel, recheck

FloatArray = NDArray[np.float64]
SynthesisProblem = Literal["observer", "state-feedback"]

#: Ratios r = ε₁/(sε₂) tried by the one-sided state-feedback line search.
OSL_RATIOS: tuple[float, ...] = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0)


def _he(M: Any) -> Any:
    return M + M.T


@dataclass(frozen=True)
class DesignCheck:
    """Solver-independent check of a design: eigenvalues of the LMI matrices at the given point."""

    certified: bool
    max_eig: float
    min_eig_P: float
    gain_norm: float
    gain_bound: float | None

    @property
    def within_bound(self) -> bool:
        return self.gain_bound is None or self.gain_norm <= self.gain_bound * (1 + 1e-7)


@dataclass(frozen=True)
class Synthesis:
    """One LMI design: gain, Lyapunov matrix (P-form), multipliers, solver status and its re-check.

    Attributes
    ----------
    gain
        L (observer, n×p) or K (state feedback, m×n, u = −Kx).
    P
        V = zᵀPz of the certificate (P = X⁻¹ for state feedback).
    multipliers
        S-procedure multipliers in the order of the channel's forms (empty for vertex form).
    gamma
        Scale s of Φ at which it was designed.
    """

    problem: SynthesisProblem
    method: Method
    gamma: float
    gain: FloatArray
    P: FloatArray
    multipliers: tuple[float, ...]
    alpha: float
    status: str
    solver: str
    check: DesignCheck

    def as_dict(self) -> dict[str, Any]:
        return {
            "problem": self.problem,
            "method": self.method,
            "gamma": self.gamma,
            "gain_norm": self.check.gain_norm,
            "gain_bound": self.check.gain_bound,
            "certified": self.check.certified,
            "max_eig": self.check.max_eig,
            "status": self.status,
            "gain": self.gain,
        }


def check_design(
    problem: SynthesisProblem,
    method: Method,
    A: FloatArray,
    B: FloatArray,
    C: FloatArray,
    bounds: NonlinearityBounds,
    gamma: float,
    gain: FloatArray,
    P: FloatArray,
    multipliers: Sequence[float] = (),
    *,
    alpha: float = 0.0,
    gain_bound: float | None = None,
) -> DesignCheck:
    """Re-check a design by eigenvalues of its LMI at (gain, P, multipliers) — no solver involved.

    Structured: λ_max over vertices of He(P(A_cl + sH_v)) + 2αP; the others:
    the S-procedure matrix of :func:`~.qc.loop_matrix`. ``certified`` also
    needs P ≻ 0 and the gain within ``gain_bound``.
    """
    gain = np.asarray(gain, dtype=float)
    gnorm = float(np.linalg.norm(gain, 2))
    Acl = A - gain @ C if problem == "observer" else A - B @ gain
    if method == "structured":
        mats = [_he(P @ (Acl + H)) + 2 * alpha * P for H in bounds.vertices(gamma)]
        lam = max(float(np.max(np.linalg.eigvalsh(0.5 * (M + M.T)))) for M in mats)
        scale = max(float(np.linalg.norm(M, 2)) for M in mats)
        pmin = float(np.min(np.linalg.eigvalsh(P)))
        ok = lam < -EIG_RTOL * max(1.0, scale) and pmin > 0
    else:
        ch = channel(bounds, method, gamma)
        if problem == "observer":
            loop = observer_loop(A, C, gain, ch)
        else:
            loop = state_feedback_loop(A, B, gain, ch)
        ok, lam, pmin = recheck(loop, P, multipliers, 0.0, alpha)
    chk = DesignCheck(bool(ok), lam, pmin, gnorm, gain_bound)
    return DesignCheck(chk.certified and chk.within_bound, lam, pmin, gnorm, gain_bound)


class Synthesizer:
    """A compiled LMI synthesis (cvxpy, parameter s) for one problem and method, re-solved per γ.

    Parameters
    ----------
    problem
        ``"observer"`` or ``"state-feedback"``.
    method
        ``"lipschitz"``, ``"structured"`` or ``"one-sided"``.
    A, B, C
        The linear part.
    bounds
        Unit-scale bounds on Φ.
    gain_bound
        κ with ‖L‖ ≤ κ (observer) or ‖K‖ ≤ κ (feedback); ``None`` for unbounded gains.
    alpha
        Required decay rate α ≥ 0 of V (V̇ ≤ −2αV).
    margin
        Strictness: every LMI ⪯ −margin·I.
    """

    def __init__(
        self,
        problem: SynthesisProblem,
        method: Method,
        A: FloatArray,
        B: FloatArray,
        C: FloatArray,
        bounds: NonlinearityBounds,
        *,
        gain_bound: float | None = None,
        alpha: float = 0.0,
        margin: float = 1e-6,
        solvers: Sequence[str] = PROBE_SOLVERS,
    ) -> None:
        if problem not in ("observer", "state-feedback"):
            raise ValidationError(f"problem must be 'observer' or 'state-feedback', got {problem!r}")
        if method == "structured" and not bounds.has_jacobian:
            raise ValidationError("the structured method needs per-entry Jacobian bounds (none were given)")
        if gain_bound is not None and not (gain_bound > 0 and np.isfinite(gain_bound)):
            raise ValidationError(f"gain_bound must be a positive number, got {gain_bound}")
        if alpha < 0:
            raise ValidationError(f"decay rate alpha must be >= 0, got {alpha}")
        self.problem, self.method = problem, method
        self.A, self.B, self.C, self.bounds = A, B, C, bounds
        self.gain_bound, self.alpha, self.margin, self.solvers = gain_bound, alpha, margin, solvers
        self.s = cp.Parameter(nonneg=True, name="s")
        self.s2 = cp.Parameter(nonneg=True, name="s2")
        self.k = cp.Parameter(nonneg=True, name="sqrt_kappa_r")  # one-sided feedback: √κ_r
        self.shift = cp.Parameter(name="shift")  # one-sided feedback: ψ − r
        self._build()

    # ------------------------------------------------------------------ problem

    def _build(self) -> None:
        A, B, C, n = self.A, self.B, self.C, self.A.shape[0]
        m, I = self.margin, np.eye(n)
        b = self.bounds
        V = cp.Variable((n, n), symmetric=True, name="P" if self.problem == "observer" else "X")
        if self.problem == "observer":
            G = cp.Variable((n, C.shape[0]), name="Y")
            lin = V @ A - G @ C
        else:
            G = cp.Variable((B.shape[1], n), name="W")
            lin = A @ V - B @ G
        cons: list[Any] = [V >> I]
        if self.gain_bound is not None:
            kb2 = self.gain_bound**2
            if self.problem == "observer":
                cons.append(cp.bmat([[kb2 * np.eye(C.shape[0]), G.T], [G, V]]) >> 0)
            else:
                cons.append(cp.bmat([[kb2 * np.eye(B.shape[1]), G], [G.T, V]]) >> 0)
        mult: list[cp.Variable] = []
        if self.method == "structured":
            for H in b.vertices(1.0):
                HV = V @ H if self.problem == "observer" else H @ V
                cons.append(sym(_he(lin) + self.s * _he(HV) + 2 * self.alpha * V) << -m * I)
        elif self.method == "lipschitz":
            ell = b.lipschitz_constant()
            t = cp.Variable(nonneg=True, name="tau")
            mult.append(t)
            if self.problem == "observer":
                M = cp.bmat([[_he(lin) + 2 * self.alpha * V + (ell**2) * (self.s2 * t) * I, V], [V, -t * I]])
            else:
                M = cp.bmat([[_he(lin) + 2 * self.alpha * V + t * I, ell * self.s * V],
                             [ell * self.s * V, -t * I]])
            cons.append(sym(M) << -m * np.eye(2 * n))
        else:  # one-sided
            rho = b.one_sided_constant()
            beta, psi = b.qib()
            if self.problem == "observer":
                e1, e2 = cp.Variable(nonneg=True, name="eps1"), cp.Variable(nonneg=True, name="eps2")
                mult += [e1, e2]
                corner = V + 0.5 * (psi * self.s * e2 - e1) * I
                M = cp.bmat([[_he(lin) + 2 * self.alpha * V + (rho * self.s * e1 + beta * self.s2 * e2) * I, corner],
                             [corner.T, -e2 * I]])
            else:
                a = cp.Variable(nonneg=True, name="a")
                mult.append(a)
                M = cp.bmat([[_he(lin) + 2 * self.alpha * V + self.shift * V + a * I, self.k * V],
                             [self.k * V, -a * I]])
            cons.append(sym(M) << -m * np.eye(2 * n))
        self._V, self._G, self._mult = V, G, mult
        self._prob = cp.Problem(cp.Minimize(0), cons)

    def _set(self, s: float, ratio: float = 0.0) -> None:
        self.s.value, self.s2.value = s, s * s
        if self.method == "one-sided" and self.problem == "state-feedback":
            rho = self.bounds.one_sided_constant()
            beta, psi = self.bounds.qib()
            r = ratio * s
            kr = r * s * rho + s * s * beta + (s * psi - r) ** 2 / 4.0
            self.k.value = float(np.sqrt(max(kr, 0.0)))
            self.shift.value = s * psi - r
        else:
            self.k.value, self.shift.value = 0.0, 0.0

    def solve(self, gamma: float) -> Synthesis | None:
        """Design at scale s = γ; ``None`` if not certified (infeasible or failing the re-check)."""
        ratios = OSL_RATIOS if (self.method == "one-sided" and self.problem == "state-feedback") else (0.0,)
        for ratio in ratios:
            self._set(float(gamma), ratio)
            try:
                info = solve(self._prob, what=f"{self.method} {self.problem} LMI", solvers=self.solvers)
            except InfeasibleError:
                continue
            out = self._result(float(gamma), ratio, info.status, info.solver)
            if out.check.certified:
                return out
        return None

    def _result(self, s: float, ratio: float, status: str, solver: str) -> Synthesis:
        V = np.asarray(self._V.value, dtype=float)
        V = 0.5 * (V + V.T)
        G = np.asarray(self._G.value, dtype=float)
        mult = [max(float(np.asarray(v.value)), 0.0) for v in self._mult]
        if self.problem == "observer":
            P, gain = V, np.linalg.solve(V, G)
        else:
            P = np.linalg.inv(V)
            P = 0.5 * (P + P.T)
            gain = G @ P
            if self.method == "lipschitz":
                mult = [1.0 / mult[0] if mult[0] > 0 else float("inf")]
            elif self.method == "one-sided":
                a = mult[0]
                mult = [ratio * s / a, 1.0 / a] if a > 0 else [float("inf"), float("inf")]
        chk = check_design(self.problem, self.method, self.A, self.B, self.C, self.bounds, s, gain, P, mult,
                           alpha=self.alpha, gain_bound=self.gain_bound)
        return Synthesis(self.problem, self.method, s, gain, P, tuple(mult), self.alpha, status, solver, chk)


def synthesize(
    problem: SynthesisProblem,
    method: Method,
    A: FloatArray,
    B: FloatArray,
    C: FloatArray,
    bounds: NonlinearityBounds,
    gamma: float,
    **options: Any,
) -> Synthesis:
    """Design at one γ; see :class:`Synthesizer` for the options.

    Raises
    ------
    InfeasibleError
        If the LMI is infeasible at γ or its solution fails the eigenvalue re-check.
    """
    out = Synthesizer(problem, method, A, B, C, bounds, **options).solve(gamma)
    if out is None:
        raise InfeasibleError(f"{method} {problem} LMI not certified at gamma = {gamma:.6g}", status="infeasible")
    return out
