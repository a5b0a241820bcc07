"""Gains of Theorem 4.1: c (Remark 4.1), P of (4.39), Γ, and the tracking term of (4.54)."""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.design.adaptive import (
    SinusoidReference,
    build_modified_form,
    design_feedback,
    gamma_matrix,
    implied_Q,
    reference_feedforward,
)
from lipschitz_ctl.errors import AssumptionError, ValidationError
from lipschitz_ctl.models.lugre_link import LuGreLink
from lipschitz_ctl.scenarios.adaptive import lugre_system

M2 = np.array([[0.0, 1.0], [0.0, 0.0]])


def test_placed_poles_and_lyapunov_residual():
    M = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, -2.0, 0.5]])
    h = np.array([0.0, 0.0, 1.0])
    Q = np.diag([1.0, 2.0, 3.0])
    fb = design_feedback(M, h, Q, poles=[-1.0, -2.0, -3.0])
    Ac = M - np.outer(h, fb.c)
    assert np.sort(np.linalg.eigvals(Ac).real) == pytest.approx([-3.0, -2.0, -1.0], abs=1e-9)
    assert np.linalg.norm(Ac.T @ fb.P + fb.P @ Ac + Q) < 1e-10 * np.linalg.norm(Q)
    assert np.all(np.linalg.eigvalsh(fb.P) > 0)


def test_example_4_3_printed_gains_give_the_printed_p():
    # c = 3.4 [2500, 100] and P = [[626.25, 0.01], [0.01, 0.2501]] as printed; (4.39) with Q = 50 I.
    h = np.array([0.0, 1.0 / 3.4])
    c = 3.4 * np.array([2500.0, 100.0])
    P_printed = np.array([[626.25, 0.01], [0.01, 0.2501]])
    assert implied_Q(M2, h, c, P_printed) == pytest.approx(50.0 * np.eye(2), abs=1e-9)
    fb = design_feedback(M2, h, 50.0 * np.eye(2), c=c)
    assert fb.P == pytest.approx(P_printed, rel=1e-12, abs=1e-12)
    assert fb.closed_loop_eigenvalues.real == pytest.approx([-50.0, -50.0], abs=1e-4)


def test_bad_gains_are_refused():
    h = np.array([0.0, 1.0])
    with pytest.raises(AssumptionError, match=r"\(4.39\) violated: M - h cᵀ must be Hurwitz.*spectral abscissa"):
        design_feedback(M2, h, np.eye(2), c=[-1.0, 2.0])
    with pytest.raises(AssumptionError, match=r"Q must be positive definite; its smallest eigenvalue is -1"):
        design_feedback(M2, h, -np.eye(2), c=[1.0, 2.0])
    with pytest.raises(ValidationError, match=r"exactly one of c"):
        design_feedback(M2, h, np.eye(2))
    with pytest.raises(AssumptionError, match=r"requested poles must have negative real parts"):
        design_feedback(M2, h, np.eye(2), poles=[1.0, -1.0])


def test_gamma_restricted_to_estimated_entries():
    form = build_modified_form(lugre_system(LuGreLink(), {}))
    assert gamma_matrix(form, 5.0) == pytest.approx(5.0 * np.eye(3))
    assert gamma_matrix(form, [1.0, 2.0, 3.0]) == pytest.approx(np.diag([1.0, 2.0, 3.0]))
    with pytest.raises(ValidationError, match=r"Gamma must be symmetric positive definite"):
        gamma_matrix(form, [1.0, -2.0, 3.0])
    with pytest.raises(ValidationError, match=r"Gamma diagonal must have 3"):
        gamma_matrix(form, [1.0, 2.0])


def test_tracking_term_is_the_inertia_feedforward():
    J = 3.4
    h = np.array([0.0, 1.0 / J])
    ref = SinusoidReference(1.0, 0.4 * np.pi)
    for t in (0.0, 0.3, 1.7, 4.2):
        sdd = -((0.4 * np.pi) ** 2) * np.sin(0.4 * np.pi * t)
        # h w = M x_d - ẋ_d  =>  w = -J s̈_d
        assert reference_feedforward(M2, h, ref.state(t), ref.rate(t)) == pytest.approx(-J * sdd, abs=1e-12)
    with pytest.raises(AssumptionError, match=r"\(4.54\) matching violated: .*not in the span of h"):
        reference_feedforward(M2, h, np.array([0.0, 1.0]), np.array([0.0, 0.0]))
