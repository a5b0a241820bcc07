"""Schema of ``config/large-scale-are.yaml`` (Example 3.1 by the ARE route, Sec. 3.4.2)."""

from __future__ import annotations

from pydantic import Field

from ._large_scale import Certificate, Plant, Sim, Tuning, check_sim, check_tunings, sim_buffer
from .base import Buffer, ScenarioSchema, Section


class Design(Section):
    tunings: list[Tuning] = Field(min_length=1)


class Schema(ScenarioSchema):
    plant: Plant
    design: Design
    certificate: Certificate | None = None
    sim: Sim

    short_run = ("sim.t_final=0.02",)

    def check(self) -> None:
        check_tunings(self.design.tunings, "design.tunings")
        check_sim(self.sim)

    def buffers(self, t_final: float | None = None, t_key: str = "sim.t_final") -> list[Buffer]:
        return [sim_buffer(self.sim, t_final, t_key, runs=2)]  # closed loop and open loop
