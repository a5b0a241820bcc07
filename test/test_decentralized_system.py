"""Large-scale system type (3.1)/(3.2): validation of A3.1/A3.2 and the bound data (3.9), (3.52), (3.53)."""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.design.decentralized import LargeScaleSystem
from lipschitz_ctl.design.decentralized.system import split_block_diag
from lipschitz_ctl.errors import AssumptionError, ValidationError
from lipschitz_ctl.models.large_scale import example_3_1


def _ex31() -> LargeScaleSystem:
    p = example_3_1()
    return LargeScaleSystem.from_matrices(p.A, p.B, p.C, p.alpha, p.H)


def test_example_3_1_bound_data() -> None:
    s = _ex31()
    assert (s.N, s.n) == (2, 5)
    # ν_i = λ_max(H_iᵀH_i) = 1 for the normalised all-ones H_i (DESIGN.md errata).
    np.testing.assert_allclose(s.nus, [1.0, 1.0], atol=1e-12)
    # (3.53): γ² = Σ 2 α_i² ν_i = 2·0.04 + 2·0.04 = 0.16.
    assert s.gamma_are() == pytest.approx(0.4, abs=1e-12)
    # (3.9): ΓᵀΓ = Σ α_i² H_iᵀH_i; here every entry is 0.04·(2/10 + 3/15) = 0.016.
    np.testing.assert_allclose(s.gamma_sq_matrix(), np.full((5, 5), 0.016), atol=1e-15)
    np.testing.assert_allclose(s.A_D[2:, 2:], example_3_1().A[1])
    assert s.B_D.shape == (5, 2) and s.C_D.shape == (2, 5)


def test_uncontrollable_subsystem_is_refused() -> None:
    p = example_3_1()
    A1 = np.diag([-1.0, -2.0])
    B1 = np.array([[1.0], [0.0]])  # mode -2 not reachable
    with pytest.raises(AssumptionError, match=r"A3\.2 \(controllability\).*\(A_1, B_1\) is not controllable"):
        LargeScaleSystem.from_matrices([A1, p.A[1]], [B1, p.B[1]], p.C, p.alpha, p.H)


def test_unobservable_subsystem_is_refused() -> None:
    p = example_3_1()
    C2 = np.array([[0.0, 0.0, 0.0]])
    with pytest.raises(AssumptionError, match=r"A3\.2 \(observability\)"):
        LargeScaleSystem.from_matrices(p.A, p.B, [p.C[0], C2], p.alpha, p.H)


def test_bad_shapes_and_bounds() -> None:
    p = example_3_1()
    with pytest.raises(ValidationError, match=r"subsystem 1: H must have 5 columns"):
        LargeScaleSystem.from_matrices(p.A, p.B, p.C, p.alpha, [p.H[0][:, :4], p.H[1]])
    with pytest.raises(ValidationError, match=r"alpha_2 must be > 0"):
        LargeScaleSystem.from_matrices(p.A, p.B, p.C, [0.2, -0.1], p.H)
    with pytest.raises(AssumptionError, match=r"A3\.1.*H_2 is zero"):
        LargeScaleSystem.from_matrices(p.A, p.B, p.C, p.alpha, [p.H[0], np.zeros((3, 5))])
    with pytest.raises(ValidationError, match=r"same number of subsystems"):
        LargeScaleSystem.from_matrices(p.A, p.B, p.C[:1], p.alpha, p.H)
    with pytest.raises(ValidationError, match=r"subsystem 2: B must have 3 rows"):
        LargeScaleSystem.from_matrices(p.A, [p.B[0], np.ones((2, 1))], p.C, p.alpha, p.H)


def test_split_block_diag_refuses_coupled_gains() -> None:
    K = np.zeros((2, 5))
    K[0, :2] = [1.0, 2.0]
    K[1, 2:] = [3.0, 4.0, 5.0]
    blocks = split_block_diag(K, [1, 1], [2, 3], name="K_D")
    np.testing.assert_array_equal(blocks[1], [[3.0, 4.0, 5.0]])
    K[0, 4] = 0.1  # subsystem 1 would read x_2
    with pytest.raises(ValidationError, match=r"K_D is not block diagonal"):
        split_block_diag(K, [1, 1], [2, 3], name="K_D")
