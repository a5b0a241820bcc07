"""Trace bounds of the solution of the Lyapunov equation (Lemma 6.4, (6.68); Remark 6.12).

Erratum (verified numerically, see the test suite): the interval printed in
(6.68), ``−tr(Q)/(2μ_M(A)) <= tr(P) <= −tr(Q)/(2μ_m(A))``, has its ends
swapped. Its own proof, (6.71)–(6.72), gives

    −tr(Q)/(2μ_m(A)) <= tr(P) <= −tr(Q)/(2μ_M(A))      for Q = Qᴴ ≥ 0,

and since μ_m <= μ_M < 0 the printed lower end is the larger one (the printed
interval is empty unless μ_m = μ_M). Example: A = diag(−1, −10), Q = I gives
tr(P) = 0.55, printed interval [1.0, 0.1], corrected [0.1, 1.0]. The printed
interval of Remark 6.12 (Q ≤ 0) is swapped the same way: the two printed
statements are each other's correct version.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...errors import AssumptionError
from ._common import PSD_RTOL, TraceBounds, as_square_any, mu_pair, semidefinite_sign

__all__ = ["lyapunov_trace_bounds"]


def lyapunov_trace_bounds(A: Any, Q: Any, *, rtol: float = PSD_RTOL) -> TraceBounds:
    """Bounds on ``tr(P)`` for ``AᴴP + PA + Q = 0`` (6.67): Lemma 6.4 (6.68), corrected.

    For ``Q = Qᴴ ≥ 0`` and ``μ_M(A) < 0``::

        −tr(Q) / (2 μ_m(A))  <=  tr(P)  <=  −tr(Q) / (2 μ_M(A)),

    and for ``Q ≤ 0`` (Remark 6.12) the same two numbers, which are then
    negative, in the other order. μ_m, μ_M are the extreme eigenvalues of
    ``(A + Aᴴ)/2``. The printed (6.68) has the two ends swapped (see the
    module docstring); this function implements the corrected statement that
    the proof (6.71)–(6.72) establishes. Both ends are attained when
    ``μ_m(A) = μ_M(A)``, i.e. ``A = aI + S`` with ``S`` skew-Hermitian
    (in particular for n = 1).

    Parameters
    ----------
    A
        Real or complex n×n matrix with ``μ_M(A) < 0`` (hence Hurwitz).
    Q
        Real symmetric / complex Hermitian n×n matrix, semi-definite.
    rtol
        Relative tolerance of the symmetry and semi-definiteness checks.

    Returns
    -------
    TraceBounds
        ``lower <= tr(P) <= upper``.

    Raises
    ------
    ValidationError
        Shapes, non-finite entries.
    AssumptionError
        ``"Lemma 6.4 (μ_M(A) < 0)"`` when ``μ_M(A) >= 0`` (with μ_M and the
        spectral abscissa of A); ``"Lemma 6.4 (Q = Qᴴ ≥ 0)"`` when Q is not
        Hermitian or is indefinite.
    """
    A = as_square_any("A", A)
    Q = as_square_any("Q", Q, n=A.shape[0])
    condition_q = "Lemma 6.4 (Q = Qᴴ ≥ 0)"
    sign = semidefinite_sign("Q", Q, condition_q, rtol=rtol)
    mu_m, mu_M = mu_pair(A)
    if not mu_M < 0:
        abscissa = float(np.max(np.linalg.eigvals(A).real))
        raise AssumptionError(
            "Lemma 6.4 (μ_M(A) < 0)",
            f"μ_M(A) = λ_max((A + Aᴴ)/2) = {mu_M:.6g} >= 0 (spectral abscissa of A: {abscissa:.6g}"
            f"{'; A is not Hurwitz' if abscissa >= 0 else ''})",
            mu_M=mu_M,
            spectral_abscissa=abscissa,
        )
    trQ = float(np.trace(Q).real)
    near = -trQ / (2.0 * mu_m)  # attained by the fastest direction
    far = -trQ / (2.0 * mu_M)
    if sign > 0:
        return TraceBounds(lower=near, upper=far)
    return TraceBounds(lower=far, upper=near)
