"""Schema of ``config/example-5-1.yaml`` (Example 5.1, Sec. 5.1.5: local polynomials, LS vs gradient)."""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import Field

from .base import Buffer, ScenarioSchema, Section, fail, samples
from .fields import Invalid, check_integer, check_vector, flag, integer, list_of, number

#: θ* = [θ1*, θ2*]: two parameters, so two polynomial orders.
N_PARAMS = 2
#: Orders beyond this make the local-polynomial regressor (5.44) numerically meaningless over T.
MAX_ORDER = 12
Positive = Annotated[float, number(gt=0)]


def _sine(value: Any) -> list[float]:
    pair = check_vector(value, size=2)
    if pair[1] < 0:
        raise Invalid("must be a pair [amplitude, w >= 0] (θ1* term A sin(w π t))", value)
    return pair


def _order(value: Any) -> int:
    return check_integer(value, ge=0, le=MAX_ORDER)


class Case(Section):
    theta1_sines: Annotated[list[list[float]], list_of(_sine, "[amplitude, w] pairs")]
    theta2: Annotated[float, number()]
    noise_variance: Annotated[float, number(ge=0)]


class Plant(Section):
    filter_pole: Positive
    input_variance: Positive
    input_hold: Positive


class Sim(Section):
    t_final: Positive
    dt: Positive
    seed: Annotated[int, integer(ge=0)]
    skip: Annotated[float, number(ge=0)]


class Estimator(Section):
    orders: Annotated[list[int], list_of(_order, f"polynomial orders 0-{MAX_ORDER}")]
    window: Positive
    rho0: Positive
    rho1: Positive
    gamma: Positive
    reset_covariance_at_window: Annotated[bool, flag()]


class Schema(ScenarioSchema):
    case: Annotated[int, integer(ge=1)]
    cases: Annotated[dict[int, Case], Field(min_length=1)]
    plant: Plant
    sim: Sim
    estimator: Estimator

    short_run = ("sim.t_final=0.3", "sim.skip=0.1")

    def check(self) -> None:
        if self.case not in self.cases:
            fail("case", f"must be one of the parameter sets in cases: {sorted(self.cases)}", self.case)
        s, p, e = self.sim, self.plant, self.estimator
        if s.t_final < 2 * s.dt:
            fail("sim.t_final", f"must be >= 2 sim.dt = {2 * s.dt:g} (the estimators need two samples)", s.t_final)
        if not s.skip < s.t_final - s.dt:
            fail("sim.skip", f"must be < sim.t_final - sim.dt = {s.t_final - s.dt:g} (RMS errors need samples)",
                 s.skip)
        if p.input_hold > s.t_final:
            fail("plant.input_hold", f"must be <= sim.t_final = {s.t_final:g} (the input is held within the run)",
                 p.input_hold)
        if p.input_hold < s.dt * (1 - 1e-9):
            fail("plant.input_hold", f"must be >= sim.dt = {s.dt:g} (the input is held over whole steps)",
                 p.input_hold)
        if e.window < s.dt * (1 - 1e-9):
            fail("estimator.window", f"must be >= sim.dt = {s.dt:g} (one sample per window at least)", e.window)
        if len(e.orders) != N_PARAMS:
            fail("estimator.orders", f"must list {N_PARAMS} orders (θ1*, θ2*)", e.orders)
        self._check_filter_loop()
        if not e.rho0 > e.rho1:
            fail("estimator.rho1", f"must be < estimator.rho0 = {e.rho0:g} ((5.49b): rho0 > rho1 > 0)", e.rho1)

    def _check_filter_loop(self) -> None:
        """z_f is driven by z = θ1 u_f + θ2 z_f: per step z_f <- (a_d + (1 - a_d) θ2) z_f, a_d = exp(-a dt)."""
        a_d = math.exp(-self.plant.filter_pole * self.sim.dt)
        low, high = -(1 + a_d) / (1 - a_d), 1.0
        for set_number, case in self.cases.items():
            if not low < case.theta2 < high:
                fail(f"cases[{set_number}].theta2", f"must lie in ({low:.4g}, 1): the filter loop z_f = H[z] with "
                     "z = θ1 u_f + θ2 z_f is unstable otherwise (plant.filter_pole, sim.dt)", case.theta2)

    def buffers(self, t_final: float | None = None, t_key: str = "sim.t_final", *, ros: bool = False
                ) -> list[Buffer]:
        # The recorded plant (t, u, noise, z, phi, θ*: 8 floats), per estimator θ*, θ̂ (sum of orders + 1
        # coefficients), error, reset jump and flag, and the metrics' differences and masks (measured: 340 B
        # per sample with the shipped orders).
        coeffs = sum(o + 1 for o in self.estimator.orders)
        per_sample = 8 * (16 + 2 * (N_PARAMS + coeffs + 3) + 12)
        tf = self.sim.t_final if t_final is None else t_final
        return [Buffer(((t_key, tf), ("sim.dt", self.sim.dt)), samples(tf, self.sim.dt), per_sample,
                       "plant record and both estimators' outputs per step")]
