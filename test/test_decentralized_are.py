"""ARE route (§3.3): Example 3.1 against §3.4.2, the conditions, the special cases and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.design.decentralized import (
    AreTuning,
    LargeScaleSystem,
    are_conditions,
    certify_gains,
    design_are,
    largest_alpha_are,
)
from lipschitz_ctl.design.decentralized.are_route import prefeedback_gains
from lipschitz_ctl.design.riccati import are_residual
from lipschitz_ctl.errors import AssumptionError, ValidationError
from lipschitz_ctl.models.large_scale import example_3_1

# §3.4.2, as printed.
PRINTED = {
    "P1": [[0.93171, 0.00798], [0.00798, 0.00614]],
    "Pt1": [[1.6912, 0.01144], [0.01144, 0.01163]],
    "P2": [[0.78946, 0.66216, 0.03058], [0.66216, 0.8394, 0.0378], [0.03058, 0.0378, 0.00927]],
    "Pt2": [[0.43093, 0.38521, 0.00547], [0.38521, 0.61093, 0.01494], [0.00547, 0.01494, 0.00853]],
    "L1": [[0.14882], [-0.14645]],
    "L2": [[0.33579], [-0.2157], [0.1625]],
}
PRINTED_K = {"K1": [[-0.00798, -0.00614]], "K2": [[-0.03058, -0.03780, -0.00927]]}
TUNINGS = [AreTuning(eta=0.1, eta_tilde=0.5, eps=0.5), AreTuning(eta=0.01, eta_tilde=0.2, eps=0.125)]


def _system(alpha: float = 0.2) -> LargeScaleSystem:
    p = example_3_1((alpha, alpha))
    return LargeScaleSystem.from_matrices(p.A, p.B, p.C, p.alpha, p.H)


def test_example_3_1_matches_thesis() -> None:
    d = design_are(_system(), TUNINGS).as_dict()
    assert d["gamma"] == pytest.approx(0.4, abs=1e-12)
    for key, printed in PRINTED.items():
        np.testing.assert_allclose(d[key], printed, rtol=0, atol=1e-5, err_msg=key)
    for key, printed in PRINTED_K.items():
        # Printed to 5 decimals: within half a unit of the last digit.
        np.testing.assert_allclose(d[key], printed, rtol=0, atol=5e-6, err_msg=key)
    required = [c for c in d["conditions"] if c["required"]]
    names = {(c["name"], c["subsystem"]) for c in required}
    assert {("(3.64)", 1), ("(3.64)", 2), ("(3.71)", 1), ("(3.71)", 2)} <= names
    assert all(c["satisfied"] for c in required)
    assert d["all_conditions_satisfied"]
    # The printed form of (3.71) (without √ε_i) holds too (DESIGN.md).
    assert all(c["satisfied"] for c in d["conditions"] if c["name"] == "(3.71) as printed")


def test_equations_hold_by_independent_residuals() -> None:
    s = _system()
    d = design_are(s, TUNINGS)
    g2 = 0.16
    for sub, t, sd in zip(s.subsystems, TUNINGS, d.subsystems, strict=True):
        A, B, C, n = sub.A, sub.B, sub.C, sub.n
        Pi = B @ np.linalg.inv(B.T @ B) @ B.T
        # (3.58) and (3.59) rebuilt from the thesis text.
        assert are_residual(A, 2 * (np.eye(n) - Pi), (g2 + t.eta) * np.eye(n), sd.P) < 1e-12
        K = -np.linalg.inv(B.T @ B) @ B.T @ sd.P  # (3.55)
        np.testing.assert_allclose(sd.K, K, atol=1e-14)
        Qt = K.T @ B.T @ B @ K + t.eta_tilde * np.eye(n) - t.eps * C.T @ C
        assert are_residual(A, np.eye(n), Qt, sd.Pt) < 1e-12
        np.testing.assert_allclose(sd.L, 0.5 * t.eps * np.linalg.solve(sd.Pt, C.T), atol=1e-14)  # (3.56)
        assert np.all(np.linalg.eigvalsh(sd.P) > 0) and np.all(np.linalg.eigvalsh(sd.Pt) > 0)
        # Chapter 3 prints the stabilizing solution.
        assert np.max(np.linalg.eigvals(A + 2 * (np.eye(n) - Pi) @ sd.P).real) < 0


def test_are_gains_pass_the_closed_loop_lmi_at_alpha() -> None:
    # Theorem 3.2 says the ARE gains stabilize for α = 0.2: (3.21) must certify it.
    s = _system()
    d = design_are(s, TUNINGS)
    cert = certify_gains(s, d.K_D, d.L_D)
    assert cert.alpha_max >= 0.2
    assert cert.certifies([0.2, 0.2])


def test_failing_364_raises_with_numbers() -> None:
    pattern = r"\(3\.64\) violated: subsystem 2: δ\(A_2ᵀ, .* > .* does not hold"
    with pytest.raises(AssumptionError, match=pattern) as exc:
        design_are(_system(0.3), TUNINGS)
    assert exc.value.values["lhs"] < exc.value.values["rhs"]
    ok, conds = are_conditions(_system(0.3), TUNINGS)
    assert not ok
    assert any(c.name == "(3.64)" and c.subsystem == 2 and not c.satisfied for c in conds)


def test_largest_alpha_brackets_the_failure() -> None:
    a = largest_alpha_are(_system(), TUNINGS, alpha_max=1.0, rtol=1e-4)
    assert 0.2 < a < 0.21  # Example 3.1 is certified with little room: (3.64) of subsystem 2
    assert are_conditions(_system(a), TUNINGS)[0]
    assert not are_conditions(_system(a * 1.01), TUNINGS)[0]


def test_b_without_full_column_rank_is_refused() -> None:
    p = example_3_1()
    B1 = np.array([[0.0, 0.0], [1.0, 2.0]])  # two dependent input columns
    s = LargeScaleSystem.from_matrices(p.A, [B1, p.B[1]], p.C, p.alpha, p.H)
    with pytest.raises(AssumptionError, match=r"Remark 3\.6 \(B_i full column rank\).*subsystem 1"):
        design_are(s, TUNINGS)


def test_unstable_subsystem_needs_prefeedback() -> None:
    p = example_3_1((0.01, 0.01))
    A1 = np.array([[0.0, 1.0], [2.0, -1.0]])  # eigenvalues 1, -2
    s = LargeScaleSystem.from_matrices([A1, p.A[1]], p.B, p.C, p.alpha, p.H)
    with pytest.raises(AssumptionError, match=r"A3\.2 \(A_i Hurwitz\).*max Re λ\(A_1\) = 1 "):
        design_are(s, TUNINGS)
    Kb, Lb = prefeedback_gains(s.subsystems[0], [-1.0, -1.2], [-3.0, -4.0])
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A1 - p.B[0] @ Kb).real), [-1.2, -1.0], atol=1e-9)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A1 - Lb @ p.C[0]).real), [-4.0, -3.0], atol=1e-9)
    # Remark 3.7 with Remark 3.13's eps3 = 0.1 (the plain weights fail (3.71) here: K_bar inflates Q̃_11).
    t1 = AreTuning(0.01, 0.01, 5.0, eps3=0.1, K_bar=Kb, L_bar=Lb)
    d = design_are(s, [t1, TUNINGS[1]])
    sd = d.subsystems[0]
    n = 2
    Pi = p.B[0] @ p.B[0].T
    Ac, Ao = A1 - p.B[0] @ Kb, A1 - Lb @ p.C[0]
    # (3.58)/(3.59) with A replaced by A - B K_bar and A - L_bar C; gains (3.61)/(3.62).
    assert are_residual(Ac, 2 * (np.eye(n) - Pi), (d.gamma**2 + 0.01) * np.eye(n), sd.P) < 1e-12
    np.testing.assert_allclose(sd.K, -p.B[0].T @ sd.P - Kb, atol=1e-13)
    Qt = sd.K.T @ sd.K + 0.01 * np.eye(n) - 5.0 * p.C[0].T @ p.C[0]
    assert are_residual(Ao, 0.1 * np.eye(n), Qt, sd.Pt) < 1e-12
    np.testing.assert_allclose(sd.L, 0.5 * 5.0 * np.linalg.solve(sd.Pt, p.C[0].T) + Lb, atol=1e-12)
    # The linear part of the closed loop (plant + observer error) is Hurwitz.
    Acl = np.block([[A1 + p.B[0] @ sd.K, -p.B[0] @ sd.K], [np.zeros((2, 2)), A1 - sd.L @ p.C[0]]])
    assert np.max(np.linalg.eigvals(Acl).real) < 0


def test_lemma_3_7_and_3_8_special_cases() -> None:
    # Full actuation and full measurement in subsystem 1: B_1 = C_1 = I.
    p = example_3_1()
    s = LargeScaleSystem.from_matrices(p.A, [np.eye(2), p.B[1]], [np.eye(2), p.C[1]], p.alpha, p.H)
    tun = [AreTuning(0.1, 0.5, eps=50.0), TUNINGS[1]]
    d = design_are(s, tun)
    sd = d.subsystems[0]
    assert sd.controller_case.startswith("Lemma 3.7")
    # (3.58) reduces to AᵀP + PA + (γ² + η)I = 0.
    A1 = p.A[0]
    np.testing.assert_allclose(A1.T @ sd.P + sd.P @ A1, -(0.16 + 0.1) * np.eye(2), atol=1e-10)
    assert sd.observer_case.startswith("Lemma 3.8")
    c374 = next(c for c in sd.conditions if c.name == "(3.74)")
    assert c374.satisfied and c374.lhs < 0
    # P̃ is the positive definite solution of (3.59) with Q̃ < 0 (3.75).
    assert np.all(np.linalg.eigvalsh(sd.Pt) > 0)
    assert are_residual(A1, np.eye(2), sd.Qt, sd.Pt) < 1e-12


def test_remark_3_13_weights_and_remark_3_12_amplification() -> None:
    s = _system()
    unit = [AreTuning(t.eta, t.eta_tilde, t.eps, 1.0, 1.0, 1.0) for t in TUNINGS]
    np.testing.assert_allclose(design_are(s, unit).K_D, design_are(s, TUNINGS).K_D, atol=0)
    e1, e2, e3 = 0.5, 1.5, 0.8
    w = [AreTuning(t.eta, t.eta_tilde, t.eps, e1, e2, e3) for t in TUNINGS]
    d = design_are(s, w)
    assert d.primed
    assert {c.name for c in d.conditions} >= {"(3.64')", "(3.71')"}
    # γ² = Σ (1/ε_i2 + 1/ε_i3) α_i² ν_i (see gamma_are).
    assert d.gamma == pytest.approx(np.sqrt(2 * (1 / e2 + 1 / e3) * 0.04), rel=1e-12)
    for sub, t, sd in zip(s.subsystems, w, d.subsystems, strict=True):
        A, B, C, n = sub.A, sub.B, sub.C, sub.n
        Pi = B @ np.linalg.inv(B.T @ B) @ B.T
        assert are_residual(A, (e1 + e2) * (np.eye(n) - Pi), (d.gamma**2 + t.eta) * np.eye(n), sd.P) < 1e-12  # (3.58')
        np.testing.assert_allclose(sd.K, -(e1 + e2) / 2 * np.linalg.inv(B.T @ B) @ B.T @ sd.P, atol=1e-14)  # (3.55')
        Qt1 = (e1 + e2) ** 2 / (4 * e1) * sd.P @ Pi @ sd.P
        np.testing.assert_allclose(sd.Qt1, Qt1, atol=1e-14)
        Qt = Qt1 + t.eta_tilde * np.eye(n) - t.eps * C.T @ C
        assert are_residual(A, e3 * np.eye(n), Qt, sd.Pt) < 1e-12  # (3.59')
    amp = [AreTuning(0.1, 0.5, 0.5, amplification=100.0), AreTuning(0.01, 0.2, 0.125, amplification=10.0)]
    da = design_are(s, amp)
    np.testing.assert_allclose(da.subsystems[0].L, 100 * da.subsystems[0].L_nominal, rtol=1e-14)
    np.testing.assert_allclose(da.subsystems[1].L, 10 * da.subsystems[1].L_nominal, rtol=1e-14)
    with pytest.raises(ValidationError, match=r"Remark 3\.12 needs eps'_1 >= eps_1"):
        design_are(s, [AreTuning(0.1, 0.5, 0.5, amplification=0.5), TUNINGS[1]])
    with pytest.raises(ValidationError, match=r"eta of subsystem 1 must be > 0"):
        design_are(s, [AreTuning(0.0, 0.5, 0.5), TUNINGS[1]])


def test_failing_371_raises_with_numbers() -> None:
    # η̃_1 = 5: √(λ_max(Q̃_11) + 5) ≈ 2.24 exceeds δ(A_1, √0.5 C_1) ≈ 0.992.
    pattern = r"\(3\.71\) violated: subsystem 1: √\(ε3\(λ_max\(Q̃_11\) \+ η̃_1\)\) = 2\.23"
    with pytest.raises(AssumptionError, match=pattern):
        design_are(_system(), [AreTuning(0.1, 5.0, 0.5), TUNINGS[1]])
