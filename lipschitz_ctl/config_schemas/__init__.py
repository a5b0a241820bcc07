"""Schemas of the scenario files ``config/<scenario>.yaml``, one module per file.

The schema of scenario ``flexible-link`` is ``Schema`` in the module
``lipschitz_ctl.config_schemas.flexible_link`` (the name with ``-`` -> ``_``):
adding a scenario means adding its module, its YAML and its schema module
here, nothing central. :func:`lipschitz_ctl.config.load_scenario_config`
validates every configuration through :func:`validate_scenario_config` once,
at load; the design and simulation code then only sees values of the right
type, shape and range.

This package imports pydantic and the standard library only (no numpy, no
ROS), so the nodes can validate their scenario at start-up cheaply.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from functools import cache
from typing import Any

from pydantic import ValidationError as PydanticValidationError
from pydantic_core import PydanticCustomError

from ..errors import ConfigError
from .base import ScenarioSchema, check_budget, format_errors, memory_budget, validate

__all__ = ["ScenarioSchema", "check_run_length", "schema_for", "validate_scenario_config"]


def module_name(scenario: str) -> str:
    """``"large-scale-are"`` -> ``"lipschitz_ctl.config_schemas.large_scale_are"``."""
    return f"{__name__}.{scenario.replace('-', '_')}"


@cache
def schema_for(scenario: str) -> type[ScenarioSchema]:
    """The schema class of ``scenario``.

    Raises
    ------
    ConfigError
        If no schema module exists for it (every scenario file must have one).
    """
    try:
        module = importlib.import_module(module_name(scenario))
    except ModuleNotFoundError as exc:
        if exc.name != module_name(scenario):
            raise
        raise ConfigError(
            f"no configuration schema for scenario {scenario!r} (expected module {module_name(scenario)})"
        ) from None
    schema = getattr(module, "Schema", None)
    if not (isinstance(schema, type) and issubclass(schema, ScenarioSchema)):
        raise ConfigError(f"{module_name(scenario)}.Schema must be a ScenarioSchema subclass")
    return schema


def validate_scenario_config(scenario: str, cfg: Mapping[str, Any], *, source: str | None = None) -> dict[str, Any]:
    """Check ``cfg`` against the schema of ``scenario``; return the validated plain mapping.

    Raises
    ------
    ConfigError
        One line naming every violated dotted key (up to three), what it must
        be and the value found, e.g. ``flexible-link configuration:
        sim.dt must be a finite number > 0, got 0``.
    """
    return validate(schema_for(scenario), cfg, source=source or f"{scenario} configuration")


def check_run_length(scenario: str, cfg: Mapping[str, Any], seconds: float, *, key: str = "--seconds") -> None:
    """Refuse a run of ``seconds`` (e.g. ``lipschitz-ctl run ... --seconds``) beyond the memory budget.

    The run keeps at least the records its offline counterpart keeps for the
    same horizon (the ROS runs rebuild the offline traces for their metrics
    and figures), so the scenario's own estimate of an offline run is used.

    Raises
    ------
    ConfigError
        If ``seconds`` is not a finite number > 0 or the run would not fit.
    """
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not 0 < seconds < float("inf"):
        raise ConfigError(f"{key} must be a finite number of seconds > 0, got {seconds!r}")
    schema = schema_for(scenario)
    try:
        model = schema.model_validate(cfg, context={"budget": memory_budget()})
        check_budget(model.buffers(float(seconds), key, ros=True), memory_budget())
    except PydanticValidationError as exc:
        raise ConfigError(format_errors(f"{scenario} configuration", exc)) from None
    except PydanticCustomError as exc:
        ctx = exc.context or {}
        got = f", got {ctx['got']}" if "got" in ctx else ""
        raise ConfigError(f"{scenario} run: {ctx.get('key', key)} {ctx.get('expected', exc.message())}{got}") from None
