"""The class of systems (4.13) and the checks of Assumptions A4.4-A4.6.

The class (4.13) is::

    ẋ = M x + h u + h (d(x) + f_θᵀ(x) θ + f_zᵀ(x) z + θᵀ G_z(x) z)     (4.13a)
    ż = B_z(x) z + a_z(x)                                              (4.13b)

with x ∈ Rⁿ measured, z ∈ Rᵐ unmeasured, θ ∈ Rᵖ unknown with known signs.
:class:`AdaptiveSystem` holds the known data (M, h and the six functions as
callables of x) and validates, before anything else is built from it, the
dimensions, A4.4 (controllability of (M, h), via :func:`control.ctrb`) and
A4.6 (a sign ±1 for every θᵢ). A4.5 needs a design choice P_z and is checked
on sampled states by :func:`check_a45`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import AssumptionError, ValidationError
from ...validation import as_square, as_symmetric, as_vector

FloatArray = NDArray[np.float64]
VectorFn = Callable[[FloatArray], Any]

#: Relative tolerance used for numerical rank and sign decisions.
RANK_RTOL = 1e-10


@dataclass(frozen=True)
class AdaptiveSystem:
    """Known data of a system of class (4.13).

    Parameters
    ----------
    M, h
        The linear part ``M ∈ Rⁿˣⁿ``, ``h ∈ Rⁿ`` of (4.13a).
    d, f_theta, f_z, G_z, a_z, B_z
        Callables of the measured state ``x`` returning ``d(x) ∈ R``,
        ``f_θ(x) ∈ Rᵖ``, ``f_z(x) ∈ Rᵐ``, ``G_z(x) ∈ Rᵖˣᵐ``, ``a_z(x) ∈ Rᵐ`` and
        ``B_z(x) ∈ Rᵐˣᵐ``.
    p, m
        Number of unknown parameters θ and of unmeasured states z.
    theta_sign
        ``sgn(θᵢ)`` for i = 1..p, each +1 or -1 (A4.6).
    gz_zero, fz_zero, f_theta_zero
        Entries declared identically zero (0-based): ``(i, j)`` of ``G_z``,
        ``j`` of ``f_z``, ``i`` of ``f_θ``. Entries not declared are tested on
        sampled states by :func:`~lipschitz_ctl.design.adaptive.modified_form.build_modified_form`.
    sample_low, sample_high
        Box of states sampled for the numerical checks (default ±5 in each
        coordinate).
    n_samples, seed
        Number of sampled states and the seed of ``np.random.default_rng``.

    Raises
    ------
    ValidationError
        Inconsistent dimensions (of M, h, or of what a callable returns at a
        sampled state), a declared zero out of range or not zero on samples.
    AssumptionError
        ``"A4.4"`` if (M, h) is not controllable; ``"A4.6"`` if a sign is not ±1.
    """

    M: FloatArray
    h: FloatArray
    d: VectorFn
    f_theta: VectorFn
    f_z: VectorFn
    G_z: VectorFn
    a_z: VectorFn
    B_z: VectorFn
    p: int
    m: int
    theta_sign: FloatArray
    gz_zero: tuple[tuple[int, int], ...] = ()
    fz_zero: tuple[int, ...] = ()
    f_theta_zero: tuple[int, ...] = ()
    sample_low: FloatArray | None = None
    sample_high: FloatArray | None = None
    n_samples: int = 256
    seed: int = 0
    _samples: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        M = as_square("M", self.M)
        n = M.shape[0]
        h = as_vector("h", self.h, size=n)
        if int(self.p) < 1 or int(self.m) < 1:
            raise ValidationError(f"p and m must be >= 1, got p={self.p}, m={self.m}")
        p, m = int(self.p), int(self.m)
        sign = as_vector("theta_sign", self.theta_sign)
        if sign.shape[0] != p:
            raise ValidationError(f"theta_sign must have p={p} entries, got {sign.shape[0]}")
        bad = [i + 1 for i, s in enumerate(sign) if s not in (1.0, -1.0)]
        if bad:
            raise AssumptionError(
                "A4.6 (known sign of each θᵢ)",
                f"sgn(θ) must be +1 or -1 for every parameter; entries {bad} are {sign[np.array(bad) - 1].tolist()}",
                theta_sign=sign.tolist(),
            )
        check_a44(M, h)
        for i, j in self.gz_zero:
            if not (0 <= i < p and 0 <= j < m):
                raise ValidationError(f"gz_zero entry {(i, j)} is outside G_z of shape ({p}, {m})")
        for j in self.fz_zero:
            if not 0 <= j < m:
                raise ValidationError(f"fz_zero entry {j} is outside f_z of length {m}")
        for i in self.f_theta_zero:
            if not 0 <= i < p:
                raise ValidationError(f"f_theta_zero entry {i} is outside f_θ of length {p}")
        low = -5.0 * np.ones(n) if self.sample_low is None else as_vector("sample_low", self.sample_low, size=n)
        high = 5.0 * np.ones(n) if self.sample_high is None else as_vector("sample_high", self.sample_high, size=n)
        if np.any(high < low):
            raise ValidationError(f"sample box is empty: sample_high {high.tolist()} < sample_low {low.tolist()}")
        if int(self.n_samples) < 1:
            raise ValidationError(f"n_samples must be >= 1, got {self.n_samples}")
        rng = np.random.default_rng(int(self.seed))
        samples = np.vstack([np.zeros(n), low, high, rng.uniform(low, high, size=(int(self.n_samples), n))])
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "h", h)
        object.__setattr__(self, "p", p)
        object.__setattr__(self, "m", m)
        object.__setattr__(self, "theta_sign", sign)
        object.__setattr__(self, "sample_low", low)
        object.__setattr__(self, "sample_high", high)
        object.__setattr__(self, "_samples", samples)
        # Shapes at one state, then declared zeros on every sample.
        self.evaluate(samples[-1])
        self._check_declared_zeros()

    @property
    def n(self) -> int:
        """Dimension of the measured state x."""
        return int(self.M.shape[0])

    @property
    def samples(self) -> FloatArray:
        """Sampled states used by the numerical checks, shape ``(N, n)`` (origin and box corners first)."""
        return self._samples.copy()

    def evaluate(self, x: FloatArray, *, check: bool = True) -> dict[str, FloatArray]:
        """Evaluate the six known functions of (4.13) at ``x`` with shape checks.

        With ``check=False`` (the runtime path, after the construction-time
        check) values are only reshaped, not validated.

        Returns
        -------
        dict
            ``d`` (shape ``()``), ``f_theta`` (p), ``f_z`` (m), ``G_z`` (p, m),
            ``a_z`` (m), ``B_z`` (m, m).

        Raises
        ------
        ValidationError
            If a callable returns the wrong shape or a non-finite value.
        """
        p, m = self.p, self.m
        expected: dict[str, tuple[int, ...]] = {
            "d": (),
            "f_theta": (p,),
            "f_z": (m,),
            "G_z": (p, m),
            "a_z": (m,),
            "B_z": (m, m),
        }
        out: dict[str, FloatArray] = {}
        if not check:
            for name, shape in expected.items():
                out[name] = np.asarray(getattr(self, name)(x), dtype=float).reshape(shape)
            return out
        for name, shape in expected.items():
            fn = getattr(self, name)
            value = np.asarray(fn(x), dtype=float)
            if value.shape != shape:
                # Vectors and scalars may come in any layout of the right size; a
                # matrix only as a vector when one of its dimensions is 1.
                flat_ok = len(shape) <= 1 or (value.ndim == 1 and 1 in shape)
                if value.size == int(np.prod(shape)) and flat_ok:
                    value = value.reshape(shape)
                else:
                    raise ValidationError(
                        f"{name}(x) must have shape {shape} (p={p}, m={m}), "
                        f"got {value.shape} at x={np.asarray(x).tolist()}"
                    )
            if not np.all(np.isfinite(value)):
                raise ValidationError(f"{name}(x) is not finite at x={np.asarray(x).tolist()}: {value.tolist()}")
            out[name] = value
        return out

    def _check_declared_zeros(self) -> None:
        # (name, family, index) of every declared zero.
        declared: list[tuple[str, str, tuple[int, ...]]] = []
        declared += [(f"G_z[{i},{j}]", "G_z", (i, j)) for i, j in self.gz_zero]
        declared += [(f"f_z[{j}]", "f_z", (j,)) for j in self.fz_zero]
        declared += [(f"f_theta[{i}]", "f_theta", (i,)) for i in self.f_theta_zero]
        if not declared:
            return
        worst = dict.fromkeys((name for name, _, _ in declared), 0.0)
        for x in self._samples:
            vals = self.evaluate(x)
            for name, family, idx in declared:
                worst[name] = max(worst[name], abs(float(vals[family][idx])))
        bad = {k: v for k, v in worst.items() if v > 0.0}
        if bad:
            raise ValidationError(
                "entries declared identically zero are not zero on the sampled states: "
                + ", ".join(f"{k} (max |value| {v:.3g})" for k, v in bad.items())
            )


def check_a44(M: FloatArray, h: FloatArray) -> float:
    """Check A4.4: the pair (M, h) of (4.13a) is controllable.

    The controllability matrix comes from :func:`control.ctrb`; its rank is
    decided by the smallest singular value relative to the largest.

    Returns
    -------
    float
        ``σ_min / σ_max`` of the controllability matrix.

    Raises
    ------
    AssumptionError
        ``"A4.4"`` with the rank and the singular values when (M, h) is not controllable.
    """
    n = M.shape[0]
    import control  # lazily: python-control pulls in scipy.signal and matplotlib (~1.2 s of imports)

    C = np.asarray(control.ctrb(M, h.reshape(n, 1)), dtype=float)
    sv = np.linalg.svd(C, compute_uv=False)
    ratio = float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0
    rank = int(np.sum(sv > RANK_RTOL * max(sv[0], np.finfo(float).tiny)))
    if rank < n:
        raise AssumptionError(
            "A4.4 (controllability of (M, h))",
            f"rank of the controllability matrix [h, Mh, ..] is {rank} < n = {n}; "
            f"singular values {np.array2string(sv, precision=3)}",
            rank=rank,
            n=n,
            singular_values=sv.tolist(),
        )
    return ratio


@dataclass(frozen=True)
class A45Report:
    """Result of the sampled check of A4.5.

    Attributes
    ----------
    margin
        ``min_x λ_min(-(B_zᵀP_z + P_zB_z))`` over the samples: A4.5 holds on
        the samples with ``Q_z = margin·I`` when ``margin >= 0``.
    worst_x
        The sampled state where the margin is attained.
    max_violation
        ``max_x λ_max(B_zᵀP_z + P_zB_z + Q_z)`` (≤ 0 when A4.5 holds with the given Q_z).
    n_samples
        Number of states checked.
    """

    margin: float
    worst_x: FloatArray
    max_violation: float
    n_samples: int

    def as_dict(self) -> dict[str, Any]:
        return {
            "margin": self.margin,
            "worst_x": self.worst_x.tolist(),
            "max_violation": self.max_violation,
            "n_samples": self.n_samples,
        }


def lyapunov_margin(
    B_of_x: Callable[[FloatArray], FloatArray],
    P_z: FloatArray,
    samples: Sequence[FloatArray] | FloatArray,
    Q_z: FloatArray | None = None,
    *,
    condition: str = "A4.5",
) -> A45Report:
    """Sampled check of ``B(x)ᵀP + P B(x) ≤ -Q`` (A4.5 for B_z, A4.5' for B).

    Parameters
    ----------
    B_of_x
        ``x -> B(x)`` (square, the order of ``P_z``).
    P_z
        Symmetric positive definite candidate.
    samples
        States at which the inequality is tested.
    Q_z
        Positive semidefinite right-hand side; ``None`` means ``Q_z = 0``.
    condition
        Name used in the error.

    Raises
    ------
    AssumptionError
        If ``P_z`` is not positive definite, ``Q_z`` not positive semidefinite,
        or the inequality fails at a sample (the worst state and eigenvalue are given).
    """
    P = as_symmetric("P_z", P_z)
    k = P.shape[0]
    eigP = np.linalg.eigvalsh(P)
    if eigP[0] <= 0:
        raise AssumptionError(condition, f"P_z must be positive definite; its smallest eigenvalue is {eigP[0]:.3g}")
    Q = np.zeros((k, k)) if Q_z is None else as_symmetric("Q_z", Q_z, n=k)
    eigQ = np.linalg.eigvalsh(Q)
    scale = max(1.0, float(np.max(np.abs(eigP))))
    if eigQ[0] < -RANK_RTOL * max(1.0, float(np.max(np.abs(eigQ)))):
        raise AssumptionError(condition, f"Q_z must be positive semidefinite; its smallest eigenvalue is {eigQ[0]:.3g}")
    margin = np.inf
    worst = np.asarray(samples[0], dtype=float)
    violation = -np.inf
    worst_violation_x = worst
    count = 0
    b_norm = 0.0
    for x in samples:
        B = np.asarray(B_of_x(np.asarray(x, dtype=float)), dtype=float)
        if B.shape != (k, k):
            raise ValidationError(f"B(x) must be {k}x{k} like P_z, got shape {B.shape}")
        b_norm = max(b_norm, float(np.linalg.norm(B, 2)))
        S = B.T @ P + P @ B
        lam = float(-np.linalg.eigvalsh(S)[-1])
        if lam < margin:
            margin, worst = lam, np.asarray(x, dtype=float)
        viol = float(np.linalg.eigvalsh(S + Q)[-1])
        if viol > violation:
            violation, worst_violation_x = viol, np.asarray(x, dtype=float)
        count += 1
    tol = 1e-10 * scale * max(1.0, b_norm)
    if violation > tol:
        raise AssumptionError(
            condition,
            f"B(x)ᵀP_z + P_zB(x) ≤ -Q_z fails on the samples: λ_max(BᵀP_z + P_zB + Q_z) = {violation:.4g} > 0 "
            f"at x = {np.array2string(worst_violation_x, precision=4)} ({count} states checked)",
            max_violation=violation,
            worst_x=worst_violation_x.tolist(),
        )
    return A45Report(margin=float(margin), worst_x=worst, max_violation=float(violation), n_samples=count)


def check_a45(system: AdaptiveSystem, P_z: Any, Q_z: Any | None = None) -> A45Report:
    """Check A4.5, ``B_zᵀ(x)P_z + P_zB_z(x) ≤ -Q_z``, on the system's sampled states.

    A numerical check, not a proof: the inequality is tested at the states of
    :attr:`AdaptiveSystem.samples` (origin, box corners and uniform samples).

    Raises
    ------
    ValidationError
        If ``P_z`` is not m×m.
    AssumptionError
        ``"A4.5"`` as in :func:`lyapunov_margin`.
    """
    P = as_square("P_z", P_z, n=system.m)
    return lyapunov_margin(lambda x: system.evaluate(x)["B_z"], P, system.samples, Q_z, condition="A4.5")
