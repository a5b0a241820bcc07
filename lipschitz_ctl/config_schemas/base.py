"""Base classes of the scenario schemas, the one-line error format and the memory budget.

A scenario schema is a pydantic model of the whole ``config/<scenario>.yaml``:
one :class:`Section` subclass per mapping, fields typed with the checks of
:mod:`.fields`, unknown keys refused. Constraints between fields (matrix
shapes that must agree, a window that must be a multiple of the period, a
horizon within the memory budget) go in :meth:`ScenarioSchema.check`, which
runs once every field is valid and reports through :func:`fail` with the full
dotted key.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict, ValidationInfo, model_validator
from pydantic import ValidationError as PydanticValidationError
from pydantic_core import ErrorDetails, PydanticCustomError

from ..errors import ConfigError
from .fields import ERROR_TYPE, show

#: Default memory budget of one offline run's recorded arrays, bytes (override: env var below, in MiB).
DEFAULT_MEMORY_BUDGET = 2 * 1024**3
MEMORY_BUDGET_ENV = "LIPSCHITZ_CTL_MEMORY_BUDGET_MB"
#: How many errors one line lists before "(and N more)".
MAX_LISTED = 3


class Section(BaseModel):
    """One mapping of a scenario file: unknown keys are errors (a typo must not be ignored)."""

    model_config = ConfigDict(extra="forbid", validate_default=False, frozen=True)


_UNSET: Any = object()


def fail(key: str, expected: str, got: Any = _UNSET) -> None:
    """Report a cross-field violation of ``key`` from :meth:`ScenarioSchema.check`.

    ``expected`` reads after the key ("must be >= sim.dt = 0.001"); ``got``
    is the value found (omit it when ``expected`` already says).
    """
    ctx = {"expected": expected, "key": key}
    if got is not _UNSET:
        ctx["got"] = show(got)
    raise PydanticCustomError(ERROR_TYPE, "{expected}", ctx)


def key_text(loc: Sequence[int | str]) -> str:
    """``("design", "tunings", 0, "eta")`` -> ``"design.tunings[0].eta"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def error_text(err: ErrorDetails) -> str:
    """One pydantic error as ``"<dotted key> <what was expected>, got <value>"``."""
    ctx = err.get("ctx") or {}
    loc = err["loc"]
    if err["type"] == ERROR_TYPE:
        key = ctx.get("key") or key_text(loc) + ctx.get("sub", "")
        got = f", got {ctx['got']}" if "got" in ctx else ""
        return f"{key or '(top level)'} {ctx['expected']}{got}"
    key = key_text(loc) or "(top level)"
    if err["type"] == "missing":
        return f"{key} is required but missing"
    if err["type"] == "extra_forbidden":
        return f"{key} is not a known key here"
    if err["type"] in ("model_type", "dict_type", "model_attributes_type"):
        return f"{key} must be a mapping of keys to values, got {show(err.get('input'))}"
    msg = err["msg"].replace("Input should be", "must be").replace("Value error, ", "")
    return f"{key} {msg}, got {show(err.get('input'))}"


def format_errors(source: str, exc: PydanticValidationError) -> str:
    """All errors of ``exc`` on one line: ``"<source>: <error>; <error> (and N more)"``."""
    texts = list(dict.fromkeys(error_text(e) for e in exc.errors()))
    line = "; ".join(texts[:MAX_LISTED])
    if len(texts) > MAX_LISTED:
        line += f" (and {len(texts) - MAX_LISTED} more)"
    return f"{source}: {line}"


# ------------------------------------------------------------------ memory
def memory_budget() -> int:
    """Bytes one offline run may keep: ``$LIPSCHITZ_CTL_MEMORY_BUDGET_MB`` MiB, default 2 GiB.

    Raises
    ------
    ConfigError
        If the variable is set but not a positive number.
    """
    raw = os.environ.get(MEMORY_BUDGET_ENV)
    if raw is None or raw == "":
        return DEFAULT_MEMORY_BUDGET
    try:
        mb = float(raw)
    except ValueError:
        mb = float("nan")
    if not (math.isfinite(mb) and mb > 0):
        raise ConfigError(f"{MEMORY_BUDGET_ENV} must be a number of MiB > 0, got {raw!r}")
    return int(mb * 1024**2)


def human_bytes(n: float) -> str:
    """``3.2e10`` -> ``"29.8 GiB"``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n:.0f} B"
        n /= 1024
    return f"{n:.1f} PiB"  # pragma: no cover


@dataclass(frozen=True)
class Buffer:
    """What one run keeps in memory: ``samples`` records of ``bytes_per_sample`` bytes each.

    ``settings`` maps the keys that set ``samples`` to their values (the
    first is the key named in the error); ``what`` says which records these are.
    """

    settings: tuple[tuple[str, Any], ...]
    samples: float
    bytes_per_sample: float
    what: str

    @property
    def bytes(self) -> float:
        return self.samples * self.bytes_per_sample


def samples(t_final: float, dt: float, every: int = 1) -> float:
    """Samples a run of ``t_final`` s recording every ``every``-th step of ``dt`` keeps (a float: may be huge)."""
    return math.floor(t_final / dt / every) + 2


def check_budget(buffers: Iterable[Buffer], budget: int) -> None:
    """Refuse (via :func:`fail`) a run whose buffers together exceed ``budget`` bytes."""
    bufs = list(buffers)
    total = sum(b.bytes for b in bufs)
    if total <= budget or not bufs:
        return
    worst = max(bufs, key=lambda b: b.bytes)
    key, value = worst.settings[0]
    others = "".join(f", {k} = {v:g}" if isinstance(v, float) else f", {k} = {v!r}" for k, v in worst.settings[1:])
    decimate = next((k for k, _ in worst.settings if k.endswith("record_every")), None)
    fail(
        key,
        f"= {value:g}{others} makes the run keep {worst.samples:.3g} samples ({worst.what}): "
        f"{human_bytes(total)}, over the memory budget of {human_bytes(budget)} (${MEMORY_BUDGET_ENV}); "
        f"shorten {key}" + (f" or raise {decimate}" if decimate else ""),
    )


class ScenarioSchema(Section):
    """Root of a scenario file's schema.

    Subclasses declare the sections as fields and may override
    :meth:`check` (cross-field constraints) and :meth:`buffers` (what a run
    of ``t_final`` seconds keeps in memory, offline or over ROS).

    ``short_run`` lists ``dotted.key=value`` overrides that turn the scenario
    into a quick run (a few periods, the cheapest design sweep) for the
    configuration fuzz test.
    """

    short_run: ClassVar[tuple[str, ...]] = ()

    def check(self) -> None:
        """Cross-field constraints; call :func:`fail` on the first violation."""

    def buffers(self, t_final: float | None = None, t_key: str = "sim.t_final", *, ros: bool = False
                ) -> list[Buffer]:
        """Recorded arrays of one run of ``t_final`` s (``None``: the configured horizon), named by ``t_key``.

        ``ros=True``: the in-process ROS run (``lipschitz-ctl run --seconds``), which rebuilds the
        offline traces of the runs it makes for its metrics and figures.
        """
        return []

    @model_validator(mode="after")
    def _cross_field(self, info: ValidationInfo) -> ScenarioSchema:
        self.check()
        ctx = info.context or {}
        check_budget(self.buffers(), int(ctx.get("budget", DEFAULT_MEMORY_BUDGET)))
        return self


def validate(schema: type[ScenarioSchema], cfg: Mapping[str, Any], *, source: str) -> dict[str, Any]:
    """Validate ``cfg`` against ``schema``; return it as plain data (the keys given, values normalised).

    Raises
    ------
    ConfigError
        One line: ``source``, then each violated key with what it must be and the value found.
    """
    budget = memory_budget()
    try:
        model = schema.model_validate(cfg, context={"budget": budget})
    except PydanticValidationError as exc:
        raise ConfigError(format_errors(source, exc)) from None
    return model.model_dump(exclude_unset=True)
