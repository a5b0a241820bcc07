"""What a scenario is: one thesis example as configuration + design + simulation.

A scenario module in this package exports ``SCENARIOS: list[Scenario]``; the
registry (:mod:`lipschitz_ctl.scenarios`) discovers them, so adding an example
never means editing a central list.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError


@dataclass(frozen=True)
class Comparison:
    """One printed thesis number next to ours.

    ``relation`` is ``"≈"`` for a printed value (compared by relative error) or
    ``"<"``/``">"`` for a printed bound (ours must be below/above it).
    """

    quantity: str
    ours: float | None
    thesis: float | None
    note: str = ""
    relation: str = "≈"

    @property
    def rel_error(self) -> float | None:
        """``|ours - thesis| / |thesis|`` for a printed value (``None`` for bounds, missing values or 0)."""
        if self.relation != "≈" or self.ours is None or self.thesis is None or self.thesis == 0:
            return None
        return abs(self.ours - self.thesis) / abs(self.thesis)

    @property
    def satisfied(self) -> bool | None:
        """For a bound: whether ours respects it; ``None`` for values or missing numbers."""
        if self.relation == "≈" or self.ours is None or self.thesis is None:
            return None
        return self.ours < self.thesis if self.relation == "<" else self.ours > self.thesis

    @property
    def thesis_text(self) -> str:
        """The printed number as shown in tables (with the bound's relation)."""
        if self.thesis is None:
            return "-"
        value = f"{self.thesis:.6g}"
        return value if self.relation == "≈" else f"{self.relation} {value}"

    def as_dict(self) -> dict[str, Any]:
        return {
            "quantity": self.quantity,
            "ours": self.ours,
            "thesis": self.thesis,
            "relation": self.relation,
            "rel_error": self.rel_error,
            "satisfied": self.satisfied,
            "note": self.note,
        }


@dataclass
class ScenarioResult:
    """What a simulation or ROS run produced."""

    metrics: dict[str, Any]
    comparison: list[Comparison] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    artifacts: dict[str, Path] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class CliOption:
    """A scenario-specific CLI flag that sets one configuration key.

    ``CliOption("--case", "case", int, "parameter set of Table 5.1 (1-5)")``
    makes ``simulate example-5-1 --case 3`` equal to ``--set case=3``.
    """

    flag: str
    key: str
    type: Callable[[str], Any]
    help: str


#: A design step returns one JSON-able mapping, or a list of them (one per case, e.g. Example 4.1).
DesignFn = Callable[[Mapping[str, Any]], dict[str, Any] | list[dict[str, Any]]]
SimulateFn = Callable[[Mapping[str, Any], Path | None], ScenarioResult]


@dataclass(frozen=True)
class Scenario:
    """A runnable thesis example (offline). Whether it also runs over ROS is decided by its
    runtime, registered by the same name (:mod:`lipschitz_ctl.runtime.registry`).

    Attributes
    ----------
    name
        CLI name, also the config file stem (``config/<name>.yaml``).
    summary
        One line for ``lipschitz-ctl list``.
    section
        Where it is in the thesis, e.g. ``"Example 2.1 (Sec. 2.6)"``.
    design
        ``design(cfg) -> dict`` of JSON-able design values, or ``None``.
    simulate
        ``simulate(cfg, out_dir) -> ScenarioResult`` (offline), or ``None``;
        ``out_dir=None`` computes the metrics without writing figures. A
        simulation runs the scenario's whole design step itself.
    options
        Extra CLI flags mapping to configuration keys.
    report_variants
        ``(label, overrides)`` pairs: ``lipschitz-ctl report`` simulates each
        (e.g. the five parameter sets of Example 5.1); empty means one run.
    """

    name: str
    summary: str
    section: str
    design: DesignFn | None = None
    simulate: SimulateFn | None = None
    options: Sequence[CliOption] = ()
    report_variants: Sequence[tuple[str, Sequence[str]]] = ()


def to_jsonable(value: Any) -> Any:
    """Convert numpy arrays/scalars, paths and dataclass-like values to JSON types.

    Non-finite floats become ``None`` (JSON has no NaN).
    """
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        x = float(value)
        return x if math.isfinite(x) else None
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, Comparison):
        return to_jsonable(value.as_dict())
    return value


def dumps(value: Any) -> str:
    """JSON text of ``value`` (via :func:`to_jsonable`)."""
    return json.dumps(to_jsonable(value), indent=2)


def write_metrics(result: ScenarioResult, out_dir: Path, name: str = "metrics.json") -> Path:
    """Write ``result.metrics`` (plus the comparison table) as JSON into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / name
    payload = dict(result.metrics)
    path.write_text(dumps(payload) + "\n")
    (out_dir / "comparison.json").write_text(dumps([c.as_dict() for c in result.comparison]) + "\n")
    result.artifacts.setdefault("metrics", path)
    return path


def require_keys(cfg: Mapping[str, Any], keys: Sequence[str], where: str) -> None:
    """Raise :class:`ConfigError` listing every missing key of ``cfg``."""
    missing = [k for k in keys if k not in cfg]
    if missing:
        raise ConfigError(f"{where}: missing keys {missing}")
