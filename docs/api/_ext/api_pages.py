"""Generate the API reference pages from the package tree (one page per package, automodule per module).

Written into ``_generated/`` (git-ignored) when the builder starts. A package's
``__init__`` contributes only its docstring: its re-exports are documented where
they are defined, so nothing is described twice. After the build, every name of
``lipschitz_ctl.design.__all__`` and every runtime class with a ``step`` method must
have been documented, or the build warns (and fails, warnings being errors).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from pathlib import Path
from typing import Any

from sphinx.application import Sphinx
from sphinx.util import logging

logger = logging.getLogger(__name__)

OUT = "_generated"


def _modules(package: str) -> list[str]:
    """The modules directly in ``package`` (not in its subpackages), private ones included."""
    pkg = importlib.import_module(package)
    return [f"{package}.{m.name}" for m in pkgutil.iter_modules(pkg.__path__) if not m.ispkg]


def _page(package: str) -> str:
    title = f"``{package}``"
    lines = [title, "=" * len(title), "", f".. automodule:: {package}", "   :no-members:", ""]
    exported = getattr(importlib.import_module(package), "__all__", [])
    for mod in _modules(package):
        head = f"``{mod}``"
        lines += [head, "-" * len(head), "", f".. automodule:: {mod}"]
        if mod.rsplit(".", 1)[1].startswith("_"):
            # a private module: only what the package re-exports from it is public
            module = importlib.import_module(mod)
            names = [n for n in exported if getattr(getattr(module, n, None), "__module__", None) == mod]
            others = sorted(n for n in vars(module) if not n.startswith("_") and n not in names)
            # exclude-members as well: Sphinx 9 still formats documented module attributes (e.g. a type
            # alias NDArray[Any], which fails) unless they are excluded by name
            lines += [f"   :members: {', '.join(names)}", f"   :exclude-members: {', '.join(others)}"] if names \
                else ["   :no-members:"]
        lines.append("")
    return "\n".join(lines)


def generate(app: Sphinx) -> None:
    out = Path(app.srcdir) / OUT
    out.mkdir(exist_ok=True)
    for package in app.config.api_packages:
        path = out / f"{package}.rst"
        text = _page(package)
        if not path.is_file() or path.read_text() != text:  # unchanged files keep incremental builds cheap
            path.write_text(text)


def _documented(app: Sphinx) -> set[str]:
    return set(app.env.get_domain("py").objects)  # type: ignore[attr-defined]


def _full_name(obj: Any) -> str:
    return f"{obj.__module__}.{obj.__qualname__}"


def check_coverage(app: Sphinx, exception: BaseException | None) -> None:
    if exception is not None:
        return
    documented = _documented(app)
    design = importlib.import_module("lipschitz_ctl.design")
    for name in design.__all__:
        full = _full_name(getattr(design, name))
        if full not in documented:
            logger.warning(f"lipschitz_ctl.design.{name} ({full}) is not in the API reference")
    for package in ("lipschitz_ctl.estimation", "lipschitz_ctl.controllers"):
        for mod in _modules(package):
            module = importlib.import_module(mod)
            for _, cls in inspect.getmembers(module, inspect.isclass):
                if cls.__module__ == mod and hasattr(cls, "step") and not cls.__name__.startswith("_"):
                    if _full_name(cls) not in documented:
                        logger.warning(f"step class {_full_name(cls)} is not in the API reference")


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_config_value("api_packages", [], "env")
    app.connect("builder-inited", generate)
    app.connect("build-finished", check_coverage)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
