"""Fuzz every key of every scenario file ``config/<scenario>.yaml``.

The keys are found by walking the YAML (no hand list). Each key, and for a
list or matrix also its first element, is set to a wrong type, zero, a
negative, NaN and two huge values. Accepted outcomes only:

(a) the schema refuses it at load: a one-line ``ConfigError`` naming the key;
(b) the design and a shortened simulation (the schema's ``short_run``
    overrides, except the fuzzed key) run — ``simulate`` runs the whole
    design itself, so a scenario is simulated if it can be, else designed;
    if the *design* then fails, it is
    a thesis condition or a numerical failure (``AssumptionError`` /
    ``NumericalError``), one line, naming the changed key (the CLI appends
    the user's change, as ``naming_changes`` does here).

Anything else — a traceback-type exception, a ``ValidationError`` raised by
the numerics for a value the schema let through, a multi-line message, a run
that returns non-finite numbers without saying that it diverged — fails the
test and is listed.
"""

from __future__ import annotations

import copy
import math
import re
import time
from collections.abc import Iterator
from functools import cache
from typing import Any

import pytest

from lipschitz_ctl.config import apply_overrides, config_dir, load_yaml, naming_changes
from lipschitz_ctl.config_schemas import schema_for, validate_scenario_config
from lipschitz_ctl.config_schemas.base import key_text
from lipschitz_ctl.errors import AssumptionError, ConfigError, LipschitzCtlError, NumericalError
from lipschitz_ctl.scenarios import all_scenarios

#: Wrong type, zero, negative, NaN, huge (1e9: plausible but absurd; 1e300: overflow).
FUZZ_VALUES: tuple[Any, ...] = ("abc", 0, -1, math.nan, 1e9, 1e300)
SCENARIOS = sorted(all_scenarios())

Path = tuple[str | int, ...]


def _is_section_list(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def walk(node: Any, path: Path = ()) -> Iterator[tuple[Path, Any]]:
    """Every leaf key of a YAML mapping: ``(path, value)``; lists of mappings are walked into."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from walk(v, (*path, k))
    elif _is_section_list(node):
        for i, v in enumerate(node):
            yield from walk(v, (*path, i))
    else:
        yield path, node


def first_element(value: Any) -> Path | None:
    """Index path of the first scalar inside a list/matrix value (``(0,)`` or ``(0, 0)``), if any."""
    path: Path = ()
    while isinstance(value, list) and value:
        path = (*path, 0)
        value = value[0]
    return path or None


@cache
def _shipped(name: str) -> dict[str, Any]:
    return load_yaml(config_dir() / f"{name}.yaml")


def fuzz_cases(name: str) -> list[tuple[str, Path, Any]]:
    """``(key text, path, value)`` for every key (and first list element) of ``config/<name>.yaml``."""
    raw = _shipped(name)
    cases = []
    for path, value in walk(raw):
        targets = [path]
        elem = first_element(value)
        if elem is not None:
            targets.append((*path, *elem))
        for target in targets:
            for v in FUZZ_VALUES:
                cases.append((key_text(path), target, v))
    return cases


def _set(cfg: dict[str, Any], path: Path, value: Any) -> None:
    node: Any = cfg
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value


def names_key(message: str, key: str) -> bool:
    """Whether ``message`` names ``key`` as a whole dotted key (``sim.dt`` is not named by ``sim.dtx``)."""
    return re.search(re.escape(key) + r"(?![A-Za-z0-9_])", message) is not None


def _short_run(name: str, key: str) -> list[str]:
    """The schema's short-run overrides, without those of the fuzzed key (or a key inside it)."""
    out = []
    for text in schema_for(name).short_run:
        k = text.partition("=")[0]
        if k == key or key.startswith(k + ".") or k.startswith(key + ".") or key.startswith(k + "["):
            continue
        out.append(text)
    return out


def non_finite(value: Any, where: str = "") -> list[str]:
    """Paths of the NaN/Inf floats in a nested result."""
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in non_finite(v, f"{where}.{k}")]
    if isinstance(value, (list, tuple)):
        return [p for i, v in enumerate(value) for p in non_finite(v, f"{where}[{i}]")]
    if isinstance(value, float) and not math.isfinite(value):
        return [where]
    return []


def reports_divergence(value: Any) -> bool:
    """Whether a result says a run diverged (``"diverged": True`` somewhere)."""
    if isinstance(value, dict):
        return value.get("diverged") is True or any(reports_divergence(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return any(reports_divergence(v) for v in value)
    return False


def run_case(name: str, key: str, path: Path, value: Any) -> tuple[str, str | None]:
    """Outcome of one fuzz case: ``(kind, problem)``; ``problem`` is None when the outcome is acceptable."""
    scenario = all_scenarios()[name]
    cfg = apply_overrides(_shipped(name), _short_run(name, key))
    _set(cfg, path, copy.deepcopy(value))
    change = f"{key_text(path)}={value!r}"
    try:
        valid = validate_scenario_config(name, cfg)
    except ConfigError as exc:
        msg = str(exc)
        if "\n" in msg:
            return "refused", f"{change}: multi-line ConfigError {msg!r}"
        if not names_key(msg, key):
            return "refused", f"{change}: ConfigError does not name {key!r}: {msg}"
        return "refused", None
    except Exception as exc:
        return "crash", f"{change}: validation raised {type(exc).__name__}: {exc}"
    try:
        with naming_changes([change]):
            if scenario.simulate is not None:
                result: Any = scenario.simulate(valid, None).metrics  # designs first
            else:
                assert scenario.design is not None
                result = scenario.design(valid)
    except (AssumptionError, NumericalError) as exc:
        msg = str(exc)
        if "\n" in msg or not names_key(msg, key):
            return "design failed", f"{change}: design error not one line naming the key: {msg!r}"
        return "design failed", None
    except LipschitzCtlError as exc:
        return "leak", f"{change}: passed the schema, then {type(exc).__name__}: {exc}"
    except Exception as exc:
        return "crash", f"{change}: passed the schema, then {type(exc).__name__}: {exc}"
    bad = non_finite(result)
    if bad and not reports_divergence(result):
        return "ran", f"{change}: ran but returned non-finite {bad[:3]} without reporting a divergence"
    return "ran", None


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_key_of_the_scenario_file_is_refused_cleanly_or_runs(name: str) -> None:
    cases = fuzz_cases(name)
    assert len(cases) >= 5 * len(FUZZ_VALUES)
    t0 = time.perf_counter()
    counts: dict[str, int] = {}
    problems = []
    for key, path, value in cases:
        kind, problem = run_case(name, key, path, value)
        counts[kind] = counts.get(kind, 0) + 1
        if problem is not None:
            problems.append(problem)
    elapsed = time.perf_counter() - t0
    print(f"{name}: {len(cases)} cases in {elapsed:.1f} s: {counts}")
    assert not problems, f"{len(problems)} of {len(cases)} cases misbehave:\n" + "\n".join(problems)
    assert counts.get("refused", 0) > counts.get("ran", 0), "the schema should refuse most fuzzed values"


def test_every_config_file_is_a_scenario_with_a_schema_or_a_node_parameter_file() -> None:
    for path in sorted(config_dir().glob("*.yaml")):
        data = load_yaml(path)
        if all(isinstance(v, dict) and "ros__parameters" in v for v in data.values()):
            continue  # node parameters: validated by the nodes' ParamSpecs
        assert path.stem in all_scenarios(), f"{path.name} is neither a scenario file nor a node parameter file"
        schema_for(path.stem)  # raises ConfigError when the schema module is missing


def test_the_walk_finds_nested_keys_list_entries_and_elements() -> None:
    cases = {(key, path) for key, path, _ in fuzz_cases("large-scale-are")}
    assert ("design.tunings[1].amplification", ("design", "tunings", 1, "amplification")) in cases
    assert ("plant.alpha", ("plant", "alpha", 0)) in cases
    cases = {(key, path) for key, path, _ in fuzz_cases("flexible-link")}
    assert ("model.A", ("model", "A", 0, 0)) in cases and ("thesis.P_o", ("thesis", "P_o")) in cases


def test_names_key_matches_whole_keys_only() -> None:
    assert names_key("sim.dt must be > 0, got 0", "sim.dt")
    assert names_key("model.A[0][0] must be a finite number", "model.A")
    assert not names_key("sim.dtx must be > 0", "sim.dt")
    assert not names_key("noise.t_final must be", "sim.t_final")
