"""Schema of ``config/lugre-link.yaml`` (Example 4.3, Sec. 4.5: NSK base link with LuGre friction)."""

from __future__ import annotations

from typing import Annotated

from ._adaptive import AdaptiveDesign, check_design, trace_buffer
from .base import Buffer, ScenarioSchema, Section, fail
from .fields import flag, integer, matrix, number, optional, vector

#: (4.53): ζ = [s, ṡ], one friction state z, θ = [θ1, θ2, θ3].
N, NZ, P = 2, 1, 3
#: Bytes per recorded sample and run of a sampled-data run (five lists of small arrays, then arrays, plus
#: the reference, error and Z arrays of the metrics; measured: 720 B).
BYTES_PER_SAMPLE = 1024
Positive = Annotated[float, number(gt=0)]


class Model(Section):
    J: Positive
    sigma: Positive
    F_s: Positive
    F_c: Positive
    omega_s: Positive
    theta: Annotated[list[float], vector(size=P, gt=0)]


class Reference(Section):
    amplitude: Annotated[float, number()]
    omega: Positive


class Design(AdaptiveDesign):
    P_thesis: Annotated[list[list[float]] | None, optional(matrix(rows=N, cols=N, symmetric=True))] = None


class Sim(Section):
    t_final: Positive
    dt: Positive
    plant_substeps: Annotated[int, integer(ge=1, le=1000)] = 1
    zeta0: Annotated[list[float], vector(size=N)]
    z0: Annotated[list[float], vector(size=NZ)]
    theta_hat0: Annotated[list[float] | None, optional(vector())] = None
    z_hat0: Annotated[list[float] | None, optional(vector())] = None
    transient: Annotated[float, number(ge=0)] = 2.0
    record_every: Annotated[int, integer(ge=1)] = 1
    baseline_without_adaptation: Annotated[bool, flag()] = False


class Noise(Section):
    enabled: Annotated[bool, flag()] = False
    t_final: Positive
    std: Annotated[list[float], vector(size=N, ge=0)]
    sigma: Annotated[float, number(ge=0)]
    seed: Annotated[int, integer(ge=0)] = 0


class Schema(ScenarioSchema):
    model: Model
    reference: Reference
    design: Design
    sim: Sim
    noise: Noise | None = None

    short_run = ("sim.t_final=0.05", "sim.transient=0.01", "noise.t_final=0.05")

    def check(self) -> None:
        m = self.model
        if m.F_s < m.F_c:
            fail("model.F_s", f"must be >= model.F_c = {m.F_c:g} (static above Coulomb friction, (4.52))", m.F_s)
        check_design(self.design, n=N, m=NZ, p=P)
        s = self.sim
        step = s.record_every * s.dt
        for key, horizon in (("sim.t_final", s.t_final),
                             ("noise.t_final", self.noise.t_final if self.noise and self.noise.enabled else None)):
            if horizon is None:
                continue
            if horizon < 4 * step:
                fail(key, f"must be >= 4 recorded steps (4 sim.record_every sim.dt = {4 * step:g} s)", horizon)
            if not s.transient + step < horizon:
                fail("sim.transient", f"must be < {key} - sim.record_every sim.dt = {horizon - step:g} s "
                     "(the metrics after the transient need samples)", s.transient)

    def buffers(self, t_final: float | None = None, t_key: str = "sim.t_final", *, ros: bool = False
                ) -> list[Buffer]:
        s = self.sim
        tf = s.t_final if t_final is None else t_final
        runs = 2 if s.baseline_without_adaptation else 1
        out = [trace_buffer(t_key, tf, "sim.dt", s.dt, s.record_every, BYTES_PER_SAMPLE,
                            "ζ, z, Θ̂, Ẑ, u per recorded period", runs=runs)]
        if self.noise is not None and self.noise.enabled and t_final is None:
            out.append(trace_buffer("noise.t_final", self.noise.t_final, "sim.dt", s.dt, s.record_every,
                                    BYTES_PER_SAMPLE, "the two measurement-noise runs", runs=2))
        return out
