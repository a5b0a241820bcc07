"""LMI syntheses, certificates and the sampled-data check on Example 2.1 (lipschitz_ctl.design.lmi)."""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.design.lmi.loops import observer_loop, output_feedback_loop
from lipschitz_ctl.design.lmi.nonlinearity import NonlinearityBounds
from lipschitz_ctl.design.lmi.qc import certify_loop, channel, recheck
from lipschitz_ctl.design.lmi.sampled import remainder_bound, sampled_loop
from lipschitz_ctl.design.lmi.search import largest_gamma
from lipschitz_ctl.design.lmi.synthesis import Synthesizer, check_design, synthesize
from lipschitz_ctl.errors import InfeasibleError, ValidationError

A = np.array([[0, 1, 0, 0], [-48.6, -1.25, 48.6, 0], [0, 0, 0, 1], [19.5, 0, -19.5, 0.0]])
B = np.array([[0], [21.6], [0], [0.0]])
C = np.array([[1, 0, 0, 0], [0, 1, 0, 0.0]])
L_TH = np.array([[9.3334, 1.0001], [-48.7804, 22.3665], [-0.0524, 3.3194], [19.4066, -0.3167]])
K_TH = np.array([[7.8428, 1.1212, -4.3666, 1.1243]])
KAPPA_L, KAPPA_K = float(np.linalg.norm(L_TH, 2)), float(np.linalg.norm(K_TH, 2))


@pytest.fixture(scope="module")
def bounds() -> NonlinearityBounds:
    lo, hi = np.zeros((4, 4)), np.zeros((4, 4))
    lo[3, 2], hi[3, 2] = -1.0, 1.0
    return NonlinearityBounds(4, lo, hi)


def test_bounds_derived_from_the_box(bounds: NonlinearityBounds) -> None:
    # Φ = [0, 0, 0, -sin x3]: ℓ = 1, ρ = λ_max(sym(e4 e3ᵀ)) = 1/2, β = 1 (ψ = 0), γ' of T = diag(1,1,1,10) = 0.1
    assert bounds.lipschitz_constant() == pytest.approx(1.0)
    assert bounds.one_sided_constant() == pytest.approx(0.5)
    assert bounds.qib() == pytest.approx((1.0, 0.0))
    assert bounds.lipschitz_transformed(np.diag([1, 1, 1, 10.0])) == pytest.approx(0.1)
    assert len(list(bounds.vertices(3.0))) == 2


def test_bad_bounds_are_refused() -> None:
    with pytest.raises(ValidationError, match=r"entry \(0, 1\) has 2 > 1"):
        NonlinearityBounds(2, np.array([[0, 2.0], [0, 0]]), np.array([[0, 1.0], [0, 0]]))
    with pytest.raises(ValidationError, match="needs a Jacobian box, a Lipschitz constant"):
        NonlinearityBounds(2)


@pytest.mark.parametrize("method", ["lipschitz", "structured", "one-sided"])
@pytest.mark.parametrize("problem", ["observer", "state-feedback"])
def test_synthesis_is_certified_by_eigenvalues(bounds: NonlinearityBounds, method: str, problem: str) -> None:
    kappa = KAPPA_L if problem == "observer" else KAPPA_K
    gamma = 0.3 if method != "structured" else 5.0
    res = synthesize(problem, method, A, B, C, bounds, gamma, gain_bound=kappa)  # type: ignore[arg-type]
    assert res.check.certified and res.check.max_eig < 0 and res.check.min_eig_P > 0
    assert res.check.gain_norm <= kappa * (1 + 1e-7)
    # Independent re-check, again from the numbers only.
    again = check_design(problem, method, A, B, C, bounds, gamma, res.gain, res.P, res.multipliers,  # type: ignore[arg-type]
                         gain_bound=kappa)
    assert again.certified
    # The closed-loop linear part at every vertex of the box is Hurwitz (a necessary consequence).
    Acl = A - res.gain @ C if problem == "observer" else A - B @ res.gain
    for H in bounds.vertices(gamma):
        assert np.max(np.linalg.eigvals(Acl + H).real) < 0


def test_a_wrong_gain_is_not_certified(bounds: NonlinearityBounds) -> None:
    res = synthesize("observer", "structured", A, B, C, bounds, 20.0, gain_bound=KAPPA_L)
    assert res.check.certified
    wrong = res.gain.copy()
    wrong[:, 1] *= -1.0  # flip the sign of the ω_m injection
    chk = check_design("observer", "structured", A, B, C, bounds, 20.0, wrong, res.P, gain_bound=KAPPA_L)
    assert not chk.certified and chk.max_eig > 0
    # Not even a fresh P certifies it (the fixed-gain S-procedure LMI with the per-entry sector).
    cert = certify_loop(observer_loop(A, C, wrong, channel(bounds, "structured", 20.0)))
    assert not cert.certified
    # And a gain beyond the bound fails the check although its LMI holds.
    big = check_design("observer", "structured", A, B, C, bounds, 20.0, res.gain, res.P, gain_bound=1.0)
    assert not big.certified and big.max_eig < 0


def test_gain_bound_limits_gamma_and_is_respected(bounds: NonlinearityBounds) -> None:
    g = {}
    for f in (0.3, 1.0):
        syn = Synthesizer("state-feedback", "structured", A, B, C, bounds, gain_bound=f * KAPPA_K)
        r = largest_gamma(syn.solve, start=3.0, rtol=2e-2)
        assert r.result is not None and r.result.check.gain_norm <= f * KAPPA_K * (1 + 1e-7)
        assert syn.solve(r.upper * 1.05) is None  # above the bracket: not certified
        g[f] = r.gamma
    assert g[1.0] > g[0.3] > 3.33  # the structured LMI beats the thesis's 3.33 within the printed gains' norm


def test_full_norm_lipschitz_is_the_weak_one(bounds: NonlinearityBounds) -> None:
    syn = Synthesizer("observer", "lipschitz", A, B, C, bounds, gain_bound=10 * KAPPA_L)
    r = largest_gamma(syn.solve, start=1.0, rtol=1e-2)
    # Issue's probe: ≈ 1.0 for the observer; Thau's condition cannot exceed δ-type limits here.
    assert 0.9 < r.gamma < 1.05


def test_decay_rate_is_certified(bounds: NonlinearityBounds) -> None:
    res = synthesize("state-feedback", "structured", A, B, C, bounds, 3.33, gain_bound=KAPPA_K, alpha=0.5)
    assert res.check.certified
    for H in bounds.vertices(3.33):  # He(P A_v) + 2αP ≺ 0 ⇒ spectral abscissa < −α
        assert np.max(np.linalg.eigvals(A - B @ res.gain + H).real) < -0.5
    with pytest.raises(InfeasibleError):
        synthesize("state-feedback", "structured", A, B, C, bounds, 3.33, gain_bound=KAPPA_K, alpha=50.0)


def test_output_feedback_certificate_of_the_thesis_gains(bounds: NonlinearityBounds) -> None:
    ch = channel(bounds, "structured", 3.33)
    cert = certify_loop(output_feedback_loop(A, B, C, K_TH, L_TH, ch, ch))
    assert cert.certified and cert.P is not None
    ok, lam, _ = recheck(output_feedback_loop(A, B, C, K_TH, L_TH, ch, ch), cert.P, cert.taus, 0.0, 0.0)
    assert ok and lam == pytest.approx(cert.max_eig)
    K_bad = -K_TH
    assert not certify_loop(output_feedback_loop(A, B, C, K_bad, L_TH, ch, ch)).certified


def test_remainder_bound_is_a_true_bound(bounds: NonlinearityBounds) -> None:
    """‖r_k‖² ≤ ζᵀQ_rζ on simulated intervals (fine RK4 of the real plant), and it is O(h⁴)."""
    from lipschitz_ctl.design.lmi.sampled import _phi_gamma
    from lipschitz_ctl.integrators import rk4_step

    gamma, h = 30.0, 1e-3
    ch = channel(bounds, "structured", gamma)
    Q = remainder_bound(A, B, ch, h)
    Ad, Gam = _phi_gamma(A, h)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x0, u = rng.normal(size=4) * 2, rng.normal(size=1) * 50

        def f(t: float, x: np.ndarray, u: np.ndarray = u) -> np.ndarray:
            return A @ x + B @ u + np.array([0, 0, 0, -gamma * np.sin(x[2])])

        x = x0.copy()
        for k in range(200):
            x = rk4_step(f, k * h / 200, x, h / 200)
        phi0 = np.array([0, 0, 0, -gamma * np.sin(x0[2])])
        r = x - (Ad @ x0 + Gam @ (B @ u + phi0))
        zeta = np.concatenate([x0, u, phi0])
        assert r @ r <= zeta @ Q @ zeta
    assert np.linalg.norm(remainder_bound(A, B, ch, h / 2), 2) < np.linalg.norm(Q, 2) / 8


def test_sampled_check_at_1ms(bounds: NonlinearityBounds) -> None:
    ch = channel(bounds, "structured", 3.33)
    for prob in ("state-feedback", "output-feedback", "observer"):
        loop, model = sampled_loop(prob, A, B, C, K_TH, L_TH, ch, 1e-3)  # type: ignore[arg-type]
        cert = certify_loop(loop)
        assert cert.certified, prob
        assert model.Ad == pytest.approx(__import__("scipy.linalg").linalg.expm(A * 1e-3))
    # A period far too long for these gains is not certified (the discrete loop is unstable).
    loop, _ = sampled_loop("output-feedback", A, B, C, 50 * K_TH, L_TH, ch, 5e-2)
    assert not certify_loop(loop).certified
    with pytest.raises(ValidationError, match="period"):
        sampled_loop("observer", A, B, C, None, L_TH, ch, 0.0)
