"""``.. thesis-equations:: N``: a table linking the thesis's equations of chapter N to the code.

Built from the docstrings (the standards require every function that implements
an equation to cite its number): each ``(N.k)`` / ``(N.ka)`` / ``(N.k′)`` cited in
the docstring of a module, function, class or method of the ``api_packages``
becomes a link to that object, so the table cannot drift from the code.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from collections import defaultdict
from collections.abc import Iterator
from typing import Any

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective

EQUATION = re.compile(r"\((\d)\.(\d+)([a-z](?:/[a-z])*)?([′']{0,2})(?:\s*[-–]\s*(?:\d\.)?\d+[a-z]?[′']?)?\)")


def _objects(packages: list[str]) -> Iterator[tuple[str, str, str]]:
    """(role, full name, docstring) of every documented module, function, class and method."""
    seen: set[str] = set()
    for package in packages:
        pkg = importlib.import_module(package)
        for info in pkgutil.iter_modules(pkg.__path__):
            if info.ispkg:
                continue
            name = f"{package}.{info.name}"
            if name in seen:
                continue
            seen.add(name)
            module = importlib.import_module(name)
            yield "mod", name, inspect.getdoc(module) or ""
            public = getattr(module, "__all__", None)
            for attr, obj in vars(module).items():
                if getattr(obj, "__module__", None) != name or attr.startswith("_"):
                    continue
                if public is not None and attr not in public:
                    continue
                if inspect.isfunction(obj):
                    yield "func", f"{name}.{attr}", inspect.getdoc(obj) or ""
                elif inspect.isclass(obj):
                    yield "class", f"{name}.{attr}", inspect.getdoc(obj) or ""
                    for meth, fn in vars(obj).items():
                        fn = fn.__func__ if isinstance(fn, (staticmethod, classmethod)) else fn
                        if inspect.isfunction(fn) and not meth.startswith("_") and fn.__doc__:
                            yield "meth", f"{name}.{attr}.{meth}", inspect.getdoc(fn) or ""


def equation_index(packages: list[str]) -> dict[tuple[int, int, str], list[tuple[str, str]]]:
    """(chapter, number, suffix) → [(role, full name), ...] for every cited equation."""
    index: dict[tuple[int, int, str], list[tuple[str, str]]] = defaultdict(list)
    for role, full, doc in _objects(packages):
        for m in EQUATION.finditer(doc):
            key = (int(m.group(1)), int(m.group(2)), (m.group(3) or "") + m.group(4).replace("'", "′"))
            if (role, full) not in index[key]:
                index[key].append((role, full))
    return index


def _short(full: str) -> str:
    parts = full.split(".")
    # lipschitz_ctl.design.riccati.solve_are -> riccati.solve_are; keep Class.method
    return ".".join(parts[-3:]) if len(parts) > 4 and parts[-2][:1].isupper() else ".".join(parts[-2:])


class ThesisEquations(SphinxDirective):
    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        chapter = int(self.arguments[0])
        index = equation_index(self.config.api_packages)
        rows = sorted(k for k in index if k[0] == chapter)
        if not rows:
            raise self.error(f"no docstring cites an equation of chapter {chapter}")
        lines = [".. list-table::", "   :header-rows: 1", "   :widths: 12 88", "",
                 "   * - Equation", "     - Implemented or used by"]
        for key in rows:
            refs = ", ".join(f":py:{role}:`{_short(full)} <{full}>`" for role, full in index[key])
            lines += [f"   * - ({key[0]}.{key[1]}{key[2]})", f"     - {refs}"]
        container = nodes.container()
        self.state.nested_parse(StringList(lines), self.content_offset, container)
        return container.children


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_directive("thesis-equations", ThesisEquations)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
