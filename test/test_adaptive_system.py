"""Class (4.13): validation of dimensions, A4.4, A4.5 (sampled) and A4.6."""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.design.adaptive import AdaptiveSystem, check_a45, lyapunov_margin
from lipschitz_ctl.errors import AssumptionError, ValidationError

M2 = np.array([[0.0, 1.0], [0.0, 0.0]])
H2 = np.array([0.0, 1.0])


def _system(**over):
    kw = dict(
        M=M2,
        h=H2,
        d=lambda x: 0.0,
        f_theta=lambda x: np.array([x[1]]),
        f_z=lambda x: np.array([x[0]]),
        G_z=lambda x: np.array([[1.0 + x[0] ** 2]]),
        a_z=lambda x: np.array([x[1]]),
        B_z=lambda x: np.array([[-1.5 - np.cos(x[0])]]),
        p=1,
        m=1,
        theta_sign=[1.0],
    )
    kw.update(over)
    return AdaptiveSystem(**kw)


def test_uncontrollable_pair_is_rejected_with_rank():
    with pytest.raises(AssumptionError, match=r"A4.4 .*rank of the controllability matrix .* is 1 < n = 2"):
        _system(M=np.diag([-1.0, -2.0]), h=np.array([1.0, 0.0]))


def test_unknown_parameter_sign_is_rejected():
    with pytest.raises(AssumptionError, match=r"A4.6 .*entries \[2\] are \[0.0\]"):
        _system(p=2, theta_sign=[1.0, 0.0], f_theta=lambda x: np.zeros(2), G_z=lambda x: np.ones((2, 1)))


@pytest.mark.parametrize(
    ("over", "pattern"),
    [
        ({"f_theta": lambda x: np.array([x[1], x[0]])}, r"f_theta\(x\) must have shape \(1,\)"),
        ({"G_z": lambda x: np.ones((2, 2))}, r"G_z\(x\) must have shape \(1, 1\)"),
        ({"B_z": lambda x: np.array([[np.nan]])}, r"B_z\(x\) is not finite"),
        ({"h": np.array([0.0, 1.0, 0.0])}, r"h must have length 2"),
        ({"M": np.ones((2, 3))}, r"M must be square"),
        ({"theta_sign": [1.0, 1.0]}, r"theta_sign must have p=1 entries, got 2"),
        ({"gz_zero": ((0, 3),)}, r"gz_zero entry \(0, 3\) is outside G_z of shape \(1, 1\)"),
    ],
)
def test_inconsistent_dimensions_are_rejected(over, pattern):
    with pytest.raises(ValidationError, match=pattern):
        _system(**over)


def test_declared_zero_that_is_not_zero_is_rejected():
    with pytest.raises(ValidationError, match=r"declared identically zero .*G_z\[0,0\] \(max \|value\| "):
        _system(gz_zero=((0, 0),))


def test_a45_margin_matches_the_analytic_minimum():
    # -(B P + P B) = 2*10*(1.5 + cos x1) >= 10, attained at x1 = ±π (inside the ±5 box).
    sys_ = _system()
    rep = check_a45(sys_, 10.0 * np.eye(1))
    assert 10.0 <= rep.margin <= 10.05
    assert abs(abs(rep.worst_x[0]) - np.pi) < 0.5
    assert rep.n_samples == sys_.samples.shape[0] == 259


def test_a45_violated_on_part_of_the_box_names_the_state():
    # B_z = -1 + x1 is positive for x1 > 1: A4.5 fails there.
    sys_ = _system(B_z=lambda x: np.array([[-1.0 + x[0]]]))
    with pytest.raises(AssumptionError, match=r"A4.5 violated: .*λ_max\(BᵀP_z \+ P_zB \+ Q_z\) = .* at x = ") as exc:
        check_a45(sys_, np.eye(1))
    assert exc.value.values["worst_x"][0] > 1.0
    assert exc.value.values["max_violation"] == pytest.approx(2.0 * (-1.0 + exc.value.values["worst_x"][0]))


def test_a45_with_too_large_q_z_fails_and_bad_p_z_is_refused():
    sys_ = _system()
    check_a45(sys_, np.eye(1), Q_z=np.eye(1))  # margin is 1.0 with P_z = 1
    with pytest.raises(AssumptionError, match=r"A4.5 violated"):
        check_a45(sys_, np.eye(1), Q_z=1.5 * np.eye(1))
    with pytest.raises(AssumptionError, match=r"P_z must be positive definite; its smallest eigenvalue is -1"):
        check_a45(sys_, -np.eye(1))
    with pytest.raises(AssumptionError, match=r"Q_z must be positive semidefinite"):
        lyapunov_margin(lambda x: -np.eye(2), np.eye(2), [np.zeros(2)], Q_z=np.diag([1.0, -1.0]))
    with pytest.raises(ValidationError, match=r"P_z must be 1x1"):
        check_a45(sys_, np.eye(2))
