"""δ(M, N) (Def. 2.1) against the thesis and an independent grid-plus-refinement computation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from lipschitz_ctl.design.delta import delta, delta_details, delta_hamiltonian
from lipschitz_ctl.errors import ValidationError


def smin(M: np.ndarray, N: np.ndarray, w: float) -> float:
    n = M.shape[0]
    return float(np.linalg.svd(np.vstack([1j * w * np.eye(n) - M, N]), compute_uv=False)[-1])


def reference_delta(M: np.ndarray, N: np.ndarray) -> float:
    """Dense grid over ω (plus the eigenvalue frequencies), then Brent around the best points."""
    eig_w = np.abs(np.linalg.eigvals(M).imag)
    wmax = 2.0 * (np.linalg.norm(M, 2) + np.linalg.norm(N, 2)) + eig_w.max()
    grid = np.unique(np.concatenate([np.linspace(0.0, wmax, 3000), eig_w]))
    vals = np.array([smin(M, N, w) for w in grid])
    best = float(vals.min())
    for i in np.argsort(vals)[:8]:
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        if hi > lo:
            r = minimize_scalar(lambda w: smin(M, N, w), bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-13})
            best = min(best, float(r.fun))
    return best


def random_pair(rng: np.random.Generator, n: int, kind: str) -> tuple[np.ndarray, np.ndarray]:
    p = int(rng.integers(1, 4))
    M = rng.standard_normal((n, n))
    if kind == "stable":
        M -= (np.max(np.linalg.eigvals(M).real) + rng.uniform(0.1, 1.0)) * np.eye(n)
    elif kind == "unstable":
        M += (abs(np.max(np.linalg.eigvals(M).real)) + rng.uniform(0.1, 1.0)) * np.eye(n)
    N = rng.standard_normal((p, n))
    if kind == "near_uncontrollable":
        # a lightly damped mode that N almost does not see
        w0 = rng.uniform(0.5, 3.0)
        S = rng.standard_normal((n, n)) + n * np.eye(n)
        D = np.diag(-rng.uniform(0.5, 2.0, n))
        D[:2, :2] = [[-1e-3, w0], [-w0, -1e-3]]
        M = S @ D @ np.linalg.inv(S)
        V = S[:, :2]  # real basis of the mode's invariant subspace
        N = N - N @ V @ np.linalg.pinv(V)
        N += 1e-5 * rng.standard_normal(N.shape)
    return M, N


def test_example_2_1_values_match_thesis() -> None:
    """Both δ's of Example 2.1 to 4 significant digits (printed 0.8389 and 0.3552)."""
    A = np.array([[0, 1, 0, 0], [-48.6, -1.25, 48.6, 0], [0, 0, 0, 1], [19.5, 0, -19.5, 0]])
    C = np.eye(2, 4)
    B = np.array([[0.0], [21.6], [0], [0]])
    L1 = np.array([[9.3275, 1.0], [-48.7804, 22.1136], [-0.0524, 3.1994], [19.4066, -0.9032]])
    T = np.diag([1, 1, 1, 10.0])
    Ti = np.linalg.inv(T)
    Ao, Co = Ti @ (A - L1 @ C) @ T, C @ T
    d_o = delta(Ao, np.sqrt(0.333**2 + 0.1111) / np.linalg.norm(Co, 2) * Co)
    assert f"{d_o:.4g}" == "0.8389"
    import control

    K1 = control.place(A, B, [-5.8989, -5.6390, -4.9245, -8.9109])
    Ac, Bc = Ti @ (A - B @ K1) @ T, Ti @ B
    d_c = delta(Ac.T, np.sqrt(0.333**2 + 3.7947e-4) / np.linalg.norm(Bc, 2) * Bc.T)
    assert f"{d_c:.4g}" == "0.3552"
    assert d_o == pytest.approx(reference_delta(Ao, np.sqrt(0.333**2 + 0.1111) / np.linalg.norm(Co, 2) * Co),
                                rel=1e-8)


@pytest.mark.parametrize("kind", ["stable", "unstable", "general", "near_uncontrollable"])
def test_levelset_matches_dense_reference(kind: str) -> None:
    rng = np.random.default_rng({"stable": 1, "unstable": 2, "general": 3, "near_uncontrollable": 4}[kind])
    for n in (2, 3, 5, 8, 13, 21, 30):
        M, N = random_pair(rng, n, kind)
        ref = reference_delta(M, N)
        res = delta_details(M, N)
        assert res.delta == pytest.approx(ref, rel=1e-8, abs=1e-14), (kind, n)
        # the reported ω attains δ, and the certified lower bound is consistent
        assert smin(M, N, res.omega) == pytest.approx(res.delta, rel=1e-8, abs=1e-14)
        assert res.lower <= res.delta
        if kind == "near_uncontrollable":
            assert res.delta < 1e-3


def test_bisection_agrees_and_lemma_2_2_holds(rng: np.random.Generator) -> None:
    for n in (3, 6, 10):
        M = rng.standard_normal((n, n))
        N = rng.standard_normal((2, n))
        lv = delta(M, N)
        bi = delta(M, N, method="bisection")
        assert bi == pytest.approx(lv, rel=1e-8)
        # Lemma 2.2: H_γ hyperbolic just below δ, not just above
        below = np.linalg.eigvals(delta_hamiltonian(M, N, 0.99 * lv))
        above = np.linalg.eigvals(delta_hamiltonian(M, N, 1.01 * lv))
        assert np.min(np.abs(below.real)) > 1e-8
        assert np.min(np.abs(above.real)) < 1e-8


def test_remark_2_5_delta_can_exceed_norm_of_A() -> None:
    """δ(A, C) > ||A|| is possible (Remark 2.5), so ||A|| is no valid upper bound."""
    A = np.array([[-0.1]])
    C = np.array([[5.0]])
    d = delta(A, C)
    assert d > np.linalg.norm(A, 2)
    assert d == pytest.approx(np.hypot(0.1, 5.0), rel=1e-12)  # min at ω = 0 for scalar A


def test_unobservable_imaginary_mode_gives_zero() -> None:
    A = np.array([[0.0, 1.0], [-1.0, 0.0]])
    C = np.zeros((1, 2))
    assert delta(A, C) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("M", "N", "match"),
    [
        (np.ones((2, 3)), np.ones((1, 3)), "square"),
        (np.eye(3), np.ones((1, 2)), "as many columns"),
        (np.array([[np.nan, 0], [0, 1]]), np.ones((1, 2)), "non-finite"),
        (np.eye(2), np.ones(2), "2-D"),
    ],
)
def test_bad_input(M: np.ndarray, N: np.ndarray, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        delta(M, N)


def test_bad_tolerance() -> None:
    with pytest.raises(ValidationError, match="tol"):
        delta(np.eye(2), np.eye(2), tol=0.0)


def test_public_api_from_the_design_package() -> None:
    import lipschitz_ctl.design as design

    assert design.delta(np.array([[-1.0]]), np.array([[0.0]])) == pytest.approx(1.0, rel=1e-12)
    for name in design.__all__:
        assert callable(getattr(design, name)), name
