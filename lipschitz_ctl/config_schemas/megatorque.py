"""Schema of ``config/megatorque.yaml`` (NSK Megatorque two-link arm, Sec. 5.2.3).

The same file configures the offline simulation, the ROS nodes (plant driver,
observer, estimator, controller) and the bag replay.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from .base import Buffer, ScenarioSchema, Section, fail, samples
from .fields import Invalid, check_vector, choice, custom, flag, integer, number, vector

#: Coefficients [I0, I1, d0, d1, fv, fc] of the local polynomials (5.73) of the base link.
N_COEF = 6
Positive = Annotated[float, number(gt=0)]
NonNegative = Annotated[float, number(ge=0)]
Coefficients = Annotated[list[float], vector(size=N_COEF)]
Gains = Annotated[list[float], vector(size=N_COEF, ge=0)]
#: Bytes per control period and closed-loop run: 21 recorded floats (t, x, q, qd measured, tau, θ̂, θ*)
#: plus the trace's derived arrays (q, qd, applied tau, q_d1, I, d: 10 floats) and temporaries (measured: 208 B).
BYTES_PER_TICK_AND_RUN = 320
#: (5.91) is a smooth approximation of the box by sum |z_i|^q; beyond this exponent |z|^q overflows just
#: outside the box (1.01^q) while giving no better approximation.
MAX_PROJECTION_Q = 100.0
#: Real-axis stability limit of classical RK4 (|1 + x + x^2/2 + x^3/6 + x^4/24| < 1 for -2.785 < x < 0).
RK4_LIMIT = 2.785


def _window(value: Any) -> list[float]:
    pair = check_vector(value, size=2, ge=0)
    if not pair[1] > pair[0]:
        raise Invalid("must be a time span [start, end] s with end > start >= 0", value)
    return pair


Window = Annotated[list[float], custom(_window)]


def _min_eigenvalue(a: float, b: float, d: float) -> float:
    """Smallest eigenvalue of the symmetric 2x2 matrix [[a, b], [b, d]]."""
    return 0.5 * (a + d) - math.sqrt(0.25 * (a - d) ** 2 + b * b)


class Arm(Section):
    p1: Positive
    p2: Positive
    p3: Positive
    fv1: NonNegative
    fc1: NonNegative
    fv2: NonNegative
    fc2: NonNegative
    tau_max: Annotated[list[float], vector(size=2, gt=0)]
    sign_smoothing: Positive


class Drive(Section):
    resolver_counts: Annotated[int, integer(ge=1, le=2**32)]
    max_speed_rev_s: Positive
    control_period: Positive
    velocity_filter_tau: NonNegative = 0.0


class Sim(Section):
    t_final: Positive
    substeps: Annotated[int, integer(ge=1, le=1000)]
    x0: Annotated[list[float], vector(size=4)]
    compare_no_adaptation: Annotated[bool, flag()] = False
    fast_gamma1: Gains
    documented_gamma1: Gains
    phase1_window: Window
    phase2_window: Window


class Trajectory(Section):
    amplitude: Annotated[float, number()]
    omega: Positive
    error_limit: Positive


class Elbow(Section):
    torques: Annotated[list[float], vector(min_size=1)]
    switch_times: Annotated[list[float], vector(min_size=0, ge=0, increasing=True)]


class Estimator(Section):
    window: Positive
    gamma1: Gains
    theta0: Coefficients
    lower: Coefficients
    upper: Coefficients
    projection_q: Annotated[float, number(ge=2, le=MAX_PROJECTION_Q)]
    projection_eps: Annotated[float, number(gt=0, lt=1)]


class Adaptive(Section):
    Gamma: Positive
    Kv: Positive
    k_delta_theta: NonNegative
    k_delta_theta_dot: NonNegative
    k_d: NonNegative
    eps0: Positive
    sign_smoothing: Positive


class Ideal(Section):
    xi: Positive
    omega_n: Positive
    Fv1: NonNegative
    Fv2: NonNegative
    Fc1: NonNegative
    Fc2: NonNegative
    eps: Positive


class Identification(Section):
    algorithm: Annotated[str, choice("gradient", "ls")]
    filter_pole: Positive
    window: Positive
    rho0: Positive
    rho1: Positive
    gamma: Positive
    theta0: Coefficients
    reset_covariance_at_window: Annotated[bool, flag()]
    lag_compensation: Annotated[bool, flag()]
    scales: Annotated[list[float], vector(size=4, gt=0)]


class Schema(ScenarioSchema):
    arm: Arm
    drive: Drive
    sim: Sim
    trajectory: Trajectory
    elbow: Elbow
    estimator: Estimator
    adaptive: Adaptive
    ideal: Ideal
    identification: Identification

    short_run = ("sim.t_final=0.1",)

    def check(self) -> None:
        a, dt = self.arm, self.drive.control_period
        det_min = a.p1 * a.p2 - a.p2**2 - a.p3**2
        if det_min <= 0 or a.p1 <= 2 * a.p3:
            fail("arm.p1", "with arm.p2, arm.p3 must give M(q) > 0 for all q (P5.1: p1 p2 - p2^2 - p3^2 > 0 "
                 f"and p1 > 2 p3; here {det_min:.4g} and {a.p1 - 2 * a.p3:.4g})", a.p1)
        if self.sim.t_final < dt:
            fail("sim.t_final", f"must be >= drive.control_period = {dt:g} (at least one tick)", self.sim.t_final)
        self._check_stiffness(dt)
        if not self.ideal.omega_n * dt < 1:
            fail("ideal.omega_n", f"must be < 1 / drive.control_period = {1 / dt:g} rad/s (the continuous-time "
                 "law (5.107) sampled at the drive period is unstable beyond omega_n dt ~ 1)", self.ideal.omega_n)
        el = self.elbow
        if len(el.switch_times) != len(el.torques) - 1:
            fail("elbow.switch_times", f"must hold len(elbow.torques) - 1 = {len(el.torques) - 1} times",
                 el.switch_times)
        self._check_windows(dt)
        self._check_projection()
        ident = self.identification
        if not ident.rho0 > ident.rho1:
            fail("identification.rho1", f"must be < identification.rho0 = {ident.rho0:g} ((5.49b))", ident.rho1)
        for key, gain in (("identification.rho0", ident.rho0), ("identification.gamma", ident.gamma)):
            if not dt * gain < 2:
                fail(key, f"must be < 2 / drive.control_period = {2 / dt:g} (stable explicit-Euler update)", gain)

    def _check_stiffness(self, dt: float) -> None:
        """The simulator's RK4 sub-step h must resolve the stiffest friction rate (f_v + f_c/v_s) / lambda_min(M)."""
        a = self.arm
        lam = min(_min_eigenvalue(a.p1 + 2 * a.p3 * c, a.p2 + a.p3 * c, a.p2) for c in (x / 50 - 1 for x in range(101)))
        h = dt / self.sim.substeps
        for i, (fv, fc) in enumerate(((a.fv1, a.fc1), (a.fv2, a.fc2))):
            rate = (fv + fc / a.sign_smoothing) / lam
            if not h * rate < RK4_LIMIT:
                fail(f"arm.fv{i + 1}", f"with arm.fc{i + 1}, arm.sign_smoothing gives a friction rate {rate:.4g} 1/s "
                     f"too stiff for the simulator's RK4 step drive.control_period / sim.substeps = {h:g} s "
                     f"(needs rate h < {RK4_LIMIT})", fv)

    def _check_windows(self, dt: float) -> None:
        w = self.estimator.window
        ratio = w / dt
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
            fail("estimator.window", f"must be a whole number (>= 1) of drive.control_period = {dt:g} s "
                 "(the resets (5.96) fall on ticks)", w)
        if self.identification.window < dt * (1 - 1e-9):
            fail("identification.window", f"must be >= drive.control_period = {dt:g}", self.identification.window)
        for key in ("phase1_window", "phase2_window"):
            start, end = getattr(self.sim, key)
            if end - start < w - 1e-9:
                fail(f"sim.{key}", f"must span at least one estimator.window = {w:g} s (the local polynomial fit)",
                     [start, end])

    def _check_projection(self) -> None:
        e = self.estimator
        for i, (lo, hi) in enumerate(zip(e.lower, e.upper)):
            if not hi > lo:
                fail(f"estimator.upper[{i}]", f"must be > estimator.lower[{i}] = {lo:g} ((5.90): a box)", hi)
        total = 0.0
        for i, (th, lo, hi) in enumerate(zip(e.theta0, e.lower, e.upper)):
            if not lo < th < hi:
                fail(f"estimator.theta0[{i}]", f"must lie inside (estimator.lower[{i}], estimator.upper[{i}]) = "
                     f"({lo:g}, {hi:g}) ((5.90))", th)
            total += abs((th - 0.5 * (lo + hi)) / (0.5 * (hi - lo))) ** e.projection_q
        if total > 1 - e.projection_eps / 2:
            fail("estimator.theta0", "must lie in the set the projection keeps, sum |(theta0 - centre)/half-width|^q "
                 f"<= 1 - eps/2 = {1 - e.projection_eps / 2:g} ((5.91) with the box estimator.lower, estimator.upper "
                 f"and estimator.projection_q, estimator.projection_eps); the sum is {total:.4g}", e.theta0)

    def buffers(self, t_final: float | None = None, t_key: str = "sim.t_final", *, ros: bool = False
                ) -> list[Buffer]:
        # adaptive and ideal (offline also Γ₁ = 0, fast and documented Γ₁ when compare_no_adaptation)
        runs = 5 if self.sim.compare_no_adaptation and not ros else 2
        tf = self.sim.t_final if t_final is None else t_final
        dt = self.drive.control_period
        return [Buffer(((t_key, tf), ("drive.control_period", dt)), samples(tf, dt), runs * BYTES_PER_TICK_AND_RUN,
                       f"the arm, the measurements, torques and estimates per tick, {runs} runs")]
