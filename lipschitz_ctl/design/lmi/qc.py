"""Loops with nonlinear channels described by quadratic constraints, and their certificates.

A loop is ż = D ξ (continuous) or z⁺ = D ξ (discrete) with
ξ = [z; w; p₁; …; p_m]: the Lyapunov state z, an exogenous input w (for an
input-to-state certificate) and channel outputs pⱼ. Each pⱼ comes with
quadratic forms ξᵀFₖξ ≥ 0 that every admissible ξ satisfies (the channel's
sector / Lipschitz / one-sided / remainder bound). With V = zᵀPz the
S-procedure gives the certificate

    continuous:  He(E_zᵀ P D) + 2α E_zᵀPE_z − σE_wᵀE_w + Σ τₖFₖ ≺ 0,
    discrete:    DᵀPD − λ²E_zᵀPE_z − σE_wᵀE_w + Σ τₖFₖ ≺ 0,          P ≻ 0, τ ≥ 0,

so that V̇ ≤ −2αV + σ‖w‖² (resp. V⁺ ≤ λ²V + σ‖w‖²) along every admissible
trajectory — exponential stability for w = 0, input-to-state stability
otherwise (Boyd, El Ghaoui, Feron & Balakrishnan 1994, Ch. 5 and 8). For
fixed gains the condition is an LMI in (P, τ, σ); :func:`certify_loop` solves
it and :func:`loop_matrix` re-evaluates it with numpy at the solver's point,
which is what decides ``certified``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from ...errors import InfeasibleError, ValidationError
from ..decentralized.sdp import SolveInfo, solve, sym
from .nonlinearity import Method, NonlinearityBounds

FloatArray = NDArray[np.float64]
Kind = Literal["continuous", "discrete"]

#: Solvers for probes: Clarabel only. SCS's fallback costs seconds per probe on the near-boundary
#: problems a bisection makes; a probe that fails only costs a bisection step, and the certificate
#: is the eigenvalue re-check at the returned point either way.
PROBE_SOLVERS: tuple[str, ...] = ("CLARABEL",)

#: A computed λ_max must be below −EIG_RTOL·‖M‖ to count as negative (eigenvalue rounding).
EIG_RTOL = 1e-13


# ----------------------------------------------------------------------------- channels


@dataclass(frozen=True)
class Channel:
    """One nonlinear channel: Φ-increment = G p, constraints on [q; p] (q = state increment).

    Attributes
    ----------
    G
        n×r: how the channel output p ∈ ℝʳ enters the dynamics.
    forms
        Symmetric (n+r)×(n+r) matrices Π with [q; p]ᵀΠ[q; p] ≥ 0 for every admissible pair.
    lipschitz, selector
        ‖Φ(x) − Φ(y)‖ ≤ lipschitz·‖selector·(x − y)‖ (used to bound intersample motion).
    """

    G: FloatArray
    forms: tuple[FloatArray, ...]
    lipschitz: float
    selector: FloatArray

    @property
    def r(self) -> int:
        return int(self.G.shape[1])


def channel(bounds: NonlinearityBounds, method: Method, scale: float) -> Channel:
    """The quadratic constraints of ``method`` for s·Φ with s = ``scale``.

    * ``lipschitz``: ‖p‖² ≤ (sℓ)²‖q‖² (Rajamani 1998, Thau's condition);
    * ``structured``: one scalar channel per Jacobian entry (i, j),
      δ = hᵢⱼqⱼ with hᵢⱼ ∈ s[aᵢⱼ, bᵢⱼ] ⇔ (δ − saqⱼ)(sbqⱼ − δ) ≥ 0, Φ-increment
      = Σ eᵢδ (DMVT, Zemouche & Boutayeb 2013);
    * ``one-sided``: qᵀp ≤ sρ‖q‖² and ‖p‖² ≤ s²β‖q‖² + sψ qᵀp
      (Abbaszadeh & Marquez 2010).
    """
    n = bounds.n
    s = float(scale)
    sel, ls = bounds.input_selector(), s * bounds.selected_lipschitz()
    if method == "lipschitz":
        ell = s * bounds.lipschitz_constant()
        F = np.block([[ell**2 * np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), -np.eye(n)]])
        return Channel(np.eye(n), (F,), ls, sel)
    if method == "structured":
        lo, hi = bounds._box()
        ents = bounds.entries
        r = len(ents)
        G = np.zeros((n, max(r, 1)))
        forms = []
        for k, (i, j) in enumerate(ents):
            G[i, k] = 1.0
            a, b = s * lo[i, j], s * hi[i, j]
            F = np.zeros((n + G.shape[1], n + G.shape[1]))
            F[j, j] = -a * b
            F[j, n + k] = F[n + k, j] = 0.5 * (a + b)
            F[n + k, n + k] = -1.0
            forms.append(F)
        if not forms:  # Φ ≡ 0: the channel output is zero
            F = np.zeros((n + 1, n + 1))
            F[n, n] = -1.0
            forms.append(F)
        return Channel(G, tuple(forms), ls, sel)
    if method == "one-sided":
        rho = s * bounds.one_sided_constant()
        beta, psi = bounds.qib()
        beta, psi = s**2 * beta, s * psi
        eye, z = np.eye(n), np.zeros((n, n))
        osl = np.block([[rho * eye, -0.5 * eye], [-0.5 * eye, z]])
        qib = np.block([[beta * eye, 0.5 * psi * eye], [0.5 * psi * eye, -eye]])
        return Channel(np.eye(n), (osl, qib), ls, sel)
    raise ValidationError(f"unknown method {method!r}; known: lipschitz, structured, one-sided")


def weighted_lipschitz_channel(n: int, ell: float, T: FloatArray) -> Channel:
    """The thesis's class in x = Tx′ coordinates: ‖T⁻¹ΔΦ‖ ≤ γ′‖T⁻¹Δx‖ (2.46)/(2.54), Φ-increment = Tp."""
    Ti = np.asarray(np.linalg.inv(T), dtype=np.float64)
    F = np.block([[ell**2 * Ti.T @ Ti, np.zeros((n, n))], [np.zeros((n, n)), -np.eye(n)]])
    return Channel(T.copy(), (F,), float(np.linalg.norm(T, 2)) * ell, Ti)


# ----------------------------------------------------------------------------- loops


@dataclass
class QcLoop:
    """ż (or z⁺) = D ξ with ξ = [z; w; channel outputs], and the admissible-set forms.

    Build with :meth:`new`, then :meth:`add_channel` for each nonlinear term;
    ``dyn`` (nz × nξ) is filled by the caller through :meth:`block`.
    """

    kind: Kind
    nz: int
    nw: int
    dims: list[int] = field(default_factory=list)
    constraints: list[tuple[int, FloatArray, Channel]] = field(default_factory=list)
    extra_forms: list[FloatArray] = field(default_factory=list)
    dyn: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    period: float = 0.0

    @classmethod
    def new(cls, kind: Kind, nz: int, nw: int = 0, *, period: float = 0.0) -> QcLoop:
        return cls(kind=kind, nz=nz, nw=nw, period=period)

    @property
    def nxi(self) -> int:
        return self.nz + self.nw + int(sum(self.dims))

    def offset(self, k: int) -> int:
        """Index in ξ of the first entry of the k-th channel output."""
        return self.nz + self.nw + int(sum(self.dims[:k]))

    def select(self, k: int) -> FloatArray:
        """r_k × nξ matrix picking the k-th channel output out of ξ (at the current size)."""
        out = np.zeros((self.dims[k], self.nxi))
        out[:, self.offset(k) : self.offset(k) + self.dims[k]] = np.eye(self.dims[k])
        return out

    def add_output(self, r: int) -> int:
        """Reserve an r-dimensional channel output (constrain it with :meth:`add_form`); returns its index."""
        self.dims.append(r)
        return len(self.dims) - 1

    def add_channel(self, ch: Channel, q: FloatArray) -> int:
        """Add channel ``ch`` with input increment q (n × nξ-so-far); returns its output index."""
        k = self.add_output(ch.r)
        self.constraints.append((k, q, ch))
        return k

    def pad(self, M: FloatArray) -> FloatArray:
        """Zero-extend the columns of ``M`` to the current nξ."""
        out = np.zeros((M.shape[0], self.nxi))
        out[:, : M.shape[1]] = M
        return out

    def add_form(self, F: FloatArray) -> None:
        """An extra constraint ξᵀFξ ≥ 0 (F over the ξ of the current size, padded later)."""
        self.extra_forms.append(F)

    def forms(self) -> list[FloatArray]:
        """Every constraint form over the full ξ."""
        nxi = self.nxi
        out = []
        for k, q, ch in self.constraints:
            Q = np.vstack([self.pad(q), self.select(k)])
            out += [Q.T @ F @ Q for F in ch.forms]
        for F in self.extra_forms:
            Fp = np.zeros((nxi, nxi))
            Fp[: F.shape[0], : F.shape[1]] = F
            out.append(Fp)
        return out

    def state_block(self) -> FloatArray:
        out = np.zeros((self.nz, self.nxi))
        out[:, : self.nz] = np.eye(self.nz)
        return out

    def input_block(self) -> FloatArray:
        out = np.zeros((self.nw, self.nxi))
        out[:, self.nz : self.nz + self.nw] = np.eye(self.nw)
        return out


def rate_factor(loop: QcLoop, alpha: float) -> float:
    """2α (continuous) or λ² = e^{−2αh} (discrete) for decay rate α."""
    return 2.0 * alpha if loop.kind == "continuous" else float(np.exp(-2.0 * alpha * loop.period))


def loop_matrix(
    loop: QcLoop, P: FloatArray, taus: Sequence[float], sigma: float = 0.0, alpha: float = 0.0
) -> FloatArray:
    """The certificate matrix of the module docstring for numbers P, τ, σ (numpy only)."""
    D = loop.pad(loop.dyn)
    Ez, Ew = loop.state_block(), loop.input_block()
    c = rate_factor(loop, alpha)
    if loop.kind == "continuous":
        M = Ez.T @ P @ D
        M = M + M.T + c * Ez.T @ P @ Ez
    else:
        M = D.T @ P @ D - c * Ez.T @ P @ Ez
    M = M - sigma * Ew.T @ Ew
    for t, F in zip(taus, loop.forms(), strict=True):
        M = M + t * F
    return 0.5 * (M + M.T)


@dataclass(frozen=True)
class LoopCertificate:
    """Result of :func:`certify_loop`: the point, the numpy re-check and the solver report.

    ``certified`` is decided by eigenvalues at the returned point only:
    λ_max(certificate matrix) < 0 and λ_min(P) > 0.
    """

    certified: bool
    P: FloatArray | None
    taus: tuple[float, ...]
    sigma: float
    max_eig: float
    min_eig_P: float
    status: str
    solve: SolveInfo | None


def recheck(
    loop: QcLoop, P: FloatArray, taus: Sequence[float], sigma: float, alpha: float
) -> tuple[bool, float, float]:
    """(certified, λ_max of the certificate matrix, λ_min(P)) — the solver-independent check."""
    M = loop_matrix(loop, P, taus, sigma, alpha)
    lam = float(np.max(np.linalg.eigvalsh(M)))
    pmin = float(np.min(np.linalg.eigvalsh(0.5 * (P + P.T))))
    tol = EIG_RTOL * max(1.0, float(np.linalg.norm(M, 2)))
    return bool(lam < -tol and pmin > 0 and min(taus, default=0.0) >= 0 and sigma >= 0), lam, pmin


def certify_loop(
    loop: QcLoop,
    *,
    alpha: float = 0.0,
    solvers: Sequence[str] = PROBE_SOLVERS,
) -> LoopCertificate:
    """Best certificate: minimize t subject to (matrix) ⪯ tI, tr P = n_z, P ⪰ 0, τ ≥ 0, σ ≥ 0.

    Always feasible (t is free), which interior-point solvers handle far more
    robustly near the boundary than a strict feasibility problem; the loop is
    certified iff the eigenvalue re-check at the optimum is negative. Never
    raises on a loop that is not certified: returns ``certified=False`` with
    the solver's status, so bisections can probe.
    """
    nz, nxi = loop.nz, loop.nxi
    P = cp.Variable((nz, nz), symmetric=True)
    forms = loop.forms()
    tau = cp.Variable(len(forms), nonneg=True)
    sig = cp.Variable(nonneg=True)
    t = cp.Variable()
    D = loop.pad(loop.dyn)
    Ez, Ew = loop.state_block(), loop.input_block()
    c = rate_factor(loop, alpha)
    if loop.kind == "continuous":
        M = Ez.T @ P @ D
        M = M + M.T + c * (Ez.T @ P @ Ez)
    else:
        M = D.T @ P @ D - c * (Ez.T @ P @ Ez)
    if loop.nw:
        M = M - sig * (Ew.T @ Ew)
    # Forms scaled to unit norm in the SDP (multipliers of O(1)); τ reported for the raw forms.
    norms = [max(float(np.linalg.norm(F, 2)), 1e-300) for F in forms]
    for k, F in enumerate(forms):
        M = M + tau[k] * (F / norms[k])
    cons = [P >> 0, cp.trace(P) == nz, sym(M) << t * np.eye(nxi), t >= -1.0]
    prob = cp.Problem(cp.Minimize(t + (1e-9 * sig if loop.nw else 0)), cons)
    try:
        info = solve(prob, what=f"{loop.kind} loop certificate", solvers=solvers)
    except InfeasibleError as exc:
        return LoopCertificate(False, None, (), 0.0, float("nan"), float("nan"), exc.status, None)
    Pv = np.asarray(P.value, dtype=float)
    Pv = 0.5 * (Pv + Pv.T)
    taus = tuple(max(float(v), 0.0) / nk for v, nk in zip(np.asarray(tau.value, dtype=float).ravel(), norms,
                                                            strict=True))
    sv = max(float(sig.value), 0.0) if loop.nw and sig.value is not None else 0.0
    ok, lam, pmin = recheck(loop, Pv, taus, sv, alpha)
    return LoopCertificate(ok, Pv, taus, sv, lam, pmin, info.status, info)
