"""Chapter 2 design: Example 2.1 against the printed numbers, and every named failure."""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.design.lipschitz_constant import check_lipschitz_constant, estimate_lipschitz_constant
from lipschitz_ctl.design.lipschitz_design import (
    controller_procedure,
    design_observer,
    design_state_feedback,
    observer_procedure,
)
from lipschitz_ctl.design.riccati import are_residual
from lipschitz_ctl.errors import AssumptionError, ValidationError
from lipschitz_ctl.scenarios.flexible_link import MATRIX_KEYS, design

A = np.array([[0, 1, 0, 0], [-48.6, -1.25, 48.6, 0], [0, 0, 0, 1], [19.5, 0, -19.5, 0]])
B = np.array([[0.0], [21.6], [0], [0]])
C = np.eye(2, 4)


@pytest.fixture(scope="module")
def cfg() -> dict:
    return load_scenario_config("flexible-link")


@pytest.fixture(scope="module")
def result(cfg: dict) -> dict:
    return design(cfg)


def test_example_2_1_matrices_within_1e_4(result: dict, cfg: dict) -> None:
    thesis = cfg["thesis"]
    for key in MATRIX_KEYS:
        ours = np.asarray(result[key])
        printed = np.asarray(thesis[key])
        rel = np.linalg.norm(ours - printed) / np.linalg.norm(printed)
        print(f"{key}: rel. Frobenius error {rel:.2e}")
        assert rel < 1e-4, key
    assert f"{result['delta_o']:.4g}" == f"{thesis['delta_o']:.4g}"
    assert f"{result['delta_c']:.4g}" == f"{thesis['delta_c']:.4g}"


def test_example_2_1_conditions_and_residuals(result: dict) -> None:
    for cond in ("(2.48)", "(2.56)"):
        c = result["conditions"][cond]
        assert c["satisfied"] and c["lhs"] < c["rhs"]
    for r in result["residuals"].values():
        assert r < 1e-12


def test_printed_ares_are_satisfied_and_antistabilizing(result: dict, cfg: dict) -> None:
    """Our P_o solves (2.49), A′ + P_o is anti-Hurwitz (the thesis prints that solution)."""
    oc = cfg["observer"]
    T = np.diag(oc["T"])
    Ti = np.linalg.inv(T)
    Ap = Ti @ (A - np.asarray(result["L1"]) @ C) @ T
    Cp = C @ T
    g, eps, eta = oc["gamma_prime"], oc["eps"], oc["eta"]
    Q = (g**2 + eta) * np.eye(4) - (g**2 + eps) / np.linalg.norm(Cp, 2) ** 2 * Cp.T @ Cp
    P = np.asarray(result["P_o"])
    assert are_residual(Ap, np.eye(4), Q, P) < 1e-12
    assert np.all(np.linalg.eigvals(Ap + P).real > 0)


def test_controller_places_stated_poles_exactly(result: dict, cfg: dict) -> None:
    placed = np.sort(np.linalg.eigvals(A - B @ np.asarray(result["K1"])).real)
    assert np.allclose(placed, np.sort(cfg["controller"]["poles"]), rtol=1e-9)
    # the printed (rounded) K1 misses them by up to ~0.22 (DESIGN.md erratum)
    printed = np.sort(np.linalg.eigvals(A - B @ np.asarray(cfg["thesis"]["K1"])).real)
    assert np.max(np.abs(printed - np.sort(cfg["controller"]["poles"]))) > 0.1


def test_observer_poles_from_printed_L1_match_stated(result: dict, cfg: dict) -> None:
    assert np.allclose(np.sort(result["observer_poles"]), np.sort(cfg["observer"]["poles"]), atol=1e-3)


def test_observer_by_pole_placement_also_satisfies_conditions(cfg: dict) -> None:
    oc = cfg["observer"]
    proc = observer_procedure(A, C, oc["gamma_prime"], eps=oc["eps"], eta=oc["eta"], poles=oc["poles"],
                              T=np.diag(oc["T"]))
    assert np.allclose(np.sort(proc.placed_poles.real), np.sort(oc["poles"]), rtol=1e-8)
    assert proc.design.margin > 0
    assert np.all(np.linalg.eigvals(A - proc.L @ C).real < 0)


def test_lipschitz_constant_estimate() -> None:
    def phi(x: np.ndarray) -> np.ndarray:
        return np.array([0, 0, 0, -3.33 * np.sin(x[2])])

    box = np.pi * np.ones(4)
    est = estimate_lipschitz_constant(phi, -box, box, samples=300, transform=np.diag([1, 1, 1, 10.0]))
    assert est.gamma == pytest.approx(0.333, rel=2e-3)
    assert est.gamma <= 0.333 * (1 + 1e-6)
    with pytest.raises(AssumptionError, match=r"A2\.1.*claimed γ = 0\.2"):
        check_lipschitz_constant(phi, 0.2, -box, box, samples=300, transform=np.diag([1, 1, 1, 10.0]))


# ----------------------------------------------------------------------------- bad input


def test_non_square_A() -> None:
    with pytest.raises(ValidationError, match="A must be square"):
        design_observer(np.ones((3, 4)), C, 0.3, eps=0.1, eta=0.2)


def test_mismatched_B_and_C() -> None:
    with pytest.raises(ValidationError, match="C must have 4 columns"):
        design_observer(-np.eye(4), np.ones((2, 3)), 0.3, eps=0.1, eta=0.2)
    with pytest.raises(ValidationError, match="B must have 4 rows"):
        design_state_feedback(-np.eye(4), np.ones((3, 1)), 0.3, eta=0.1)


def test_nan_rejected() -> None:
    Abad = -np.eye(4)
    Abad[1, 2] = np.nan
    with pytest.raises(ValidationError, match="non-finite"):
        design_state_feedback(Abad, B, 0.3, eta=0.1)


def test_non_hurwitz_without_prefeedback() -> None:
    with pytest.raises(AssumptionError, match=r"A2\.4 \(A Hurwitz\).*real part -?[0-9.e-]+ \(not < 0"):
        design_observer(A, C, 0.333, eps=0.1111, eta=0.1211)
    with pytest.raises(AssumptionError, match=r"A2\.4 \(A Hurwitz\)"):
        controller_procedure(A, B, 0.333, eta=1e-3)
    with pytest.raises(ValidationError, match="at most one of poles= or K1="):
        controller_procedure(A, B, 0.333, eta=1e-3, poles=[-1, -2, -3, -4], K1=np.zeros((1, 4)))


def test_unobservable_pair() -> None:
    Ah = -np.diag([1.0, 2.0, 3.0])
    Cu = np.array([[1.0, 1.0, 0.0]])
    with pytest.raises(AssumptionError, match=r"A2\.5.*rank 2 < n = 3"):
        design_observer(Ah, Cu, 0.01, eps=0.0, eta=0.01)


def test_uncontrollable_pair() -> None:
    with pytest.raises(AssumptionError, match=r"A2\.3.*rank 1 < n = 2"):
        design_state_feedback(-np.diag([1.0, 2.0]), np.array([[1.0], [0.0]]), 0.01, eta=0.01)


def test_failed_2_48_names_numbers(cfg: dict) -> None:
    oc = cfg["observer"]
    # without the similarity transformation γ = 3.33: (2.48) fails
    with pytest.raises(AssumptionError, match=r"\(2\.48\) violated: γ′² \+ η_o = 11\.2.* is not <") as ei:
        observer_procedure(A, C, 3.33, eps=oc["eps"], eta=oc["eta"], L1=np.asarray(oc["L1"]))
    assert ei.value.condition == "(2.48)"
    assert ei.value.values["lhs"] > ei.value.values["rhs"]


def test_failed_2_56(cfg: dict) -> None:
    cc = cfg["controller"]
    with pytest.raises(AssumptionError, match=r"\(2\.56\) violated"):
        controller_procedure(A, B, 3.33, eta=cc["eta"], poles=cc["poles"])


def test_eta_and_eps_ranges() -> None:
    with pytest.raises(AssumptionError, match=r"η_o > max\(ε_o, 0\)"):
        design_observer(-np.eye(2), np.eye(2), 0.1, eps=0.5, eta=0.4)
    with pytest.raises(AssumptionError, match="ε_o >= −γ²"):
        design_observer(-np.eye(2), np.eye(2), 0.1, eps=-1.0, eta=0.4)
