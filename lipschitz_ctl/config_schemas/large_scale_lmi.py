"""Schema of ``config/large-scale-lmi.yaml`` (Example 3.1 by the two-step LMI route, Sec. 3.4.1)."""

from __future__ import annotations

from ._large_scale import Example31Schema, Lmi


class Schema(Example31Schema):
    lmi: Lmi  # our gains and the printed gains are simulated
