"""Schema of ``config/example-4-1.yaml`` (Example 4.1, Sec. 4.5: reduction of the modified form)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from .base import ScenarioSchema, Section, fail
from .fields import choice, flag, integer, text, vector

#: Example 4.1's representative system has x = [x1, x2].
N = 2
#: States sampled for the zero-pattern detection; each costs a few function evaluations.
MAX_SAMPLES = 100_000


class System(Section):
    n: Annotated[int, integer(ge=N, le=N)]
    sample_low: Annotated[list[float], vector(size=N)]
    sample_high: Annotated[list[float], vector(size=N)]
    n_samples: Annotated[int, integer(ge=1, le=MAX_SAMPLES)] = 128
    seed: Annotated[int, integer(ge=0)] = 0


class Case(Section):
    name: Annotated[str, text()]
    fz_zero: Annotated[bool, flag()] = False
    gz12_zero: Annotated[bool, flag()] = False
    declare: Annotated[str, choice("sampled", "structural")] = "sampled"
    thesis_q: Annotated[int | None, integer(ge=1, le=64)] = None


class Schema(ScenarioSchema):
    system: System
    cases: Annotated[list[Case], Field(min_length=1)]

    def check(self) -> None:
        s = self.system
        for i, (lo, hi) in enumerate(zip(s.sample_low, s.sample_high)):
            if not hi > lo:
                fail(f"system.sample_high[{i}]", f"must be > system.sample_low[{i}] = {lo:g} (a non-empty box)", hi)
        names = [c.name for c in self.cases]
        for i, name in enumerate(names):
            if name in names[:i]:
                fail(f"cases[{i}].name", "must differ from the other cases' names", name)
