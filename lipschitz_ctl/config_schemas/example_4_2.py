"""Schema of ``config/example-4-2.yaml`` (Example 4.2, Sec. 4.5: regulation of (4.49))."""

from __future__ import annotations

from typing import Annotated

from ._adaptive import AdaptiveDesign, check_design, trace_buffer
from .base import Buffer, ScenarioSchema, Section, fail
from .fields import integer, number, optional, vector

#: (4.49): x in R^2, z in R^2, two unknown parameters θ.
N, NZ, P = 2, 2, 2
#: Bytes per recorded sample of the continuous-time run: the joint state row, t, u, kept as Python objects,
#: stacked into arrays, plus Z, V and V' evaluated at every sample by the metrics (measured: 410 B).
BYTES_PER_SAMPLE = 640
Positive = Annotated[float, number(gt=0)]


class Model(Section):
    theta: Annotated[list[float], vector(size=P)]


class Sim(Section):
    t_final: Positive
    dt: Positive
    record_every: Annotated[int, integer(ge=1)] = 1
    x0: Annotated[list[float], vector(size=N)]
    z0: Annotated[list[float], vector(size=NZ)]
    theta_hat0: Annotated[list[float] | None, optional(vector())] = None
    z_hat0: Annotated[list[float] | None, optional(vector())] = None


class Schema(ScenarioSchema):
    design: AdaptiveDesign
    model: Model
    sim: Sim

    short_run = ("sim.t_final=0.05",)

    def check(self) -> None:
        check_design(self.design, n=N, m=NZ, p=P)
        s = self.sim
        if s.t_final < s.dt:
            fail("sim.t_final", f"must be >= sim.dt = {s.dt:g} (at least one step)", s.t_final)

    def buffers(self, t_final: float | None = None, t_key: str = "sim.t_final", *, ros: bool = False
                ) -> list[Buffer]:
        s = self.sim
        tf = s.t_final if t_final is None else t_final
        return [trace_buffer(t_key, tf, "sim.dt", s.dt, s.record_every, BYTES_PER_SAMPLE,
                             "x, z, Θ̂, Ẑ, u per recorded step")]
