"""Smooth projection (5.90)-(5.92) and the projected gradient law (5.93)."""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.errors import AssumptionError, ValidationError
from lipschitz_ctl.estimation.projection import SmoothProjection

LOWER = [1.0, -10.0, -100.0, -2000.0, -1.0, -10.0]
UPPER = [10.0, 10.0, 100.0, 2000.0, 1.0, 10.0]


def _proj(q: float = 8.0, eps: float = 0.1) -> SmoothProjection:
    return SmoothProjection.from_bounds(LOWER, UPPER, q=q, eps=eps)


def test_value_and_gradient_match_definition(rng: np.random.Generator) -> None:
    pr = _proj(q=4.0)
    th = pr.rho + 0.6 * pr.sigma * rng.uniform(-1, 1, size=6)
    z = (th - pr.rho) / pr.sigma
    assert pr.value(th) == pytest.approx((2 / 0.1) * (np.sum(np.abs(z) ** 4) - 1 + 0.1), rel=1e-13)
    h = 1e-6 * pr.sigma
    fd = np.array([(pr.value(th + h[i] * np.eye(6)[i]) - pr.value(th - h[i] * np.eye(6)[i])) / (2 * h[i])
                   for i in range(6)])
    np.testing.assert_allclose(pr.gradient(th), fd, rtol=1e-6)


def test_projection_cases_of_5_92(rng: np.random.Generator) -> None:
    pr = _proj()
    inside = pr.rho.copy()
    y = rng.normal(size=6)
    np.testing.assert_array_equal(pr.project(inside, y), y)  # P < 0
    # a point in the boundary layer 0 < P < 1 along axis 2 (d0)
    th = pr.rho.copy()
    th[2] = pr.rho[2] + pr.sigma[2] * (1 - 0.07) ** (1 / pr.q)  # sum |z|^q = 0.93 -> P = 0.6
    p_val = pr.value(th)
    assert p_val == pytest.approx(0.6, rel=1e-9)
    g = pr.gradient(th)
    outward = g / np.linalg.norm(g) + 0.3 * rng.normal(size=6)
    if g @ outward <= 0:
        outward = -outward
    out = pr.project(th, outward)
    assert g @ out == pytest.approx((1 - p_val) * (g @ outward), rel=1e-10)  # normal part scaled by 1 - P
    tangential = outward - (g @ outward) / (g @ g) * g
    np.testing.assert_allclose(out - (g @ out) / (g @ g) * g, tangential, atol=1e-12)
    np.testing.assert_array_equal(pr.project(th, -outward), -outward)  # inward: unchanged


def test_projection_does_not_increase_parameter_error_5_94(rng: np.random.Generator) -> None:
    # (theta_hat - theta)^T (Proj(theta_hat, y) - y) <= 0 for every theta with P(theta) <= 0 (5.94).
    pr = _proj(q=6.0)
    for _ in range(300):
        th_hat = pr.rho + pr.sigma * rng.uniform(-0.99, 0.99, size=6)
        if pr.value(th_hat) > 1:
            continue
        th_true = pr.rho + 0.5 * pr.sigma * rng.uniform(-1, 1, size=6) * 0.5
        assert pr.value(th_true) <= 0
        y = rng.normal(size=6) * pr.sigma
        assert (th_hat - th_true) @ (pr.project(th_hat, y) - y) <= 1e-9 * np.linalg.norm(y) * np.linalg.norm(pr.sigma)


def test_projected_gradient_keeps_estimate_in_box() -> None:
    pr = _proj()
    gamma = np.array([20.0, 20.0, 100.0, 1000.0, 5.0, 10.0])
    th = pr.check_initial([3.4, 0, 0, 0, 0, 0])
    push = np.array([5.0, 2.0, 3.0, 10.0, 1.0, 1.0])  # constant outward drive
    values = []
    for _ in range(3000):
        th = pr.step(th, gamma, push, 0.002)
        values.append(pr.value(th))
    assert pr.in_box(th)
    assert max(values) <= 1.0 + 1e-9
    assert max(values) > 0.9  # it did reach the boundary layer


def test_bad_boxes_and_initial_estimates() -> None:
    with pytest.raises(ValidationError, match=r"\(5.90\) needs sigma_i > 0: sigma\[1\] = 0"):
        SmoothProjection([0.0, 0.0], [1.0, 0.0])
    with pytest.raises(ValidationError, match=r"upper > lower: entry 0 has lower 2.0 >= upper 1.0"):
        SmoothProjection.from_bounds([2.0], [1.0])
    with pytest.raises(ValidationError, match="q >= 2"):
        SmoothProjection([0.0], [1.0], q=1.5)
    with pytest.raises(ValidationError, match="0 < eps < 1"):
        SmoothProjection([0.0], [1.0], eps=1.0)
    pr = _proj()
    with pytest.raises(AssumptionError, match=r"\(5.90\) violated: initial estimate entry 0 = 12.0 is outside"):
        pr.check_initial([12.0, 0, 0, 0, 0, 0])
    with pytest.raises(AssumptionError, match=r"\(5.91\) violated: initial estimate has P\(theta0\)"):
        pr.check_initial([9.99, 0, 0, 0, 0, 0])  # inside the box, outside {P <= 1}


def test_fast_step_equals_vector_form(rng: np.random.Generator) -> None:
    pr = _proj()
    ref = _proj()
    gamma = np.array([20.0, 20.0, 100.0, 1000.0, 5.0, 10.0])
    for _ in range(200):
        th = pr.rho + pr.sigma * rng.uniform(-0.98, 0.98, size=6) * rng.uniform(0.5, 1.0)
        y = rng.normal(size=6) * pr.sigma
        dt = rng.uniform(1e-3, 0.05)
        expected = ref.retract(th + dt * gamma * ref.project(th, y), gamma)
        np.testing.assert_allclose(pr.step(th, gamma, y, dt), expected, rtol=1e-12, atol=1e-12)
    assert pr.retractions == ref.retractions > 0


def test_retraction_never_moves_a_coordinate_with_zero_gain() -> None:
    # Regression: the old radial retraction towards rho moved every coordinate; with Gamma_1 = 0 on I0, I1
    # a d0 pushed against its bound dragged I0_hat from 3.4 towards the box centre 5.5.
    pr = _proj()
    gamma = np.array([0.0, 0.0, 3e4, 3e5, 5.0, 10.0])
    th = pr.check_initial([3.4, 0, 99.0, 0, 0.2, 1.0])
    push = np.array([50.0, 5.0, 1.0, 0.5, 0.1, 0.1])  # drives d0 out of the box
    for _ in range(500):
        th = pr.step(th, gamma, push, 0.002)
        assert pr.value(th) <= 1.0 + 1e-9
    assert pr.retractions > 0
    assert th[0] == 3.4 and th[1] == 0.0  # untouched, exactly
    assert pr.value(th) == pytest.approx(1.0, abs=1e-6)  # sits on {P = 1}, the edge of the invariant set


def test_retraction_lands_on_the_boundary_along_the_weighted_normal(rng: np.random.Generator) -> None:
    pr = _proj(q=4.0)
    w = np.array([1.0, 0.0, 2.0, 1.0, 0.5, 0.0]) * pr.sigma**2  # gains in the range of Gamma_1 / sigma^2 ~ 1
    for _ in range(50):
        z = rng.uniform(-1, 1, size=6)
        z[[1, 5]] *= 0.2  # the fixed coordinates alone stay well inside
        z *= (1.3 / np.sum(np.abs(z) ** 4)) ** 0.25  # sum |z|^q = 1.3: outside {P <= 1}
        th = pr.rho + pr.sigma * z
        out = pr.retract(th, w)
        assert pr.value(out) == pytest.approx(1.0, abs=1e-8)
        np.testing.assert_array_equal(out[[1, 5]], th[[1, 5]])
        step = (th - out)[w > 0]
        normal = (w * pr.gradient(th))[w > 0]  # straight back along W nabla P of the outside point
        np.testing.assert_allclose(step / np.linalg.norm(step), normal / np.linalg.norm(normal), atol=1e-9)
    inside = pr.rho + 0.1 * pr.sigma
    assert pr.retract(inside, w) is inside
    # very unequal weights: the weighted normal line can miss {P = 1}; the fallback still lands on it
    w_bad = np.array([1.0, 0.0, 2.0, 1.0, 0.5, 0.0])
    z = np.array([0.6, 0.05, 0.9, 0.5, -0.8, 0.02])
    z *= (1.3 / np.sum(np.abs(z) ** 4)) ** 0.25
    th = pr.rho + pr.sigma * z
    out = pr.retract(th, w_bad)
    assert pr.value(out) == pytest.approx(1.0, abs=1e-8)
    np.testing.assert_array_equal(out[[1, 5]], th[[1, 5]])


def test_retraction_impossible_when_fixed_coordinates_are_outside() -> None:
    pr = _proj()
    th = pr.rho.copy()
    th[0] = pr.rho[0] + 0.999 * pr.sigma[0]
    with pytest.raises(ValidationError, match="coordinates with zero weight give sum"):
        pr.retract(th, [0.0, 1.0, 1.0, 1.0, 1.0, 1.0])


def test_step_list_is_step_on_python_floats(rng: np.random.Generator) -> None:
    pr = _proj()
    ref = _proj()
    gamma = [20.0, 20.0, 100.0, 1000.0, 5.0, 10.0]
    for _ in range(200):
        th = pr.rho + pr.sigma * rng.uniform(-0.98, 0.98, size=6) * rng.uniform(0.5, 1.0)
        y = rng.normal(size=6) * pr.sigma
        dt = float(rng.uniform(1e-3, 0.05))
        out = pr.step_list(th.tolist(), gamma, y.tolist(), dt)
        assert isinstance(out, list) and all(isinstance(v, float) for v in out)
        np.testing.assert_array_equal(out, ref.step(th, np.array(gamma), y, dt))
        # and it is the vector form theta + dt Gamma_1 Proj(theta, y) (5.93), retracted along Gamma_1
        expected = _proj().retract(th + dt * np.array(gamma) * pr.project(th, y), gamma)
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12)
    assert pr.retractions == ref.retractions > 0


@pytest.mark.parametrize("q, eps", [(8.0, 0.1), (2.0, 0.5), (20.0, 0.01), (3.5, 0.9)])
def test_step_list_shortcut_boxes_lie_inside_the_sets_they_stand_for(q: float, eps: float,
                                                                    rng: np.random.Generator) -> None:
    # step_list skips the exact sum when theta (resp. the updated theta) lies in these boxes; that must
    # imply P < 0 (resp. P <= 1) for the sum as computed, at the corners (sum = n c^q, the worst case) too
    pr = _proj(q, eps)
    for (lo, hi), limit, strict in ((pr._inner_box, 1.0 - eps, True), (pr._target_box, 1.0 - eps / 2, False)):
        lo_a, hi_a = np.array(lo), np.array(hi)
        corners = [np.where(rng.random(6) < 0.5, lo_a, hi_a) for _ in range(64)]
        inside = [lo_a + (hi_a - lo_a) * rng.random(6) for _ in range(64)]
        for th in corners + inside:
            s = sum([abs((a - r) / sg) ** q for a, r, sg in zip(th.tolist(), pr._rho_l, pr._sig_l)])
            assert (s - 1.0 + eps < 0.0) if strict else (s <= limit)
            assert pr.value(th) < (0.0 if strict else 1.0)
        # and the boxes are not needlessly small: n c^q is within the margins (1e-6 on c, 1e-9) of the bound
        z = (hi_a - pr.rho) / pr.sigma
        assert 6 * z[0] ** q == pytest.approx(limit, rel=2e-6 * q)


def test_step_list_near_the_shortcut_boxes_equals_the_vector_form(rng: np.random.Generator) -> None:
    pr = _proj()
    gamma = [20.0, 20.0, 100.0, 1000.0, 5.0, 10.0]
    lo, hi = np.array(pr._inner_box[0]), np.array(pr._inner_box[1])
    for _ in range(300):  # points just inside and just outside the inner box, in one coordinate
        th = pr.rho + 0.5 * (hi - pr.rho) * rng.uniform(-1, 1, size=6)
        i = int(rng.integers(6))
        th[i] = (hi[i] if rng.random() < 0.5 else lo[i]) + rng.normal() * 1e-9 * pr.sigma[i]
        y = (rng.normal(size=6) * pr.sigma).tolist()
        expected = pr.retract(th + 0.002 * np.array(gamma) * pr.project(th, np.array(y)), gamma)
        np.testing.assert_allclose(pr.step_list(th.tolist(), gamma, y, 0.002), expected, rtol=1e-13, atol=1e-13)
