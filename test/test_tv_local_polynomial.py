"""Local polynomial machinery (5.41)-(5.46): checked against numpy.polynomial Taylor shifts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from lipschitz_ctl.errors import ValidationError
from lipschitz_ctl.estimation.local_polynomial import (
    LocalPolynomialBasis,
    ResettingWindow,
    basis_vector,
    basis_vector_rate,
    shift_matrix,
)


@pytest.mark.parametrize("p", [0, 1, 3, 6])
def test_shift_matrix_is_the_taylor_shift(p: int, rng: np.random.Generator) -> None:
    # f(t) = sum a_i (t - t0)^i; a_j(t_r) = f^(j)(t_r) / j! computed by numpy.polynomial (5.41).
    a = rng.normal(size=p + 1)
    t0, tr = 0.3, 0.37
    f = Polynomial(a)  # in the variable s = t - t0
    expected = np.array([f.deriv(j)(tr - t0) / math.factorial(j) if j else f(tr - t0) for j in range(p + 1)])
    np.testing.assert_allclose(shift_matrix(tr, t0, p) @ a, expected, rtol=1e-12, atol=1e-14)


def test_shift_matrix_composes_and_printed_rows(rng: np.random.Generator) -> None:
    A = shift_matrix(0.25, 0.1, 4)
    delta = 0.15
    # first two printed rows of (5.42)
    np.testing.assert_allclose(A[0], [1, delta, delta**2, delta**3, delta**4], rtol=1e-13)
    np.testing.assert_allclose(A[1], [0, 1, 2 * delta, 3 * delta**2, 4 * delta**3], rtol=1e-13)
    assert np.allclose(np.tril(A, -1), 0.0)
    np.testing.assert_allclose(shift_matrix(0.4, 0.25, 4) @ A, shift_matrix(0.4, 0.1, 4), rtol=1e-12)


def test_lambda_and_its_derivative(rng: np.random.Generator) -> None:
    basis = LocalPolynomialBasis([6, 1])
    assert basis.n_coeffs == 9 and basis.m == 2
    coeffs = rng.normal(size=9)
    t, t0 = 1.234, 1.2
    L = basis.Lambda(t, t0)
    assert L.shape == (2, 9)
    np.testing.assert_allclose(L[0, :7], basis_vector(t, t0, 6))
    np.testing.assert_allclose(L[1, 7:], basis_vector(t, t0, 1))
    assert np.all(L[0, 7:] == 0) and np.all(L[1, :7] == 0)
    np.testing.assert_allclose(basis.evaluate(coeffs, t, t0), L @ coeffs, rtol=1e-13)
    h = 1e-6
    fd = (basis.Lambda(t + h, t0) - basis.Lambda(t - h, t0)) / (2 * h)
    np.testing.assert_allclose(basis.Lambda_dot(t, t0), fd, atol=1e-8)
    np.testing.assert_allclose(basis.evaluate_rate(coeffs, t, t0), fd @ coeffs, atol=1e-7)
    np.testing.assert_allclose(basis_vector_rate(t, t0, 6), fd[0, :7], atol=1e-8)
    phi = np.array([0.7, -1.3])
    np.testing.assert_allclose(basis.regressor(t, t0, phi), L.T @ phi)


def test_B_keeps_theta_star_continuous(rng: np.random.Generator) -> None:
    # Lambda(t_r, t_r) B(t_r, t_prev) = Lambda(t_r, t_prev): the identity behind (5.55).
    basis = LocalPolynomialBasis([6, 1, 0])
    B = basis.B(0.5, 0.4)
    assert B.shape == (10, 10)
    np.testing.assert_allclose(basis.Lambda(0.5, 0.5) @ B, basis.Lambda(0.5, 0.4), rtol=1e-12, atol=1e-15)
    # and B reproduces the same function on the next window
    c = rng.normal(size=10)
    for t in (0.5, 0.53, 0.6):
        np.testing.assert_allclose(basis.evaluate(B @ c, t, 0.5), basis.evaluate(c, t, 0.4), rtol=1e-11, atol=1e-13)


def test_resetting_window_float_accumulation() -> None:
    win = ResettingWindow(0.1)
    resets = []
    t = 0.0
    for k in range(1001):
        t = k * 0.002  # same as the control loop's t_k
        r = win.advance(t)
        if r is not None:
            resets.append((k, r))
    assert len(resets) == 20
    assert [k for k, _ in resets] == [50 * (i + 1) for i in range(20)]
    np.testing.assert_allclose([r[1] for _, r in resets], [0.1 * (i + 1) for i in range(20)], atol=1e-12)
    with pytest.raises(ValidationError, match="non-decreasing"):
        win.advance(1.0)


@pytest.mark.parametrize("bad", [0.0, -0.1, float("nan")])
def test_window_must_be_positive(bad: float) -> None:
    with pytest.raises(ValidationError, match="window length T"):
        ResettingWindow(bad)


@pytest.mark.parametrize(("orders", "msg"), [([6, -1], "must be >= 0"), ([1.5], "integer"), ([], "at least one")])
def test_orders_validated(orders: list, msg: str) -> None:
    with pytest.raises(ValidationError, match=msg):
        LocalPolynomialBasis(orders)


@pytest.mark.parametrize("orders", [(1, 1, 0, 0), (6, 1), (0,), (3, 2, 5)])
def test_B_is_the_block_diagonal_of_A_and_shift_is_cached(orders: tuple[int, ...], rng: np.random.Generator) -> None:
    from scipy.linalg import block_diag

    basis = LocalPolynomialBasis(orders)
    for _ in range(50):
        t0 = float(rng.uniform(-5.0, 5.0))
        t1 = t0 + float(rng.uniform(0.0, 3.0))
        expected = block_diag(*[shift_matrix(t1, t0, p) for p in orders])  # (5.46)
        np.testing.assert_array_equal(basis.B(t1, t0), expected)
    shared = basis.shift(0.1)
    assert basis.shift(0.1) is shared and not shared.flags.writeable
    mine = basis.B(1.1, 1.0)
    mine[0, 0] = 7.0  # B returns a copy: the cache is untouched
    np.testing.assert_array_equal(basis.B(1.1, 1.0), block_diag(*[shift_matrix(1.1, 1.0, p) for p in orders]))
