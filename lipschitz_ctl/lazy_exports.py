"""Module-level lazy re-exports (PEP 562): a package names where each public name lives, imported on first use.

Used by :mod:`lipschitz_ctl.design` (python-control and cvxpy load only when used) and
:mod:`lipschitz_ctl.design.decentralized` (cvxpy, the ``[lmi]`` extra, only for the LMI route).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any


def resolve(package: str, exports: Mapping[str, str], name: str) -> Any:
    """``package.name`` from the relative module ``exports[name]``; AttributeError for other names."""
    if name in exports:
        return getattr(importlib.import_module(exports[name], package), name)
    raise AttributeError(f"module {package!r} has no attribute {name!r}")


def names(namespace: Mapping[str, Any], exports: Mapping[str, str]) -> list[str]:
    """``dir()`` of a package with lazy exports: what is bound plus what can be resolved."""
    return sorted([*namespace, *exports])
