"""The API reference's equation index (docs/api/_ext/thesis_equations.py): what it parses and links."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _extension():
    spec = importlib.util.spec_from_file_location("thesis_equations", REPO / "docs" / "api" / "_ext" /
                                                  "thesis_equations.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["thesis_equations"] = module
    spec.loader.exec_module(module)
    return module


def test_equation_numbers_are_parsed_with_suffixes_primes_and_ranges() -> None:
    ext = _extension()
    text = "solves (2.4) via (2.5); (3.55′), (4.54a), Theorem 6.10 (6.89a/b), laws (4.36-4.38), not (x.1) or (12)"
    found = [(m.group(1), m.group(2), m.group(3), m.group(4)) for m in ext.EQUATION.finditer(text)]
    assert found == [("2", "4", None, ""), ("2", "5", None, ""), ("3", "55", None, "′"), ("4", "54", "a", ""),
                     ("6", "89", "a/b", ""), ("4", "36", None, "")]


def test_index_links_equations_to_the_code_that_cites_them() -> None:
    index = _extension().equation_index(["lipschitz_ctl.design", "lipschitz_ctl.estimation",
                                         "lipschitz_ctl.controllers"])
    assert ("func", "lipschitz_ctl.design.riccati.solve_are") in index[(2, 4, "")]
    assert ("class", "lipschitz_ctl.estimation.lipschitz_observer.LipschitzObserver") in index[(2, 50, "")]
    assert ("class", "lipschitz_ctl.controllers.mechanical.AdaptiveBaseController") in index[(5, 97, "")]
    # every chapter 2-6 has entries, none outside the thesis's chapters
    assert {k[0] for k in index} <= set(range(1, 8)) and {2, 3, 4, 5, 6} <= {k[0] for k in index}
