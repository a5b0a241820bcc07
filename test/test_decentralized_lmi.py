"""LMI route (§3.2) and the fixed-gain certificate (3.21), checked by independent eigenvalue computations."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from lipschitz_ctl.design.decentralized import LargeScaleSystem, LmiOptions, certify_gains, design_lmi
from lipschitz_ctl.errors import InfeasibleError, ValidationError
from lipschitz_ctl.models.large_scale import example_3_1, lightly_damped

PRINTED_K_D = np.array([[1.4162, 0.02399, 0, 0, 0], [0, 0, 0.00411, 0.00635, 0.00023]])
PRINTED_L_D = np.array([[0.12752, 0], [-0.70268, 0], [0, 0.25635], [0, 0.10646], [0, -1.1093]])


def _system() -> LargeScaleSystem:
    p = example_3_1()
    return LargeScaleSystem.from_matrices(p.A, p.B, p.C, p.alpha, p.H)


def _lhs_3_21(s: LargeScaleSystem, K: np.ndarray, L: np.ndarray, Pc: np.ndarray, Po: np.ndarray,
              alphas: np.ndarray) -> np.ndarray:
    """(3.21) assembled here from the thesis text, independently of the library."""
    AD = sla.block_diag(*[x.A for x in s.subsystems])
    BD = sla.block_diag(*[x.B for x in s.subsystems])
    CD = sla.block_diag(*[x.C for x in s.subsystems])
    GtG = sum(a**2 * x.H.T @ x.H for a, x in zip(alphas, s.subsystems, strict=True))
    Ac, Ao = AD + BD @ K, AD - L @ CD
    n = AD.shape[0]
    return np.block([
        [Ac.T @ Pc + Pc @ Ac + GtG, -Pc @ BD @ K, Pc],
        [-(Pc @ BD @ K).T, Ao.T @ Po + Po @ Ao, Po],
        [Pc, Po, -np.eye(n)],
    ])


def test_example_3_1_lmi_design_is_certified() -> None:
    s = _system()
    d = design_lmi(s, LmiOptions(margin=0.5))
    assert d.status == "optimal"
    assert d.step1.solver == "CLARABEL"
    # Decentralized gains from (3.30)/(3.31): K_i = M̄_i Y_i⁻¹, L_i = P_oi⁻¹ N_Di, zero off the blocks.
    np.testing.assert_allclose(d.K_blocks[0], d.M_bar[:1, :2] @ np.linalg.inv(d.Y[:2, :2]), rtol=1e-10)
    np.testing.assert_allclose(d.L_blocks[1], np.linalg.solve(d.P_o[2:, 2:], d.N_D[2:, 1:]), rtol=1e-10)
    assert np.all(d.K_D[0, 2:] == 0) and np.all(d.L_D[2:, 0] == 0)
    # Remark 3.5: α_i = 1/√(β_i γ_i); Example 3.1's α = 0.2 is within it.
    np.testing.assert_allclose(d.alpha_certified_i, 1 / np.sqrt(d.beta * d.gamma), rtol=1e-12)
    assert d.alpha_certified > 0.2
    # Independent re-check: (3.21) at the certified α with P_c = (ΛY)⁻¹ is negative definite.
    lam = np.concatenate([np.full(2, d.beta[0]), np.full(3, d.beta[1])])
    Pc = np.linalg.inv(np.diag(lam) @ d.Y)
    M = _lhs_3_21(s, d.K_D, d.L_D, 0.5 * (Pc + Pc.T), d.P_o, d.alpha_certified_i)
    assert np.max(np.linalg.eigvalsh(0.5 * (M + M.T))) < 0
    assert np.all(np.linalg.eigvalsh(d.Y) > 0) and np.all(np.linalg.eigvalsh(d.P_o) > 0)
    # Step 1 margin as requested: λ_max(F_opt) <= -0.5.
    assert d.max_eig_step1 <= -0.5 * (1 - 1e-6)
    # The linear part of the closed loop is Hurwitz.
    Acl = np.block([[s.A_D + s.B_D @ d.K_D, -s.B_D @ d.K_D], [np.zeros((5, 5)), s.A_D - d.L_D @ s.C_D]])
    assert np.max(np.linalg.eigvals(Acl).real) < 0


def test_printed_gains_are_certified_by_the_fixed_gain_check() -> None:
    s = _system()
    cert = certify_gains(s, PRINTED_K_D, PRINTED_L_D)
    assert cert.solve.status == "optimal"
    assert cert.alpha_max >= 0.2 and cert.certifies([0.2, 0.2])
    M = _lhs_3_21(s, PRINTED_K_D, PRINTED_L_D, cert.P_c, cert.P_o, np.full(2, cert.alpha_max))
    assert np.max(np.linalg.eigvalsh(0.5 * (M + M.T))) < 0
    assert np.all(np.linalg.eigvalsh(cert.P_c) > 0) and np.all(np.linalg.eigvalsh(cert.P_o) > 0)
    # It is the largest: well beyond α_max no (P_c, P_o) exists; check at the solver's point it fails.
    M_big = _lhs_3_21(s, PRINTED_K_D, PRINTED_L_D, cert.P_c, cert.P_o, np.full(2, 1.05 * cert.alpha_max))
    assert np.max(np.linalg.eigvalsh(0.5 * (M_big + M_big.T))) > 0


def test_fixed_gain_check_bounds_the_real_stability_limit() -> None:
    # Open loop of the lightly damped variant with the linear interconnection h = αHx:
    # (3.21) must not certify beyond the α where A_D + α[H_1; H_2] loses stability.
    p = lightly_damped(zeta=0.02, omega=1.0, real_pole=1.0, alpha=(0.2, 0.2))
    s = LargeScaleSystem.from_matrices(p.A, p.B, p.C, p.alpha, p.H)
    cert = certify_gains(s, np.zeros((2, 5)), np.zeros((5, 2)))
    Hs = np.vstack(p.H)
    a = np.linspace(0.0, 0.2, 401)
    abscissa = np.array([np.max(np.linalg.eigvals(s.A_D + x * Hs).real) for x in a])
    a_lin = a[np.argmax(abscissa >= 0)]
    assert 0 < cert.alpha_max < a_lin


def test_infeasible_lmi_raises_with_the_solver_status() -> None:
    s = _system()
    # (3.36) γ_i < 1/ᾱ² = 0.01 contradicts F_opt ⪯ -0.5 I (which forces γ_i >= 0.5).
    with pytest.raises(InfeasibleError, match=r"LMI Step 1 \(3\.40\) was not solved .*CLARABEL: infeasible") as exc:
        design_lmi(s, LmiOptions(margin=0.5, alpha_bar=10.0))
    assert exc.value.status == "infeasible"


def test_destabilizing_gains_are_not_certified() -> None:
    s = _system()
    K = np.zeros((2, 5))
    K[0, :2] = [200.0, 30.0]  # A_1 + B_1K_1 has eigenvalues with positive real part
    with pytest.raises(InfeasibleError, match=r"fixed-gain certificate \(3\.21\)"):
        certify_gains(s, K, np.zeros((5, 2)))


def test_bad_gains_and_options() -> None:
    s = _system()
    K = PRINTED_K_D.copy()
    K[1, 0] = 0.3
    with pytest.raises(ValidationError, match=r"K_D is not block diagonal"):
        certify_gains(s, K, PRINTED_L_D)
    with pytest.raises(ValidationError, match=r"L_D must have 2 columns"):
        certify_gains(s, PRINTED_K_D, PRINTED_L_D[:, :1])
    with pytest.raises(ValidationError, match=r"margin must be > 0"):
        design_lmi(s, LmiOptions(margin=0.0))
    with pytest.raises(ValidationError, match=r"LMI solver 'NOPE' is not installed"):
        design_lmi(s, LmiOptions(solvers=("NOPE",)))
