"""The CAREX benchmark collection as scipy's own test suite uses it (data module, no solver here).

Provenance
----------
The 20 real cases of ``TestSolveContinuousAre.cases`` in
``scipy/linalg/tests/test_solvers.py`` (scipy git commit
3dbf660a919b1479cdf30d533176053b428d08d3; the cases date from commit
39499601a7cb64de59ce2cb41b6e2c50fccce09d, 2016), which takes them, "with
default parameters", from

    P. Benner, A. J. Laub, V. Mehrmann, "A Collection of Benchmark Examples
    for the Numerical Solution of Algebraic Riccati Equations II:
    Continuous-Time Case", Tech. Report SPC 95_23, TU Chemnitz-Zwickau, 1995.

The small matrices below are transcribed from that file literally (same
expressions); the five larger cases are scipy's ``data/carex_{6,15,18,19,20}_data.npz``
copied byte for byte into ``benchmarks/data/carex/`` (SHA-256 checked on load).
scipy is BSD-3-Clause licensed (Copyright (c) 2001-2002 Enthought, Inc.
2003, SciPy Developers). ``scipy_known_failure`` is scipy's own ``knownfailure``
label for the case (its test xfails those).

Each case is the CARE ``AᵀX + XA − XBR⁻¹BᵀX + Q = 0``; in the thesis's sign
convention (2.4) that is ``solve_are(A, -G, Q)`` with ``G = BR⁻¹Bᵀ``
(:meth:`CarexCase.G`).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from scipy.linalg import block_diag

DATA_DIR = Path(__file__).resolve().parent / "data" / "carex"

SHA256 = {
    6: "1b2a0736b541ebf5c4b9b4c00d6dab281e73c9fb9913c6e2581a781b37b602f9",
    15: "13f3e1491a876bbf59d7ea10ad29c1f9b5996a2ab99216f31d5bfcd659012c1e",
    18: "59f839467f2752b7df6fb6d4094396edd32a5929b764f7ffa1e6666431e6cac6",
    19: "38e8fc7b041df0b23d7e5ca15ead1a065e6467611ef9a848cc7db93f80adfd87",
    20: "14e222d34a7118c7284a1675c6feceee77b84df951a5c6ba2a5ee9ff3054fa1d",
}

# Acceptance criterion of the benchmark (issue 14): relative residual below this.
RESIDUAL_TARGET = 1e-10


@dataclass(frozen=True)
class CarexCase:
    """One CAREX case: ``index`` is scipy's test-case number (0..19), ``carex`` the collection's number."""

    index: int
    carex: int
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    scipy_known_failure: str | None

    @property
    def n(self) -> int:
        return int(self.A.shape[0])

    def G(self) -> np.ndarray:
        """``G = B R⁻¹ Bᵀ`` (symmetrized), the quadratic term of the CARE."""
        G = self.B @ np.linalg.solve(self.R, self.B.T)
        return np.asarray((G + G.T) / 2, dtype=float)


def relative_residual(A: np.ndarray, G: np.ndarray, Q: np.ndarray, X: np.ndarray) -> float:
    """``‖AᵀX + XA − XGX + Q‖₁ / (‖Q‖₁ + ‖X‖₁(2‖A‖₁ + ‖G‖₁‖X‖₁))`` (1-norms), the benchmark's criterion."""
    res = A.T @ X + X @ A - X @ G @ X + Q
    nX = float(np.linalg.norm(X, 1))
    scale = float(np.linalg.norm(Q, 1)) + nX * (2 * float(np.linalg.norm(A, 1)) + float(np.linalg.norm(G, 1)) * nX)
    return float(np.linalg.norm(res, 1)) / max(scale, np.finfo(float).tiny)


def _load(number: int) -> dict[str, np.ndarray]:
    path = DATA_DIR / f"carex_{number}_data.npz"
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if digest != SHA256[number]:
        raise RuntimeError(f"{path}: SHA-256 {digest} differs from scipy's file {SHA256[number]}")
    with np.load(path) as f:
        return {k: np.asarray(v, dtype=float) for k, v in f.items()}


def _case(index: int, carex: int, a: object, b: object, q: object, r: object, known: str | None) -> CarexCase:
    return CarexCase(index, carex, np.atleast_2d(np.asarray(a, dtype=float)),
                     np.atleast_2d(np.asarray(b, dtype=float)), np.atleast_2d(np.asarray(q, dtype=float)),
                     np.atleast_2d(np.asarray(r, dtype=float)), known)


@cache
def cases() -> tuple[CarexCase, ...]:
    """The 20 cases in scipy's order (index 0..19)."""
    mat6, mat15, mat18, mat19, mat20 = (_load(k) for k in (6, 15, 18, 19, 20))

    def npz(index: int, carex: int, m: dict[str, np.ndarray], known: str | None) -> CarexCase:
        return _case(index, carex, m["A"], m["B"], m["Q"], m["R"], known)

    sym3 = np.array([[1.0, -2.0, -2.0], [-2.0, 1.0, -2.0], [-2.0, -2.0, 1.0]])
    return (
        _case(0, 1, np.diag([1.0], 1), [[0], [1]], block_diag(1.0, 2.0), 1, None),
        _case(1, 2, [[4, 3], [-4.5, -3.5]], [[1], [-1]], [[9, 6], [6, 4.0]], 1, None),
        _case(2, 3,
              [[0, 1, 0, 0], [0, -1.89, 0.39, -5.53], [0, -0.034, -2.98, 2.43], [0.034, -0.0011, -0.99, -0.21]],
              [[0, 0], [0.36, -1.6], [-0.95, -0.032], [0.03, 0]],
              [[2.313, 2.727, 0.688, 0.023], [2.727, 4.271, 1.148, 0.323], [0.688, 1.148, 0.313, 0.102],
               [0.023, 0.323, 0.102, 0.083]],
              np.eye(2), None),
        _case(3, 4,
              [[-0.991, 0.529, 0, 0, 0, 0, 0, 0],
               [0.522, -1.051, 0.596, 0, 0, 0, 0, 0],
               [0, 0.522, -1.118, 0.596, 0, 0, 0, 0],
               [0, 0, 0.522, -1.548, 0.718, 0, 0, 0],
               [0, 0, 0, 0.922, -1.64, 0.799, 0, 0],
               [0, 0, 0, 0, 0.922, -1.721, 0.901, 0],
               [0, 0, 0, 0, 0, 0.922, -1.823, 1.021],
               [0, 0, 0, 0, 0, 0, 0.922, -1.943]],
              np.array([[3.84, 4.00, 37.60, 3.08, 2.36, 2.88, 3.08, 3.00],
                        [-2.88, -3.04, -2.80, -2.32, -3.32, -3.82, -4.12, -3.96]]).T * 0.001,
              [[1.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.1],
               [0.0, 1.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
               [0.0, 0.0, 1.0, 0.0, 0.0, 0.5, 0.0, 0.0],
               [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
               [0.5, 0.1, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
               [0.0, 0.0, 0.5, 0.0, 0.0, 0.1, 0.0, 0.0],
               [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0],
               [0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1]],
              np.eye(2), None),
        _case(4, 5,
              [[-4.019, 5.120, 0., 0., -2.082, 0., 0., 0., 0.870],
               [-0.346, 0.986, 0., 0., -2.340, 0., 0., 0., 0.970],
               [-7.909, 15.407, -4.069, 0., -6.450, 0., 0., 0., 2.680],
               [-21.816, 35.606, -0.339, -3.870, -17.800, 0., 0., 0., 7.390],
               [-60.196, 98.188, -7.907, 0.340, -53.008, 0., 0., 0., 20.400],
               [0, 0, 0, 0, 94.000, -147.200, 0., 53.200, 0.],
               [0, 0, 0, 0, 0, 94.000, -147.200, 0, 0],
               [0, 0, 0, 0, 0, 12.800, 0.000, -31.600, 0],
               [0, 0, 0, 0, 12.800, 0.000, 0.000, 18.800, -31.600]],
              [[0.010, -0.011, -0.151], [0.003, -0.021, 0.000], [0.009, -0.059, 0.000], [0.024, -0.162, 0.000],
               [0.068, -0.445, 0.000], [0.000, 0.000, 0.000], [0.000, 0.000, 0.000], [0.000, 0.000, 0.000],
               [0.000, 0.000, 0.000]],
              np.eye(9), np.eye(3), None),
        npz(5, 6, mat6, None),
        _case(6, 7, [[1, 0], [0, -2.0]], [[1e-6], [0]], np.ones((2, 2)), 1.0, "Bad residual accuracy"),
        _case(7, 8, block_diag(-0.1, -0.02), [[0.100, 0.000], [0.001, 0.010]], [[100, 1000], [1000, 10000]],
              np.ones((2, 2)) + block_diag(1e-6, 0), None),
        _case(8, 9, [[0, 1e6], [0, 0]], [[0], [1.0]], np.eye(2), 1.0, None),
        _case(9, 10, [[1.0000001, 1], [1.0, 1.0000001]], np.eye(2), np.eye(2), np.eye(2), None),
        _case(10, 11, [[3, 1.0], [4, 2]], [[1], [1]], [[-11, -5], [-5, -2.0]], 1.0, None),
        _case(11, 12,
              np.array([[7000000.0, 2000000.0, -0.0], [2000000.0, 6000000.0, -2000000.0],
                        [0.0, -2000000.0, 5000000.0]]) / 3,
              np.eye(3), sym3 @ np.diag([1e-6, 1, 1e6]) @ sym3 / 9, np.eye(3) * 1e6, "Bad Residual Accuracy"),
        _case(12, 13,
              [[0, 0.4, 0, 0], [0, 0, 0.345, 0], [0, -0.524e6, -0.465e6, 0.262e6], [0, 0, 0, -1e6]],
              np.array([[0, 0, 0, 1e6]]).T, np.diag([1, 0, 1, 0]), 1.0, None),
        _case(13, 14,
              [[-1e-6, 1, 0, 0], [-1, -1e-6, 0, 0], [0, 0, 1e-6, 1], [0, 0, -1, 1e-6]],
              np.ones((4, 1)), np.ones((4, 4)), 1.0, None),
        npz(14, 15, mat15, None),
        _case(15, 16,
              np.eye(64, 64, k=-1) + np.eye(64, 64) * (-2.0) + np.rot90(block_diag(1, np.zeros((62, 62)), 1))
              + np.eye(64, 64, k=1),
              np.eye(64), np.eye(64), np.eye(64), None),
        _case(16, 17, np.diag(np.ones((20,)), 1), np.flipud(np.eye(21, 1)), np.eye(21, 1) * np.eye(21, 1).T, 1,
              "Bad Residual Accuracy"),
        npz(17, 18, mat18, None),
        npz(18, 19, mat19, "Bad Residual Accuracy"),
        npz(19, 20, mat20, "Bad Residual Accuracy"),
    )
