"""Registry of runnable thesis examples.

Each module of this package that defines ``SCENARIOS`` (a list of
:class:`~lipschitz_ctl.scenarios.base.Scenario`) is discovered here.
"""

from __future__ import annotations

import importlib
import pkgutil
import re
from functools import cache

from ..errors import ConfigError
from .base import Scenario

__all__ = ["Scenario", "all_scenarios", "get_scenario"]


def _thesis_order(s: Scenario) -> tuple[tuple[int, ...], str]:
    """Sort key: the first number in ``section`` ("Example 2.1" → (2, 1), "Sec. 5.2.3" → (5, 2, 3))."""
    m = re.search(r"(\d+(?:\.\d+)*)", s.section)
    nums = tuple(int(x) for x in m.group(1).split(".")) if m else (99,)
    return nums, s.name


@cache
def all_scenarios() -> dict[str, Scenario]:
    """Every registered scenario, by name, in the thesis's order."""
    found: dict[str, Scenario] = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_") or info.name in {"base", "plotting"}:
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        for scenario in getattr(module, "SCENARIOS", []):
            if scenario.name in found:
                raise RuntimeError(f"scenario {scenario.name!r} registered twice")
            found[scenario.name] = scenario
    return {s.name: s for s in sorted(found.values(), key=_thesis_order)}


def get_scenario(name: str) -> Scenario:
    """Look up a scenario by name.

    Raises
    ------
    ConfigError
        If no scenario has that name (the message lists the known ones).
    """
    scenarios = all_scenarios()
    if name not in scenarios:
        raise ConfigError(f"unknown scenario {name!r}; known: {', '.join(sorted(scenarios))}")
    return scenarios[name]
