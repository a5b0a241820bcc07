"""Example 5.1 (Sec. 5.1.5): a first-order system with time-varying parameters.

    z(t) = theta1^*(t) u_f(t) + theta2^*(t) z_f(t) + n(t),
    u_f_dot = -a u_f + a u,   z_f_dot = -a z_f + a z,   a = 300,

with u a zero-mean random input of variance 0.01 and n the noise of Table 5.1.
The loop is algebraic in z (z_f is driven by z), so it is simulated on a grid
t_k = k dt: the filter states at t_k come from the inputs before t_k, z_k is
computed from them, then both filters advance over [t_k, t_k + dt) with u_k,
z_k held (exact ZOH). The regression z_k = theta^*(t_k)^T phi_k + n_k then holds
exactly at every sample, and n_k is independent of phi_k.

The input is white noise of variance ``input_variance`` held for
``input_hold`` seconds (the thesis gives only "random, zero mean, variance
0.01"; the hold time sets its bandwidth relative to the 300 rad/s filters).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, ValidationError
from ..validation import positive

FloatArray = NDArray[np.float64]

__all__ = ["Example51Case", "simulate_example_5_1"]


@dataclass(frozen=True)
class Example51Case:
    """One row of Table 5.1.

    Attributes
    ----------
    number
        Set number (1-5).
    theta1_sines
        theta1^*(t) = sum_j A_j sin(w_j pi t) as pairs (A_j, w_j).
    theta2
        The constant theta2^* (0.5 in every set).
    noise_variance
        Variance of the white noise n(t) (0 or 0.01).
    """

    number: int
    theta1_sines: tuple[tuple[float, float], ...]
    theta2: float
    noise_variance: float

    def __post_init__(self) -> None:
        if not self.theta1_sines:
            raise ValidationError(f"case {self.number}: theta1 needs at least one sine term")
        positive("noise_variance", self.noise_variance, allow_zero=True)

    @classmethod
    def from_config(cls, number: int, cfg: Mapping[str, Any]) -> Example51Case:
        """From one entry of ``cases`` in ``config/example-5-1.yaml``."""
        try:
            sines = tuple((float(a), float(w)) for a, w in cfg["theta1_sines"])
            return cls(int(number), sines, float(cfg["theta2"]), float(cfg["noise_variance"]))
        except KeyError as exc:
            raise ConfigError(f"example-5-1 case {number}: missing key {exc.args[0]!r}") from exc
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"example-5-1 case {number}: malformed entry ({exc})") from exc

    def theta_star(self, t: Any) -> FloatArray:
        """theta^*(t) as an array of shape (len(t), 2)."""
        tv = np.atleast_1d(np.asarray(t, dtype=float))
        th1 = np.zeros_like(tv)
        for a, w in self.theta1_sines:
            th1 = th1 + a * np.sin(w * math.pi * tv)
        return np.column_stack([th1, np.full_like(tv, self.theta2)])


def simulate_example_5_1(
    case: Example51Case,
    *,
    t_final: float,
    dt: float,
    filter_pole: float = 300.0,
    input_variance: float = 0.01,
    input_hold: float = 0.01,
    rng: np.random.Generator,
) -> dict[str, FloatArray]:
    """Simulate Example 5.1 on t_k = k dt, k < t_final / dt.

    Returns
    -------
    dict
        ``t``, ``u``, ``noise``, ``z`` (N,), ``phi`` (N, 2) = [u_f, z_f] and
        ``theta_star`` (N, 2).

    Raises
    ------
    ValidationError
        For non-positive times, pole or variance, or a hold shorter than dt.
    """
    tf = positive("t_final", t_final)
    h = positive("dt", dt)
    a = positive("filter_pole", filter_pole)
    var_u = positive("input_variance", input_variance)
    hold = positive("input_hold", input_hold)
    if hold < h * (1 - 1e-9):
        raise ValidationError(f"input_hold ({hold} s) must be >= dt ({h} s)")
    n = round(tf / h)
    t = np.arange(n, dtype=float) * h
    per = max(1, round(hold / h))
    u = np.repeat(rng.normal(0.0, math.sqrt(var_u), size=n // per + 1), per)[:n]
    noise = (
        rng.normal(0.0, math.sqrt(case.noise_variance), size=n) if case.noise_variance > 0 else np.zeros(n)
    )
    theta = case.theta_star(t)
    ad = math.exp(-a * h)
    bd = 1.0 - ad  # (a / a)(1 - e^{-a dt}): unit DC gain
    uf = 0.0
    zf = 0.0
    phi = np.zeros((n, 2))
    z = np.zeros(n)
    th1 = theta[:, 0].tolist()
    th2 = theta[:, 1].tolist()
    ul = u.tolist()
    nl = noise.tolist()
    for k in range(n):
        zk = th1[k] * uf + th2[k] * zf + nl[k]
        phi[k, 0] = uf
        phi[k, 1] = zf
        z[k] = zk
        uf = ad * uf + bd * ul[k]
        zf = ad * zf + bd * zk
    return {"t": t, "u": u, "noise": noise, "z": z, "phi": phi, "theta_star": theta}

