"""Sphinx configuration of the lipschitz_ctl API reference (``make docs``; warnings are errors).

The reference pages are generated at build time from the package tree
(``_ext/api_pages.py``): one page per (sub)package with an ``automodule`` of every
module in it, so a class that moves to another module follows automatically.
The chapter pages link the thesis's equations to the functions and classes
whose docstrings cite them (``_ext/thesis_equations.py``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import tomllib

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parents[1]))  # the source tree, so the docs document this checkout

project = "lipschitz_ctl"
author = "lipschitz_ctl developers"
copyright = "lipschitz_ctl developers"
release = tomllib.loads((HERE.parents[1] / "pyproject.toml").read_text())["project"]["version"]

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "api_pages",
    "thesis_equations",
]

# Packages whose every module gets an automodule (api_pages) and whose docstrings are
# scanned for equation numbers (thesis_equations).
api_packages = [
    "lipschitz_ctl.design",
    "lipschitz_ctl.design.bounds",
    "lipschitz_ctl.design.decentralized",
    "lipschitz_ctl.design.adaptive",
    "lipschitz_ctl.estimation",
    "lipschitz_ctl.controllers",
    "lipschitz_ctl.models",
]

autodoc_default_options = {"members": True, "show-inheritance": True, "member-order": "bysource"}
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
numpydoc_show_class_members = False  # members are documented by autodoc, not listed twice
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

exclude_patterns = ["_build"]
templates_path: list[str] = []
html_theme = "alabaster"
html_static_path: list[str] = []
html_theme_options = {"description": "Adaptive output feedback control of nonlinear systems", "page_width": "1100px"}
