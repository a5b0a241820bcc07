"""The per-subsystem form of the LMI route (lmi_structured + structured_sdp) against (3.40)/(3.41) via cvxpy.

Step 1's optimum is not unique in Y (equal objective to 1e-6 with Y apart by 5 % at N = 5), and
Step 2 depends on the Step-1 point, so the two formulations are compared step by step: Step 1
by γ and K_D = M̄_D Y⁻¹ (3.30), Step 2 at one and the same Step-1 point by β and L_D (3.31).
Tolerances (relative to the largest entry): γ, β 1e-4; K_D, L_D 2e-3 (measured: γ ≤ 6e-6,
β ≤ 5e-5, K_D ≤ 5e-4, L_D ≤ 1.2e-3 over Example 3.1 and the seeded N = 2, 5, 20).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from lipschitz_ctl.design.decentralized import LargeScaleSystem, LmiOptions, design_lmi
from lipschitz_ctl.design.decentralized import lmi_route as lr
from lipschitz_ctl.design.decentralized.sdp import SOLVED
from lipschitz_ctl.design.decentralized.structured_sdp import StructuredSdp, solve_with_clarabel
from lipschitz_ctl.design.decentralized.system import block_diag_of, split_block_diag
from lipschitz_ctl.errors import InfeasibleError, ValidationError
from lipschitz_ctl.models.large_scale import example_3_1

OPTS = LmiOptions(margin=0.5).validated()
GAMMA_BETA_RTOL = 1e-4
GAIN_RTOL = 2e-3


def _example() -> LargeScaleSystem:
    p = example_3_1()
    return LargeScaleSystem.from_matrices(p.A, p.B, p.C, p.alpha, p.H)


def _seeded(N: int) -> LargeScaleSystem:
    """The benchmark's system (benchmarks/decentralized.py random_system(N, 1000 + N, check_are=False))."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "_bench_decentralized", Path(__file__).resolve().parents[1] / "benchmarks" / "decentralized.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.random_system(N, seed=1000 + N, check_are=False)  # type: ignore[no-any-return]


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _gains(s: LargeScaleSystem, Y: np.ndarray, M: np.ndarray) -> list[np.ndarray]:
    ns, ms = [x.n for x in s.subsystems], [x.m for x in s.subsystems]
    Ms, Ys = split_block_diag(M, ms, ns, name="M"), split_block_diag(Y, ns, ns, name="Y")
    return [Mb @ np.linalg.inv(Yb) for Mb, Yb in zip(Ms, Ys, strict=True)]


def _lhs_3_21(s: LargeScaleSystem, K: np.ndarray, L: np.ndarray, Pc: np.ndarray, Po: np.ndarray,
              alphas: np.ndarray) -> np.ndarray:
    """(3.21) assembled here from the thesis text, independently of the library."""
    AD = sla.block_diag(*[x.A for x in s.subsystems])
    BD = sla.block_diag(*[x.B for x in s.subsystems])
    CD = sla.block_diag(*[x.C for x in s.subsystems])
    GtG = sum(a**2 * x.H.T @ x.H for a, x in zip(alphas, s.subsystems, strict=True))
    Ac, Ao = AD + BD @ K, AD - L @ CD
    n = AD.shape[0]
    return np.block([[Ac.T @ Pc + Pc @ Ac + GtG, -Pc @ BD @ K, Pc],
                     [-(Pc @ BD @ K).T, Ao.T @ Po + Po @ Ao, Po],
                     [Pc, Po, -np.eye(n)]])


def _compare_steps(s: LargeScaleSystem, *, step1_vs_cvxpy: bool) -> None:
    Y, M, g, info1, eig1 = lr._step1_structured(s, OPTS)
    assert info1.status in SOLVED
    # The reduced form's point satisfies the original F_opt ⪯ −m₁I (3.28), assembled in full.
    assert eig1 <= -OPTS.margin * (1 - 1e-6)
    if step1_vs_cvxpy:
        Yc, Mc, gc, _info, _e = lr._step1(s, OPTS)
        assert _rel(g, gc) < GAMMA_BETA_RTOL
        assert _rel(block_diag_of(_gains(s, Y, M)), block_diag_of(_gains(s, Yc, Mc))) < GAIN_RTOL
    K = _gains(s, Y, M)
    KD = block_diag_of(K)
    b1, P1, N1, _i1, _e1 = lr._step2(s, OPTS, Y, M, g, KD)
    b2, P2, N2, info2, eig2 = lr._step2_structured(s, OPTS, Y, M, g, K, KD)
    assert info2.status in SOLVED
    assert eig2 <= -OPTS.margin_step2 * (1 - 1e-4)  # the full (3.29) matrix at the reduced form's point
    assert _rel(b2, b1) < GAMMA_BETA_RTOL
    assert _rel(np.linalg.solve(P2, N2), np.linalg.solve(P1, N1)) < GAIN_RTOL


def test_example_3_1_both_steps_agree_with_the_cvxpy_formulation() -> None:
    _compare_steps(_example(), step1_vs_cvxpy=True)


@pytest.mark.parametrize("N", [2, 5])
def test_seeded_systems_both_steps_agree_with_the_cvxpy_formulation(N: int) -> None:
    _compare_steps(_seeded(N), step1_vs_cvxpy=True)


def test_seeded_n20_agrees_and_the_structured_design_is_certified() -> None:
    s = _seeded(20)
    d = design_lmi(s, LmiOptions(margin=0.5, formulation="structured"))
    assert d.step1.status in SOLVED and d.step2.status in SOLVED
    assert d.max_eig_step1 <= -OPTS.margin * (1 - 1e-6)
    # Step 1 against cvxpy; Step 2 against cvxpy's Step 2 at this design's Step-1 point.
    Yc, Mc, gc, _info, _e = lr._step1(s, OPTS)
    assert _rel(d.gamma, gc) < GAMMA_BETA_RTOL
    assert _rel(d.K_D, block_diag_of(_gains(s, Yc, Mc))) < GAIN_RTOL
    b1, P1, N1, _i1, _e1 = lr._step2(s, OPTS, d.Y, d.M_bar, d.gamma, d.K_D)
    assert _rel(d.beta, b1) < GAMMA_BETA_RTOL
    assert _rel(d.L_D, np.linalg.solve(P1, N1)) < GAIN_RTOL
    np.testing.assert_allclose(d.alpha_certified_i, 1 / np.sqrt(d.beta * d.gamma), rtol=1e-12)
    lam = np.concatenate([np.full(x.n, bi) for x, bi in zip(s.subsystems, d.beta, strict=True)])
    Pc = np.linalg.inv(np.diag(lam) @ d.Y)
    M = _lhs_3_21(s, d.K_D, d.L_D, 0.5 * (Pc + Pc.T), d.P_o, d.alpha_certified_i)
    assert np.max(np.linalg.eigvalsh(0.5 * (M + M.T))) < 0


def test_example_3_1_structured_design_certifies_alpha_0_2() -> None:
    s = _example()
    d = design_lmi(s, LmiOptions(margin=0.5, formulation="structured"))
    cv = design_lmi(s, LmiOptions(margin=0.5))
    assert d.step1.solver == "STRUCTURED-IPM"
    assert d.alpha_certified > 0.2
    # Same certified α as the cvxpy route (0.354, docs/decisions.md) to the β/γ tolerance.
    assert abs(d.alpha_certified - cv.alpha_certified) < GAMMA_BETA_RTOL * cv.alpha_certified
    lam = np.concatenate([np.full(2, d.beta[0]), np.full(3, d.beta[1])])
    Pc = np.linalg.inv(np.diag(lam) @ d.Y)
    M = _lhs_3_21(s, d.K_D, d.L_D, 0.5 * (Pc + Pc.T), d.P_o, d.alpha_certified_i)
    assert np.max(np.linalg.eigvalsh(0.5 * (M + M.T))) < 0


def test_auto_formulation_keeps_cvxpy_for_small_systems_only() -> None:
    assert LmiOptions().resolved_formulation(_example()) == "cvxpy"
    assert design_lmi(_example(), LmiOptions(margin=0.5)).step1.solver == "CLARABEL"
    big = _seeded(30)  # 3n + r = 3·100 + 30 rows
    assert 3 * big.n + big.N > lr.STRUCTURED_ABOVE
    assert LmiOptions().resolved_formulation(big) == "structured"
    assert LmiOptions(formulation="cvxpy").resolved_formulation(big) == "cvxpy"
    with pytest.raises(ValidationError, match=r"formulation must be one of .*'chordal'"):
        LmiOptions(formulation="chordal").validated()


def test_infeasible_structured_form_raises_with_every_solver_status() -> None:
    # (3.36) γ_i < 1/ᾱ² = 0.01 contradicts F_opt ⪯ -0.5 I (which forces γ_i >= 0.5).
    with pytest.raises(InfeasibleError, match=r"LMI Step 1 \(3\.40\) was not solved \(STRUCTURED-IPM: \w+"):
        design_lmi(_example(), LmiOptions(margin=0.5, alpha_bar=10.0, formulation="structured"))


def test_structured_solver_matches_clarabel_on_a_small_sdp() -> None:
    # min y₀ + y₁ s.t. [[y₀, 1], [1, y₁]] ⪰ 0, y₀ ≥ 0.5: optimum y₀ = 1, y₁ = 1 (value 2).
    sdp = StructuredSdp(2, np.array([1.0, 1.0]))
    sdp.add_dense([0, 1], lambda v: np.array([[v[0], 1.0], [1.0, v[1]]]))
    sdp.add_dense([0], lambda v: np.array([[v[0] - 0.5]]))
    ours = sdp.solve()
    ref = solve_with_clarabel(sdp)
    assert ours.status == "optimal" and ref.status == "optimal"
    assert ours.primal_objective == pytest.approx(2.0, rel=1e-7)
    assert ours.dual_objective == pytest.approx(2.0, rel=1e-7)
    # y₀y₁ ≥ 1 touches the objective's level set quadratically: a gap ε moves y by ~√ε.
    np.testing.assert_allclose(ours.y, [1.0, 1.0], rtol=1e-4)
    np.testing.assert_allclose(ours.y, ref.y, rtol=1e-4)
    assert np.linalg.eigvalsh(np.array([[ours.y[0], 1.0], [1.0, ours.y[1]]]))[0] > 0
