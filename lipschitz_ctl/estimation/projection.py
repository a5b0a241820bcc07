"""Smooth projection onto a box of parameters (5.90)-(5.92) and the projected gradient law (5.93).

The set ``Pi = {theta : |theta_i - rho_i| < sigma_i}`` (5.90) is approached from
inside by the convex function (5.91)::

    P(theta) = (2 / eps) [ sum_i |(theta_i - rho_i) / sigma_i|^q - 1 + eps ],

negative deep inside, 0 on {sum = 1 - eps} and 1 on {sum = 1 - eps / 2};
the projection (5.92) removes the outward normal component of the update
gradually, by the factor P, between those two surfaces, so the continuous-time
law keeps theta in {P <= 1}, which lies strictly inside the box.

Discrete time: the laws here are integrated by explicit Euler at the control
period. A finite step can overshoot {P <= 1} slightly, and (5.93) as printed
multiplies the projected vector by Gamma_1, which for a non-scalar Gamma_1 can
re-introduce an outward component. :meth:`SmoothProjection.retract` therefore
pulls a point that ended outside {P <= 1} back onto {P = 1} along the
Gamma_1-weighted outward normal, theta - lambda Gamma_1 nabla P (lambda >= 0 by
Newton's method on the convex function of lambda), a no-op in the
continuous-time limit. Weighting by Gamma_1 keeps every coordinate with a zero
gain exactly where it is, and the normal direction moves mainly the coordinates
that are near their own bounds. (A radial retraction towards rho, used before,
moved every coordinate in proportion to its distance from the box centre: with
Gamma_1 = 0 on I0, I1 a d0 at its bound dragged I0_hat from 3.4 to 4.4 over the
30-s Megatorque run.) The number of corrections is counted so runs can report it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from operator import le
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import AssumptionError, ValidationError
from ..validation import as_vector, finite_scalar

FloatArray = NDArray[np.float64]

__all__ = ["SmoothProjection"]

#: Relative margin of :meth:`SmoothProjection.step_list`'s shortcut bound on sum |z_i|^q. The computed sum of n
#: rounded powers exceeds the exact one by at most ~(n + 2) units in the last place (1e-16 relative each), so a
#: bound this far below a threshold decides the comparison exactly as the full sum would.
_SAFE = 1e-9


class SmoothProjection:
    """The smooth projection Proj(theta, y) of (5.92) for the box (5.90).

    Parameters
    ----------
    rho
        Box centres rho_i.
    sigma
        Box half-widths sigma_i (> 0).
    q
        Exponent of (5.91), q >= 2.
    eps
        Width parameter of (5.91), 0 < eps < 1.

    Raises
    ------
    ValidationError
        If sigma_i <= 0, q < 2, eps not in (0, 1) or the shapes differ.
    """

    def __init__(self, rho: Any, sigma: Any, *, q: float = 8.0, eps: float = 0.1) -> None:
        r = as_vector("rho", rho)
        s = as_vector("sigma", sigma, size=r.size)
        bad = np.flatnonzero(s <= 0)
        if bad.size:
            raise ValidationError(
                f"(5.90) needs sigma_i > 0: sigma[{int(bad[0])}] = {float(s[bad[0]])} (all bad: {bad.tolist()})"
            )
        qv = finite_scalar("q", q)
        if qv < 2:
            raise ValidationError(f"(5.91) needs q >= 2, got q = {qv}")
        ev = finite_scalar("eps", eps)
        if not 0.0 < ev < 1.0:
            raise ValidationError(f"(5.91) needs 0 < eps < 1, got eps = {ev}")
        self.rho = r
        self.sigma = s
        self.q = qv
        self.eps = ev
        self.n = r.size
        self.retractions = 0
        self._rho_l: list[float] = r.tolist()
        self._sig_l: list[float] = s.tolist()
        # constants of the per-tick path (step_list), computed as the expressions they replace
        self._q_minus_1 = qv - 1.0
        self._two_over_eps = 2.0 / ev
        self._two_q_over_eps = (2.0 / ev) * qv
        self._target = 1.0 - 0.5 * ev
        # step_list's shortcuts: boxes |theta_i - rho_i| <= c sigma_i with n c^q safely below 1 - eps (P < 0)
        # and 1 - eps/2 (P <= 1), since sum |z_i|^q <= n max |z_i|^q
        self._inner_box = self._shortcut_box((1.0 - ev) * (1.0 - _SAFE))
        self._target_box = self._shortcut_box(self._target * (1.0 - _SAFE))

    def _shortcut_box(self, bound: float) -> tuple[list[float], list[float]]:
        """Lower and upper corners of the box where the computed sum |z_i|^q of (5.91) is surely below ``bound``.

        Half-widths c sigma_i with c = (bound / n)^(1/q) (1 - 1e-6): then sum |z_i|^q <= n c^q, and the margins
        (1e-6 on c, :data:`_SAFE` on the bound) exceed the rounding of the corners and of the sum by orders of
        magnitude. Coordinates with |rho_i| > 1e6 sigma_i (where rounding the corner could cost more) get an
        empty interval, so the shortcut never applies and the exact sum decides.
        """
        c = (bound / max(self.n, 1)) ** (1.0 / self.q) * (1.0 - 1e-6)
        lo = [r - c * s if abs(r) <= 1e6 * s else math.inf for r, s in zip(self._rho_l, self._sig_l)]
        hi = [r + c * s if abs(r) <= 1e6 * s else -math.inf for r, s in zip(self._rho_l, self._sig_l)]
        return lo, hi

    @classmethod
    def from_bounds(cls, lower: Sequence[float], upper: Sequence[float], *, q: float = 8.0, eps: float = 0.1
                    ) -> SmoothProjection:
        """Box [lower_i, upper_i]: rho = (lower + upper) / 2, sigma = (upper - lower) / 2.

        Raises
        ------
        ValidationError
            If some upper_i <= lower_i (sigma_i <= 0).
        """
        lo = as_vector("lower", lower)
        hi = as_vector("upper", upper, size=lo.size)
        bad = np.flatnonzero(hi <= lo)
        if bad.size:
            i = int(bad[0])
            raise ValidationError(
                f"(5.90) needs sigma_i > 0, i.e. upper > lower: entry {i} has lower {lo[i]} >= upper {hi[i]}"
            )
        return cls(0.5 * (lo + hi), 0.5 * (hi - lo), q=q, eps=eps)

    # ----------------------------------------------------------------- (5.91)
    def _ratio_sum(self, theta: FloatArray) -> float:
        return float(np.sum(np.abs((theta - self.rho) / self.sigma) ** self.q))

    def value(self, theta: FloatArray) -> float:
        """P(theta) of (5.91)."""
        return (2.0 / self.eps) * (self._ratio_sum(theta) - 1.0 + self.eps)

    def gradient(self, theta: FloatArray) -> FloatArray:
        """nabla P(theta) of (5.92) (column vector as a 1-D array)."""
        z = (theta - self.rho) / self.sigma
        return (2.0 / self.eps) * self.q * np.sign(z) * np.abs(z) ** (self.q - 1.0) / self.sigma

    def in_box(self, theta: FloatArray) -> bool:
        """Whether ``|theta_i - rho_i| < sigma_i`` for all i (5.90)."""
        return bool(np.all(np.abs(theta - self.rho) < self.sigma))

    def check_initial(self, theta0: Any) -> FloatArray:
        """Validate an initial estimate: finite, right size and inside {P <= 1} (hence inside the box).

        Raises
        ------
        AssumptionError
            ``"(5.90)"`` if theta0 lies outside the box, ``"(5.91)"`` if it is in
            the box but outside {P(theta) <= 1} where the projection keeps it.
        """
        th = as_vector("initial estimate", theta0, size=self.n)
        outside = np.flatnonzero(np.abs(th - self.rho) >= self.sigma)
        if outside.size:
            i = int(outside[0])
            raise AssumptionError(
                "(5.90)",
                f"initial estimate entry {i} = {th[i]} is outside the box "
                f"[{self.rho[i] - self.sigma[i]}, {self.rho[i] + self.sigma[i]}]",
                index=i,
                value=float(th[i]),
            )
        pv = self.value(th)
        if pv > 1.0:
            raise AssumptionError(
                "(5.91)",
                f"initial estimate has P(theta0) = {pv:.4g} > 1: outside the set the projection keeps invariant "
                f"(sum |(theta-rho)/sigma|^q = {self._ratio_sum(th):.4g} > 1 - eps/2 = {1 - self.eps / 2})",
                P=pv,
            )
        return th

    # ----------------------------------------------------------------- (5.92)
    def project(self, theta: FloatArray, y: FloatArray) -> FloatArray:
        """Proj(theta, y) of (5.92).

        ``y`` unchanged where P < 0, or P >= 0 and y points inwards (nabla P^T y <= 0);
        otherwise ``y - P nabla nabla^T y / ||nabla||^2``.
        """
        z = (theta - self.rho) / self.sigma
        az = np.abs(z)
        azq1 = az ** (self.q - 1.0)
        pv = (2.0 / self.eps) * (float(azq1 @ az) - 1.0 + self.eps)
        if pv < 0.0:
            return y
        g = (2.0 / self.eps) * self.q * np.sign(z) * azq1 / self.sigma
        gy = float(g @ y)
        if gy <= 0.0:
            return y
        return y - (pv * gy / float(g @ g)) * g

    def retract(self, theta: FloatArray, weights: FloatArray | Sequence[float] | None = None) -> FloatArray:
        """Pull ``theta`` back onto {P = 1} along the weighted normal if a discrete step left {P <= 1}.

        The point moves to theta - lambda W nabla S(theta), W = diag(``weights``)
        (the diagonal of Gamma_1; all ones if None), ``S = sum |z_i|^q``, with the
        smallest lambda >= 0 that gives S = 1 - eps/2 ({P = 1}). S along that
        line is convex in lambda, so Newton's method from lambda = 0 increases
        monotonically to that root. Coordinates with a zero weight never move.
        If the line does not reach {P = 1} (the weighted direction is nearly
        tangent), the weighted coordinates are scaled towards rho instead, with
        the factor that puts S on 1 - eps/2 (closed form, S is homogeneous in z).
        Counts each correction in :attr:`retractions`.

        Raises
        ------
        ValidationError
            If the coordinates with zero weight alone already lie outside {P <= 1}
            (no motion of the others can bring theta back).
        """
        th = theta.tolist() if isinstance(theta, np.ndarray) else [float(v) for v in theta]
        w = [1.0] * self.n if weights is None else (
            weights.tolist() if isinstance(weights, np.ndarray) else [float(v) for v in weights])
        out = self._retract(th, w)
        return theta if out is None else np.array(out)

    def _retract(self, th: list[float], w: list[float]) -> list[float] | None:
        z = [(a - r) / sg for a, r, sg in zip(th, self._rho_l, self._sig_l)]
        q = self.q
        s = sum([abs(v) ** q for v in z])
        if s <= self._target:
            return None
        return self._retract_outside(z, s, w)

    def _retract_outside(self, z: list[float], s: float, w: list[float]) -> list[float]:
        """The Newton / scaling correction of :meth:`retract` for z = (theta - rho)/sigma with S(z) = s > 1 - eps/2."""
        rho, sig, q, qm1 = self._rho_l, self._sig_l, self.q, self._q_minus_1
        target = self._target
        self.retractions += 1
        copysign = math.copysign
        # direction in z coordinates: dz_i = w_i (dS/dtheta_i) / sigma_i, dS/dtheta_i = q sgn(z_i)|z_i|^(q-1)/sigma_i
        dz = [wi * q * copysign(abs(zi) ** qm1, zi) / (si * si) for wi, zi, si in zip(w, z, sig)]
        lam = 0.0
        g_prev = math.inf
        for _ in range(50):
            zl = [zi - lam * di for zi, di in zip(z, dz)]
            g = sum([abs(v) ** q for v in zl]) - target
            if g <= 1e-12 * target:
                return [ri + si * v for ri, si, v in zip(rho, sig, zl)]
            dg = -q * sum([copysign(abs(v) ** qm1, v) * di for v, di in zip(zl, dz)])
            if dg >= 0.0 or g >= g_prev:
                break  # passed the line's minimum, which lies above {P = 1}: no root on this line
            g_prev = g
            lam -= g / dg
        n = self.n
        fixed = sum(abs(z[i]) ** q for i in range(n) if w[i] == 0.0)
        free = s - fixed
        if fixed > target or free <= 0.0:
            raise ValidationError(
                f"cannot retract onto {{P <= 1}}: the coordinates with zero weight give sum |z|^q = {fixed:.6g} "
                f"> 1 - eps/2 = {target}"
            )
        f = ((target - fixed) / free) ** (1.0 / q)
        return [rho[i] + sig[i] * z[i] * (f if w[i] != 0.0 else 1.0) for i in range(n)]

    def step(self, theta: FloatArray, gamma: FloatArray | Sequence[float], y: FloatArray | Sequence[float],
             dt: float) -> FloatArray:
        """One explicit-Euler step of theta_dot = Gamma_1 Proj(theta, y) (5.93), then :meth:`retract` with W = Gamma_1.

        ``gamma`` holds the diagonal of Gamma_1. Same arithmetic as :meth:`project`
        and :meth:`retract`, written with Python floats (:meth:`step_list`): for the
        handful of parameters of a controller this is several times faster than
        numpy's per-call overhead, and it runs at every control tick (the tests
        check it against the vector form).
        """
        th = theta.tolist() if isinstance(theta, np.ndarray) else [float(v) for v in theta]
        yl = y.tolist() if isinstance(y, np.ndarray) else list(y)
        gl = gamma.tolist() if isinstance(gamma, np.ndarray) else list(gamma)
        return np.array(self.step_list(th, gl, yl, dt))

    def step_list(self, th: list[float], gamma: list[float], y: list[float], dt: float) -> list[float]:
        """:meth:`step` on lists of Python floats (n entries each), returning a new list.

        The explicit-Euler step of (5.93) with the projection (5.92) and the
        retraction, for trusted callers (the estimators' per-tick path) that pass
        lists they built themselves: no conversion and no checks here. P (5.91)
        and the retraction test are first decided by two precomputed boxes (see
        :meth:`_shortcut_box`); only outside them are the exact sums formed, so
        the result is the same as with the sums always formed.
        """
        rho, sig, q, qm1 = self._rho_l, self._sig_l, self.q, self._q_minus_1
        # theta in the inner box (see _inner_box) gives P < 0 - the exact sum only decides that - so the
        # usual tick, well inside, skips it; outside the inner box the full computation runs as written
        lo, hi = self._inner_box
        if not (all(map(le, lo, th)) and all(map(le, th, hi))):
            z = [(a - r) / sg for a, r, sg in zip(th, rho, sig)]
            azq1 = [abs(v) ** qm1 for v in z]
            s = sum([a * abs(v) for a, v in zip(azq1, z)])
            pv = self._two_over_eps * (s - 1.0 + self.eps)
            if pv >= 0.0:
                c = self._two_q_over_eps
                g = [c * math.copysign(a, v) / sg for a, v, sg in zip(azq1, z, sig)]
                gy = sum([a * b for a, b in zip(g, y)])
                if gy > 0.0:
                    k = pv * gy / sum([v * v for v in g])
                    y = [b - k * a for a, b in zip(g, y)]
        new = [a + dt * gi * b for a, gi, b in zip(th, gamma, y)]
        # retract (5.92) discrete-time correction, only when the step left {P <= 1} (same shortcut first)
        lo, hi = self._target_box
        if all(map(le, lo, new)) and all(map(le, new, hi)):
            return new
        zn = [(a - r) / sg for a, r, sg in zip(new, rho, sig)]
        sn = sum([abs(v) ** q for v in zn])
        if sn <= self._target:
            return new
        return self._retract_outside(zn, sn, gamma)
