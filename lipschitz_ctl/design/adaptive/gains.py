"""Gains of the adaptive law of Theorem 4.1: c, P (4.39), Γ and P_Z.

``c`` makes ``M - h cᵀ`` Hurwitz (Remark 4.1): either given, or placed at
given poles with :func:`control.place`. ``P`` solves the Lyapunov equation
(4.39) ``(M - hcᵀ)ᵀP + P(M - hcᵀ) = -Q`` (scipy Bartels-Stewart through
:func:`lipschitz_ctl.design.riccati.solve_lyapunov`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import AssumptionError, ValidationError
from ...validation import as_symmetric, as_vector, spectral_abscissa
from ..riccati import solve_lyapunov
from .modified_form import ModifiedForm, build_modified_form
from .system import A45Report, AdaptiveSystem, check_a45, lyapunov_margin

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class FeedbackDesign:
    """c, Q and P of (4.39) with the closed-loop eigenvalues of M - hcᵀ."""

    c: FloatArray
    Q: FloatArray
    P: FloatArray
    closed_loop_eigenvalues: NDArray[np.complex128]
    residual: float

    def as_dict(self) -> dict[str, Any]:
        ev = self.closed_loop_eigenvalues
        return {
            "c": self.c.tolist(),
            "Q": self.Q.tolist(),
            "P": self.P.tolist(),
            "closed_loop_eigenvalues_real": ev.real.tolist(),
            "closed_loop_eigenvalues_imag": ev.imag.tolist(),
            "lyapunov_residual": self.residual,
        }


def design_feedback(
    M: FloatArray, h: FloatArray, Q: Any, *, c: Any | None = None, poles: Any | None = None
) -> FeedbackDesign:
    """Choose c so that M - hcᵀ is Hurwitz and solve (4.39) for P.

    Parameters
    ----------
    M, h
        Linear part of (4.13a); (M, h) controllable (A4.4).
    Q
        Symmetric positive definite right-hand side of (4.39).
    c
        Feedback gain vector to use as given.
    poles
        Closed-loop poles for :func:`control.place` (exactly one of ``c`` and ``poles``).

    Raises
    ------
    ValidationError
        Neither or both of ``c`` and ``poles``; wrong sizes.
    AssumptionError
        ``"(4.39)"`` if Q is not positive definite or M - hcᵀ is not Hurwitz.
    """
    n = M.shape[0]
    Qs = as_symmetric("Q", Q, n=n)
    qmin = float(np.linalg.eigvalsh(Qs)[0])
    if qmin <= 0:
        raise AssumptionError("(4.39)", f"Q must be positive definite; its smallest eigenvalue is {qmin:.4g}")
    if (c is None) == (poles is None):
        raise ValidationError("give exactly one of c (the gain) and poles (to place with control.place)")
    if poles is not None:
        pl = np.asarray(poles, dtype=complex).reshape(-1)
        if pl.shape[0] != n:
            raise ValidationError(f"poles must have n={n} entries, got {pl.shape[0]}")
        if np.any(pl.real >= 0):
            raise AssumptionError("(4.39)", f"requested poles must have negative real parts, got {pl.tolist()}")
        import control  # lazily: python-control pulls in scipy.signal and matplotlib (~1.2 s of imports)

        cv = np.asarray(control.place(M, h.reshape(n, 1), pl), dtype=float).reshape(-1)
    else:
        cv = as_vector("c", c, size=n)
    Ac = M - np.outer(h, cv)
    alpha = spectral_abscissa(Ac)
    if alpha >= 0:
        raise AssumptionError(
            "(4.39)",
            f"M - h cᵀ must be Hurwitz; its eigenvalues {np.round(np.linalg.eigvals(Ac), 6).tolist()} "
            f"have spectral abscissa {alpha:.4g} >= 0 for c = {cv.tolist()}",
            spectral_abscissa=alpha,
        )
    P = solve_lyapunov(Ac, Qs)
    res = float(np.linalg.norm(Ac.T @ P + P @ Ac + Qs) / max(float(np.linalg.norm(Qs)), 1e-300))
    return FeedbackDesign(c=cv, Q=Qs, P=P, closed_loop_eigenvalues=np.linalg.eigvals(Ac).astype(complex), residual=res)


def implied_Q(M: FloatArray, h: FloatArray, c: Any, P: Any) -> FloatArray:
    """Q = -((M - hcᵀ)ᵀP + P(M - hcᵀ)) implied by a printed pair (c, P), cf. (4.39)."""
    n = M.shape[0]
    Ac = M - np.outer(h, as_vector("c", c, size=n))
    Ps = as_symmetric("P", P, n=n)
    return -(Ac.T @ Ps + Ps @ Ac)


def gamma_matrix(form: ModifiedForm, Gamma: Any) -> FloatArray:
    """Γ restricted to the estimated Θ entries, from a scalar, a diagonal or a matrix.

    A matrix may be given for the estimated entries (size q_θ) or for all q
    entries as printed in the thesis (Γ = 0.1 I₅ in Example 4.2); in the
    latter case the rows/columns of the known 1s are removed.

    Raises
    ------
    ValidationError
        Wrong size, or Γ not symmetric positive definite (Theorem 4.1 needs Γ = Γᵀ > 0).
    """
    est = form.estimated
    qe = int(est.size)
    G = np.asarray(Gamma, dtype=float)
    if G.ndim == 0:
        G = float(G) * np.eye(qe)
    elif G.ndim == 1:
        if G.shape[0] == form.q and form.q != qe:
            G = G[est]
        if G.shape[0] != qe:
            raise ValidationError(f"Gamma diagonal must have {qe} (or q={form.q}) entries, got {G.shape[0]}")
        G = np.diag(G)
    elif G.ndim == 2 and G.shape == (form.q, form.q) and form.q != qe:
        G = G[np.ix_(est, est)]
    Gs = as_symmetric("Gamma", G, n=qe)
    lam = float(np.linalg.eigvalsh(Gs)[0]) if qe else 1.0
    if lam <= 0:
        raise ValidationError(f"Gamma must be symmetric positive definite (Theorem 4.1); smallest eigenvalue {lam:.4g}")
    return Gs


@dataclass(frozen=True)
class AdaptiveDesign:
    """Everything the runtime law (4.36)-(4.38), (4.46) needs.

    Attributes
    ----------
    form
        The reduced modified form.
    feedback
        c, Q, P of (4.39).
    Gamma
        Adaptation gain on the estimated Θ entries.
    P_z, P_Z
        The A4.5 matrix and its block copy (A4.5') on the observed Z entries.
    sigma
        σ of the σ-modification (4.46) (0: the plain update (4.37)).
    a45, a45_modified
        Sampled checks of A4.5 (B_z, P_z) and A4.5' (B, P_Z).
    """

    form: ModifiedForm
    feedback: FeedbackDesign
    Gamma: FloatArray
    P_z: FloatArray
    P_Z: FloatArray
    Q_z: FloatArray
    sigma: float
    a45: A45Report
    a45_modified: A45Report

    def as_dict(self) -> dict[str, Any]:
        return {
            **self.form.describe(),
            **self.feedback.as_dict(),
            "Gamma": self.Gamma.tolist(),
            "P_z": self.P_z.tolist(),
            "P_Z": self.P_Z.tolist(),
            "sigma": self.sigma,
            "A4.5": self.a45.as_dict(),
            "A4.5'": self.a45_modified.as_dict(),
        }


def design_adaptive(
    system: AdaptiveSystem,
    *,
    Q: Any,
    P_z: Any,
    Gamma: Any,
    c: Any | None = None,
    poles: Any | None = None,
    Q_z: Any | None = None,
    sigma: float = 0.0,
    keep: tuple[str, ...] | list[str] = (),
    atol: float = 1e-12,
) -> AdaptiveDesign:
    """Design the adaptive controller and observer of Theorem 4.1 for ``system``.

    Builds the reduced modified form (4.14)-(4.15), checks A4.5 for
    (B_z, P_z, Q_z) and A4.5' for the reduced (B, P_Z) on the sampled states,
    chooses c and solves (4.39) for P, and restricts Γ to the estimated
    entries.

    Raises
    ------
    AssumptionError
        ``"A4.5"``/``"A4.5'"`` (sampled), ``"(4.39)"`` (Q or c).
    ValidationError
        Sizes, Γ not SPD, σ < 0.
    """
    if not np.isfinite(sigma) or sigma < 0:
        raise ValidationError(f"sigma (4.46) must be >= 0, got {sigma}")
    Pz = as_symmetric("P_z", P_z, n=system.m)
    Qz = np.zeros((system.m, system.m)) if Q_z is None else as_symmetric("Q_z", Q_z, n=system.m)
    a45 = check_a45(system, Pz, Qz)
    form = build_modified_form(system, keep=keep, atol=atol)
    P_Z = form.block_matrix(Pz)
    Q_Z = form.block_matrix(Qz)
    if form.q_z:
        a45m = lyapunov_margin(lambda x: form.evaluate(x).B, P_Z, system.samples, Q_Z, condition="A4.5'")
    else:
        a45m = A45Report(margin=float("inf"), worst_x=system.samples[0], max_violation=float("-inf"), n_samples=0)
    fb = design_feedback(system.M, system.h, Q, c=c, poles=poles)
    return AdaptiveDesign(
        form=form,
        feedback=fb,
        Gamma=gamma_matrix(form, Gamma),
        P_z=Pz,
        P_Z=P_Z,
        Q_z=Qz,
        sigma=float(sigma),
        a45=a45,
        a45_modified=a45m,
    )
