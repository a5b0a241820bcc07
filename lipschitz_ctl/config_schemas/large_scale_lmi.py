"""Schema of ``config/large-scale-lmi.yaml`` (Example 3.1 by the two-step LMI route, Sec. 3.4.1)."""

from __future__ import annotations

from ._large_scale import Certificate, Lmi, Plant, Sim, check_sim, sim_buffer
from .base import Buffer, ScenarioSchema


class Schema(ScenarioSchema):
    plant: Plant
    lmi: Lmi
    certificate: Certificate | None = None
    sim: Sim

    short_run = ("sim.t_final=0.02",)

    def check(self) -> None:
        check_sim(self.sim)

    def buffers(self, t_final: float | None = None, t_key: str = "sim.t_final") -> list[Buffer]:
        return [sim_buffer(self.sim, t_final, t_key, runs=2)]  # our gains and the printed gains
