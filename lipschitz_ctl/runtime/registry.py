"""Scenario runtimes by name, from the entry-point group ``lipschitz_ctl.runtimes``.

A scenario module declares ``RUNTIME`` (:class:`~.spec.ScenarioRuntime`) and registers it in
``pyproject.toml``::

    [project.entry-points."lipschitz_ctl.runtimes"]
    megatorque = "lipschitz_ctl.scenarios.megatorque:RUNTIME"

The nodes, the harness and the replay call :func:`get_runtime`; the scenario module is imported
only then, by name, so no module of ``nodes/`` imports ``scenarios/`` (the layering that
``test/test_import_graph.py`` checks). Another installed package can add runtimes the same way
(docs/decisions.md, "Scenario runtimes").
"""

from __future__ import annotations

from functools import cache
from importlib.metadata import distributions

from ..errors import ConfigError
from .spec import ScenarioRuntime

__all__ = ["GROUP", "get_runtime", "runtime_for_joints", "runtime_names"]

#: Entry-point group of the scenario runtimes.
GROUP = "lipschitz_ctl.runtimes"


@cache
def _entry_points() -> dict[str, str]:
    """``{name: "module:attribute"}`` of the group over every installed distribution.

    Unlike ``entry_points(group=...)``, which keeps only the first distribution of a name, this
    reads all of them: a source tree on ``sys.path`` can carry a stale ``lipschitz_ctl.egg-info``
    (colcon's build writes one) that would hide the runtimes of the current install. The same
    entry point found twice counts once; two different targets for one name are an error.
    """
    found: dict[str, str] = {}
    for dist in distributions():
        for ep in dist.entry_points:
            if ep.group != GROUP:
                continue
            if ep.name in found and found[ep.name] != ep.value:
                raise ConfigError(f"runtime {ep.name!r} registered twice: {found[ep.name]} and {ep.value}")
            found[ep.name] = ep.value
    return found


def runtime_names() -> tuple[str, ...]:
    """Names of every registered runtime, sorted."""
    return tuple(sorted(_entry_points()))


@cache
def get_runtime(name: str) -> ScenarioRuntime:
    """The runtime registered as ``name`` (its scenario module is imported now).

    Raises
    ------
    ConfigError
        If no runtime has that name (the message lists the registered ones), or the entry
        point does not hold a ScenarioRuntime of that name.
    """
    eps = _entry_points()
    if name not in eps:
        raise ConfigError(f"scenario {name!r} has no ROS runtime; registered: {list(runtime_names())} "
                          f"(entry-point group {GROUP!r}; after adding one, reinstall: make setup)")
    from importlib import import_module

    module, _, attr = eps[name].partition(":")
    rt = getattr(import_module(module), attr)
    if not isinstance(rt, ScenarioRuntime) or rt.name != name:
        raise ConfigError(f"entry point {name} = {eps[name]} is not the ScenarioRuntime named {name!r}")
    return rt


def runtime_for_joints(joints: tuple[str, ...]) -> ScenarioRuntime:
    """The one registered runtime whose joints are ``joints`` (any order).

    Raises
    ------
    ConfigError
        If none or several runtimes have these joints.
    """
    hits = [n for n in runtime_names() if set(get_runtime(n).joint_names) == set(joints)]
    if len(hits) != 1:
        raise ConfigError(f"cannot tell the scenario from joints {list(joints)} (runtimes with them: {hits}); "
                          "pass --scenario")
    return get_runtime(hits[0])


#: Chapter 3 scenarios that run over ROS as an interconnected-plant node plus one controller node
#: per subsystem (``harness.large_scale``), outside the plant/observer/estimator/controller quartet
#: that a :class:`ScenarioRuntime` wires.
DECENTRALIZED_RUNS = ("large-scale-are", "large-scale-lmi")


def ros_run_names() -> list[str]:
    """Every scenario ``lipschitz-ctl run`` accepts: the registered runtimes and the decentralized runs."""
    return sorted({*runtime_names(), *DECENTRALIZED_RUNS})
