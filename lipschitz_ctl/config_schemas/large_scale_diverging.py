"""Schema of ``config/large-scale-diverging.yaml`` (Example 3.1's structure, lightly damped subsystems)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field

from ._large_scale import SIZES, Certificate, Lmi, Sim, Tuning, check_sim, check_tunings, sim_buffer
from .base import Buffer, ScenarioSchema, Section, fail
from .fields import check_vector, list_of, number, vector

Positive = Annotated[float, number(gt=0)]


def _poles(value: Any) -> list[float]:
    return check_vector(value, lt=0)


PoleLists = Annotated[list[list[float]], list_of(_poles, "lists of poles < 0 (one list per subsystem)")]


class Plant(Section):
    zeta: Positive
    omega: Positive
    real_pole: Positive
    alpha: Annotated[list[float], vector(size=len(SIZES), gt=0)]
    x0: Annotated[float, number()]
    xhat0: Annotated[float, number()]


class DivergingLmi(Lmi):
    margin_sweep: Annotated[list[float], vector(gt=0)]



class Prefeedback(Section):
    controller_poles: PoleLists
    observer_poles: PoleLists
    tuning: Tuning


class Are(Section):
    plain: list[Tuning] = Field(min_length=1)
    prefeedback: Prefeedback
    alpha_search_max: Positive


class Threshold(Section):
    alpha_max: Positive


class DivergingSim(Sim):
    blowup: Positive = float("inf")


class Schema(ScenarioSchema):
    plant: Plant
    lmi: DivergingLmi
    certificate: Certificate
    are: Are
    threshold: Threshold
    sim: DivergingSim

    short_run = ("sim.t_final=0.02", "lmi.margin_sweep=[0.5]")

    def check(self) -> None:
        check_tunings(self.are.plain, "are.plain")
        pf = self.are.prefeedback
        for key in ("controller_poles", "observer_poles"):
            lists = getattr(pf, key)
            if len(lists) != len(SIZES):
                fail(f"are.prefeedback.{key}", f"must list {len(SIZES)} pole lists (one per subsystem)",
                     f"{len(lists)} lists")
            for i, (poles, n_i) in enumerate(zip(lists, SIZES)):
                if len(poles) != n_i:
                    fail(f"are.prefeedback.{key}[{i}]", f"must hold n_{i + 1} = {n_i} poles (subsystem order)",
                         poles)
        check_sim(self.sim)

    def buffers(self, t_final: float | None = None, t_key: str = "sim.t_final", *, ros: bool = False
                ) -> list[Buffer]:
        return [sim_buffer(self.sim, t_final, t_key, runs=2)]  # LMI design and open loop
