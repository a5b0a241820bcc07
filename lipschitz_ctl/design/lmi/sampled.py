"""Sampled-data certificates at the node period h: the loop exactly as the nodes run it.

What is certified
-----------------
At t_k = kh the controller reads y_k = Cx(t_k) and applies u_k (held, ZOH)
— u_k = −Kx_k (state feedback), −Kx̂_k (output feedback) or any input
(observer alone); the observer advances x̂ by **one classical RK4 step** of
x̂' = Ax̂ + Bu_k + Φ(x̂) + L(y_k − Cx̂) with y_k, u_k held
(:class:`~lipschitz_ctl.estimation.lipschitz_observer.LipschitzObserver`),
the plant evolves in continuous time.

How (exact discretization + a bound on the held nonlinearity)
-------------------------------------------------------------
Plant: x_{k+1} = e^{Ah}x_k + Γ(h)(Bu_k + Φ(x_k)) + r_k, Γ(t) = ∫₀ᵗe^{Aσ}dσ,
exactly, where r_k is what Φ does *between* samples beyond its held value.
With d(t) = x(t_k + t) − [e^{At}x_k + Γ(t)(Bu_k + Φ(x_k))], ḋ = Ad +
Φ(x(t_k+t)) − Φ(x_k) and ‖Φ(x) − Φ(y)‖ ≤ ℓ‖S(x − y)‖, Gronwall's comparison
lemma with the logarithmic norm μ = λ_max(sym A) gives

    ‖r_k‖ = ‖d(h)‖ ≤ ∫₀ʰ c(t)‖S N(t)ζ_k‖dt,  c(t) = ℓe^{(μ+ℓ‖S‖)(h−t)},
    N(t) = [e^{At} − I, Γ(t)B, Γ(t)],  ζ_k = [x_k; u_k; Φ(x_k)],

and by Cauchy–Schwarz ‖r_k‖² ≤ ζ_kᵀQ_rζ_k with Q_r = (∫c)∫c NᵀSᵀSN dt —
a quadratic constraint, O(h⁴), rigorous (the quadrature, Gauss–Legendre
with 24 nodes, is inflated by 10× its difference to 12 nodes, added as a
multiple of I). The RK4 step is linear in x̂_k, g = Bu_k + Ly_k and its four
stage values Φ(ξᵢ) = Φ(x_k) + δᵢ, each increment δᵢ constrained with input
ξᵢ − x_k (ξᵢ itself linear in the earlier stages). Φ(x_k) is a sector
channel with input x_k. The discrete S-procedure certificate of
:mod:`.qc` then gives V(z_{k+1}) ≤ λ²V(z_k) (+ σ‖w_k‖²) along *every*
trajectory of the sampled loop whose nonlinearity satisfies the bounds:

* state feedback: z = x, exponential stability;
* output feedback: z = [x; e], exponential stability of x = x̂ = 0;
* observer alone: z = e with w = [x_k; u_k] exogenous — input-to-state
  stability (the held y leaves an O(h) error while the plant moves, so
  e → 0 only as the plant settles; σ is that gain).

This is the "exact discretization with a Lipschitz/sector bound on the held
nonlinearity" route (cf. Nešić & Teel's emulation analyses), chosen over a
discrete-time synthesis because it certifies the very gains the nodes use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from ...errors import ValidationError
from .loops import Problem
from .qc import Channel, QcLoop

FloatArray = NDArray[np.float64]


def _phi_gamma(A: FloatArray, t: float) -> tuple[FloatArray, FloatArray]:
    """(e^{At}, Γ(t) = ∫₀ᵗ e^{Aσ}dσ) from one exponential of [[A, I], [0, 0]]t."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:] = A, np.eye(n)
    E = expm(M * t)
    return E[:n, :n], E[:n, n:]


def _remainder_integral(A: FloatArray, B: FloatArray, ch: Channel, h: float, nodes: int) -> FloatArray:
    n, m = A.shape[0], B.shape[1]
    mu = float(np.max(np.linalg.eigvalsh(0.5 * (A + A.T))))
    S, ell = ch.selector, ch.lipschitz
    growth = mu + ell * float(np.linalg.norm(S, 2))
    xs, ws = np.polynomial.legendre.leggauss(nodes)
    ts, ws = 0.5 * h * (xs + 1.0), 0.5 * h * ws
    total_c = 0.0
    Q = np.zeros((2 * n + m, 2 * n + m))
    for t, w in zip(ts, ws, strict=True):
        Et, Gt = _phi_gamma(A, float(t))
        N = np.hstack([Et - np.eye(n), Gt @ B, Gt])
        c = ell * np.exp(growth * (h - t))
        SN = S @ N
        Q += w * c * (SN.T @ SN)
        total_c += w * c
    return total_c * Q


def remainder_bound(A: FloatArray, B: FloatArray, ch: Channel, h: float) -> FloatArray:
    """Q_r with ‖r_k‖² ≤ ζᵀQ_rζ, ζ = [x_k; u_k; Φ(x_k)] (module docstring), quadrature error added."""
    Q24 = _remainder_integral(A, B, ch, h, 24)
    Q12 = _remainder_integral(A, B, ch, h, 12)
    err = 10.0 * float(np.linalg.norm(Q24 - Q12, 2)) + 1e-14 * float(np.linalg.norm(Q24, 2))
    Q = 0.5 * (Q24 + Q24.T) + err * np.eye(Q24.shape[0])
    return Q


@dataclass(frozen=True)
class SampledModel:
    """The data the sampled loop is built from (exposed for tests and reports)."""

    Ad: FloatArray
    Gamma: FloatArray
    Q_r: FloatArray
    period: float


def sampled_loop(
    problem: Problem,
    A: FloatArray,
    B: FloatArray,
    C: FloatArray,
    K: FloatArray | None,
    L: FloatArray | None,
    ch: Channel,
    period: float,
) -> tuple[QcLoop, SampledModel]:
    """The discrete loop of the module docstring for ``problem`` at period h.

    Raises
    ------
    ValidationError
        Non-positive period, or a gain missing for the problem.
    """
    if not (period > 0 and np.isfinite(period)):
        raise ValidationError(f"sample period must be > 0, got {period}")
    n, m = A.shape[0], B.shape[1]
    h = float(period)
    Ad, Gam = _phi_gamma(A, h)
    Qr = remainder_bound(A, B, ch, h)
    if problem in ("state-feedback", "output-feedback") and K is None:
        raise ValidationError(f"{problem} needs the gain K")
    if problem in ("observer", "output-feedback") and L is None:
        raise ValidationError(f"{problem} needs the gain L")
    I = np.eye(n)
    if problem == "output-feedback":
        loop = QcLoop.new("discrete", 2 * n, period=h)
    elif problem == "observer":
        loop = QcLoop.new("discrete", n, n + m, period=h)
    else:
        loop = QcLoop.new("discrete", n, period=h)
    base = loop.nz + loop.nw

    def head(M: FloatArray, cols: slice) -> FloatArray:
        out = np.zeros((M.shape[0], base))
        out[:, cols] = M
        return out

    if problem == "output-feedback":
        x, e = head(I, slice(0, n)), head(I, slice(n, 2 * n))
        xhat = x - e
        assert K is not None
        u = -K @ xhat
    elif problem == "observer":
        e, x = head(I, slice(0, n)), head(I, slice(n, 2 * n))
        xhat = x - e
        u = head(np.eye(m), slice(2 * n, 2 * n + m))
    else:
        x = head(I, slice(0, n))
        assert K is not None
        u = -K @ x
    k0 = loop.add_channel(ch, x)
    phi_x = ch.G @ loop.select(k0)

    def grow(M: FloatArray) -> FloatArray:
        return loop.pad(M)

    if problem == "state-feedback":
        kr = loop.add_output(n)
        zeta = np.vstack([grow(x), grow(u), grow(phi_x)])
        xplus = Ad @ grow(x) + Gam @ B @ grow(u) + Gam @ grow(phi_x) + loop.select(kr)
        loop.add_form(zeta.T @ Qr @ zeta - loop.select(kr).T @ loop.select(kr))
        loop.dyn = xplus
        return loop, SampledModel(Ad, Gam, Qr, h)

    assert L is not None
    F = A - L @ C
    g = B @ u + L @ C @ x
    stages = []
    xi = xhat
    for coef in (0.5 * h, 0.5 * h, h, None):
        xi_p = grow(xi)
        kd = loop.add_channel(ch, xi_p - grow(x))
        k = F @ grow(xi) + grow(g) + grow(phi_x) + ch.G @ loop.select(kd)
        stages.append(k)
        if coef is not None:
            xi = grow(xhat) + coef * k
    kr = loop.add_output(n)
    st = [grow(k) for k in stages]
    xhat_plus = grow(xhat) + (h / 6.0) * (st[0] + 2 * st[1] + 2 * st[2] + st[3])
    zeta = np.vstack([grow(x), grow(u), grow(phi_x)])
    loop.add_form(zeta.T @ Qr @ zeta - loop.select(kr).T @ loop.select(kr))
    xplus = Ad @ grow(x) + Gam @ B @ grow(u) + Gam @ grow(phi_x) + loop.select(kr)
    eplus = xplus - xhat_plus
    loop.dyn = np.vstack([xplus, eplus]) if problem == "output-feedback" else eplus
    return loop, SampledModel(Ad, Gam, Qr, h)
