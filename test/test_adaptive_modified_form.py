"""Modified form (4.14)-(4.15): Example 4.1's reduction and the identity with (4.13)."""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.design.adaptive import AdaptiveSystem, ModifiedForm, build_modified_form
from lipschitz_ctl.errors import ValidationError
from lipschitz_ctl.models import example_4_2 as ex42
from lipschitz_ctl.models.lugre_link import LuGreLink
from lipschitz_ctl.scenarios.adaptive import design_example_4_1, example_4_1_system, lugre_system

M2 = np.array([[0.0, 1.0], [0.0, 0.0]])
H2 = np.array([0.0, 1.0])


def _check_identity(form: ModifiedForm, rng: np.random.Generator, trials: int = 20) -> None:
    """fᵀΘ + ZᵀGΘ equals f_θᵀθ + f_zᵀz + θᵀG_z z, and Ż = a + BZ lifts ż = a_z + B_z z."""
    s = form.system
    for _ in range(trials):
        x = rng.uniform(s.sample_low, s.sample_high)
        theta = rng.uniform(0.5, 3.0, size=s.p) * s.theta_sign
        z = rng.normal(size=s.m)
        v = s.evaluate(x)
        original = v["f_theta"] @ theta + v["f_z"] @ z + theta @ v["G_z"] @ z
        T = form.evaluate(x)
        Theta = form.theta_vector(theta)
        Zfull = z[[c.j for c in form.components]]
        modified = T.f @ Theta + (Zfull * T.g) @ Theta
        assert modified == pytest.approx(original, rel=1e-12, abs=1e-12)
        zdot = v["a_z"] + v["B_z"] @ z
        assert T.a + T.B @ form.lift_z(z) == pytest.approx(form.lift_z(zdot), rel=1e-12, abs=1e-12)


THESIS_4_1 = {
    # Example 4.1 as printed: general q = 8; f_z ≡ 0 drops the last two rows (q = 6);
    # g_z12 ≡ 0 drops the second row (q = 7).
    "general": (8, ["z1", "z2"] * 4, ["theta1", "theta1", "theta2", "theta2", "theta3", "theta3", "1", "1"]),
    "f_z = 0": (6, ["z1", "z2"] * 3, ["theta1", "theta1", "theta2", "theta2", "theta3", "theta3"]),
    "g_z12 = 0": (7, ["z1"] + ["z1", "z2"] * 3, ["theta1", "theta2", "theta2", "theta3", "theta3", "1", "1"]),
}


def test_example_4_1_reduction_matches_the_thesis():
    cases = design_example_4_1(load_scenario_config("example-4-1"))
    assert [c["case"] for c in cases] == list(THESIS_4_1)
    for case in cases:
        q, Z, Theta = THESIS_4_1[case["case"]]
        assert (case["q"], case["Z"], case["Theta"]) == (q, Z, Theta)
    dropped = {c["case"]: [d["component"] for d in c["dropped"]] for c in cases}
    assert dropped == {"general": [], "f_z = 0": ["1*z1", "1*z2"], "g_z12 = 0": ["theta1*z2"]}
    # f_z ≡ 0 is declared in that case, g_z12 ≡ 0 is found on samples.
    assert cases[1]["zeros_declared"] == ["f_z[1]", "f_z[2]"]
    assert "G_z[1,2]" in cases[2]["zeros_sampled"]
    assert "zero on" in cases[2]["dropped"][0]["reason"]


@pytest.mark.parametrize("case_index", [0, 1, 2])
def test_example_4_1_modified_form_is_the_same_system(case_index, rng):
    cfg = load_scenario_config("example-4-1")
    form = build_modified_form(example_4_1_system(cfg, cfg["cases"][case_index]))
    _check_identity(form, rng)
    # f carries f_θk at the first entry of each copy only (4.15c).
    T = form.evaluate(np.array([0.3, -0.7]))
    first = [i for i, c in enumerate(form.components) if i == 0 or form.components[i - 1].block != c.block]
    rest = [i for i in range(form.q) if i not in first]
    assert np.all(T.f[rest] == 0.0)


def test_example_4_2_layouts_and_identity(rng):
    sys_ = AdaptiveSystem(M=ex42.M, h=ex42.h, d=ex42.d, f_theta=ex42.f_theta, f_z=ex42.f_z, G_z=ex42.G_z,
                          a_z=ex42.a_z, B_z=ex42.B_z, p=2, m=2, theta_sign=[1, 1])
    auto = build_modified_form(sys_)
    assert auto.describe()["components"] == ["theta1*z1", "theta1*z2", "theta2*z1", "1*z1"]
    thesis = build_modified_form(sys_, keep=["1*z2"])
    # The printed layout: Z = [z1 z2 z1 z1 z2], Θ = [θ1 θ1 θ2 1 1], G = diag(g11, g12, g21, f_z1, f_z2).
    assert thesis.describe()["Z"] == ["z1", "z2", "z1", "z1", "z2"]
    assert thesis.describe()["Theta"] == ["theta1", "theta1", "theta2", "1", "1"]
    x = np.array([0.4, -1.1])
    T = thesis.evaluate(x)
    G = ex42.G_z(x)
    assert T.g == pytest.approx([G[0, 0], G[0, 1], G[1, 0], x[1], 0.0])
    assert T.f == pytest.approx([x[1], 0.0, x[0], 0.0, 0.0])
    b = np.diag(ex42.B_z(x))
    assert np.diag(T.B) == pytest.approx([b[0], b[1], b[0], b[0], b[1]])
    assert list(thesis.estimated) == [0, 1, 2] and list(thesis.known) == [3, 4]
    _check_identity(auto, rng)
    _check_identity(thesis, rng)


def test_lugre_keeps_theta3_as_a_carrier_without_estimating_z3(rng):
    link = LuGreLink()
    form = build_modified_form(lugre_system(link, {"sample_low": [-3, -3], "sample_high": [3, 3]}))
    info = form.describe()
    assert info["q"] == 3 and info["q_z"] == 2
    assert info["Theta"] == ["theta1", "theta2", "theta3"]
    assert info["roles"] == ["coupled", "coupled", "carrier"]
    assert info["Z_estimated"] == ["theta1*z1", "theta2*z1"]
    assert [d["component"] for d in info["dropped"]] == ["1*z1"]
    _check_identity(form, rng)


def _triangular_system(gz12: float) -> AdaptiveSystem:
    # ż1 depends on z2 (B_z[0,1] = 1): keeping z1 of copy 1 forces z2 too.
    return AdaptiveSystem(
        M=M2, h=H2, d=lambda x: 0.0,
        f_theta=lambda x: np.array([x[0]]),
        f_z=lambda x: np.zeros(2),
        G_z=lambda x: np.array([[1.0 + x[1] ** 2, gz12]]),
        a_z=lambda x: np.array([x[0], 0.0]),
        B_z=lambda x: np.array([[-2.0, 1.0], [0.0, -1.0 - x[0] ** 2]]),
        p=1, m=2, theta_sign=[-1.0],
    )


def test_coupled_b_z_closes_the_kept_copy(rng):
    form = build_modified_form(_triangular_system(0.0))
    assert form.describe()["components"] == ["theta1*z1", "theta1*z2"]
    assert form.describe()["roles"] == ["coupled", "closure"]
    _check_identity(form, rng)
    assert form.sign_vector().tolist() == [-1.0, -1.0]


def test_parameter_absent_everywhere_is_dropped_and_bad_keep_is_refused():
    sys_ = AdaptiveSystem(
        M=M2, h=H2, d=lambda x: 0.0,
        f_theta=lambda x: np.array([x[0], 0.0]),
        f_z=lambda x: np.array([1.0]),
        G_z=lambda x: np.array([[2.0], [0.0]]),
        a_z=lambda x: np.zeros(1), B_z=lambda x: -np.eye(1),
        p=2, m=1, theta_sign=[1.0, 1.0],
    )
    form = build_modified_form(sys_)
    assert form.describe()["Theta"] == ["theta1", "1"]
    assert form.dropped[0]["theta_dropped"] is True
    assert "theta2 does not appear" in form.dropped[0]["reason"]
    with pytest.raises(ValidationError, match=r"keep names unknown components \['theta3\*z1'\]"):
        build_modified_form(sys_, keep=["theta3*z1"])
    with pytest.raises(ValidationError, match=r"theta must have p=2 entries, got 3"):
        form.theta_vector([1, 2, 3])
