"""Pieces shared by the Chapter 3 schemas (``large-scale-are``, ``-lmi``, ``-diverging``)."""

from __future__ import annotations

from typing import Annotated, Any

from .base import Buffer, ScenarioSchema, Section, fail, samples
from .fields import Invalid, flag, integer, list_of, number, vector

#: Example 3.1 and its variant: two subsystems of orders 2 and 3, one input and one output each.
SIZES = (2, 3)
#: Bytes per recorded sample and run: t, x (5), x̂ (5), u (2) kept as lists of small numpy arrays,
#: then stacked into arrays, plus the metrics' norms (measured: 345 B).
BYTES_PER_SAMPLE = 512
Positive = Annotated[float, number(gt=0)]
#: Remark 3.12's ε′ᵢ/εᵢ (the thesis uses 10 and 100). Beyond ~1e6 the observer gain makes the (3.21)
#: certificate LMIs too ill-conditioned: at 1e9 both CLARABEL and SCS end "optimal_inaccurate" after 8 s.
MAX_AMPLIFICATION = 1e6


#: cvxpy solvers that accept semidefinite constraints (the LMIs (3.28)-(3.41) are SDPs).
SDP_SOLVERS = ("CLARABEL", "SCS", "MOSEK", "CVXOPT", "SDPA", "COPT")


def _solver(value: Any) -> str:
    if not isinstance(value, str) or value not in SDP_SOLVERS:
        raise Invalid(f"must be a cvxpy solver of semidefinite programs, one of {list(SDP_SOLVERS)}", value)
    return value


class Plant(Section):
    alpha: Annotated[list[float], vector(size=len(SIZES), gt=0)]
    x0: Annotated[float, number()]
    xhat0: Annotated[float, number()]


class Tuning(Section):
    """ηᵢ (3.58), η̃ᵢ (3.59), εᵢ (3.56), Remark 3.13's weights and Remark 3.12's amplification."""

    eta: Positive
    eta_tilde: Positive
    eps: Positive
    eps1: Positive = 1.0
    eps2: Positive = 1.0
    eps3: Positive = 1.0
    amplification: Annotated[float, number(ge=1, le=MAX_AMPLIFICATION)] = 1.0


class Lmi(Section):
    bounded: Annotated[bool, flag()] = True
    margin: Positive
    margin_step2: Positive
    definiteness: Positive
    alpha_bar: Positive
    beta_bar: Positive
    solvers: Annotated[list[str], list_of(_solver, "cvxpy solver names", unique=True)]


class Certificate(Section):
    margin: Positive
    enabled: Annotated[bool, flag()] = False


class Sim(Section):
    t_final: Positive
    dt: Positive
    record_every: Annotated[int, integer(ge=1)] = 1


class Example31Schema(ScenarioSchema):
    """Sections common to the Example 3.1 files (``large-scale-are``, ``large-scale-lmi``)."""

    plant: Plant
    certificate: Certificate | None = None
    sim: Sim

    short_run = ("sim.t_final=0.02",)

    def check(self) -> None:
        check_sim(self.sim)

    def buffers(self, t_final: float | None = None, t_key: str = "sim.t_final", *, ros: bool = False
                ) -> list[Buffer]:
        return [sim_buffer(self.sim, t_final, t_key, runs=2)]  # two closed loops (e.g. designed and open loop)


def check_tunings(tunings: list[Tuning], key: str) -> None:
    """One tuning per subsystem."""
    if len(tunings) != len(SIZES):
        fail(key, f"must list {len(SIZES)} tunings (one per subsystem)", f"{len(tunings)} entries")


def check_sim(sim: Sim) -> None:
    if sim.t_final < sim.dt:
        fail("sim.t_final", f"must be >= sim.dt = {sim.dt:g} (at least one control period)", sim.t_final)


def sim_buffer(sim: Sim, t_final: float | None, t_key: str, *, runs: int) -> Buffer:
    """The ``runs`` closed-loop traces a scenario keeps (closed loop and open loop, ...)."""
    tf = sim.t_final if t_final is None else t_final
    settings: tuple[tuple[str, Any], ...] = ((t_key, tf), ("sim.dt", sim.dt))
    if sim.record_every != 1:
        settings += (("sim.record_every", sim.record_every),)
    return Buffer(settings, samples(tf, sim.dt, sim.record_every), runs * BYTES_PER_SAMPLE,
                  f"t, x, x̂, u per recorded period, {runs} runs")
