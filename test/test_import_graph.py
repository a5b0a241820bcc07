"""The layering of lipschitz_ctl, checked on its import graph (grimp; every import statement, lazy ones too).

* no import cycle among the modules of ``lipschitz_ctl`` (and ``msg_utils``);
* ``nodes/`` imports nothing from ``scenarios/`` or ``harness/`` (a node never knows a scenario:
  it looks its runtime up by name, :mod:`lipschitz_ctl.runtime.registry`);
* ``scenarios/`` never imports ``harness/``; the low layers (``runtime/``, ``pipelines/``, the
  library) import neither ``nodes/`` nor ``harness/`` nor ``scenarios/``.
"""

from __future__ import annotations

import grimp
import pytest

PKG = "lipschitz_ctl"


@pytest.fixture(scope="module")
def graph() -> grimp.ImportGraph:
    return grimp.build_graph(PKG, "msg_utils", include_external_packages=False, cache_dir=None)


def _cycles(graph: grimp.ImportGraph) -> list[list[str]]:
    """Strongly connected components with more than one module, or a module importing itself (Tarjan)."""
    mods = sorted(graph.modules)
    succ = {m: sorted(graph.find_modules_directly_imported_by(m)) for m in mods}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in mods:
        if root in index:
            continue
        work = [(root, iter(succ[root]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            nxt = next(it, None)
            if nxt is not None:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on.add(nxt)
                    work.append((nxt, iter(succ[nxt])))
                elif nxt in on:
                    low[v] = min(low[v], index[nxt])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1 or v in succ[v]:
                    out.append(sorted(comp))
    return out


def test_the_cycle_finder_finds_a_cycle() -> None:
    g = grimp.ImportGraph()
    for m in ("a", "a.x", "a.y", "a.z"):
        g.add_module(m)
    g.add_import(importer="a.x", imported="a.y")
    g.add_import(importer="a.y", imported="a.z")
    g.add_import(importer="a.z", imported="a.x")
    assert _cycles(g) == [["a.x", "a.y", "a.z"]]


def test_no_import_cycle(graph: grimp.ImportGraph) -> None:
    assert _cycles(graph) == []


# Those subpackages of lipschitz_ctl that must not import the next ones up.
FORBIDDEN = {
    "nodes": ("scenarios", "harness", "replay", "cli", "report"),
    "scenarios": ("harness", "nodes", "replay", "cli", "report"),
    "runtime": ("scenarios", "harness", "nodes", "pipelines", "replay", "cli"),
    "pipelines": ("scenarios", "harness", "nodes", "replay", "cli"),
    "controllers": ("scenarios", "harness", "nodes", "pipelines", "runtime"),
    "estimation": ("controllers", "scenarios", "harness", "nodes", "pipelines", "runtime"),
    "models": ("controllers", "estimation", "scenarios", "harness", "nodes", "pipelines", "runtime"),
    "drivers": ("scenarios", "harness", "nodes", "pipelines", "replay"),
}


@pytest.mark.parametrize("low", sorted(FORBIDDEN))
def test_layers_point_down(graph: grimp.ImportGraph, low: str) -> None:
    bad = []
    for high in FORBIDDEN[low]:
        chains = graph.find_shortest_chains(importer=f"{PKG}.{low}", imported=f"{PKG}.{high}", as_packages=True)
        bad += [" -> ".join(c) for c in sorted(chains)]
    assert bad == [], f"{low}/ must not import {FORBIDDEN[low]}: {bad}"


def test_the_layer_check_sees_lazy_imports(graph: grimp.ImportGraph) -> None:
    """The harness imports the nodes inside functions as well as at the top: grimp sees both kinds."""
    assert graph.direct_import_exists(importer=f"{PKG}.harness.loop", imported=f"{PKG}.nodes.plant")
    assert graph.direct_import_exists(importer=f"{PKG}.cli", imported=f"{PKG}.harness")  # inside cmd_run
