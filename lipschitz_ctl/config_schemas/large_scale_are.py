"""Schema of ``config/large-scale-are.yaml`` (Example 3.1 by the ARE route, Sec. 3.4.2)."""

from __future__ import annotations

from pydantic import Field

from ._large_scale import Example31Schema, Tuning, check_tunings
from .base import Section


class Design(Section):
    tunings: list[Tuning] = Field(min_length=1)


class Schema(Example31Schema):
    design: Design  # the closed loop with these gains and the open loop are simulated

    def check(self) -> None:
        check_tunings(self.design.tunings, "design.tunings")
        super().check()
