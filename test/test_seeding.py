"""Every random generator in the repository is seeded with a fixed value (reproducible runs and tests).

Scans the source (library, msg_utils, tests, benchmarks) for what makes a run
irreproducible: ``np.random.default_rng()`` without a seed, a seed computed by
``hash()`` (string hashes change with PYTHONHASHSEED), numpy's legacy global
generator (``np.random.rand``, ``np.random.seed``, ...) and the stdlib ``random``.
"""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FOLDERS = ("lipschitz_ctl", "msg_utils", "test", "benchmarks")
# numpy's legacy module-level functions (global state); default_rng/Generator are fine
LEGACY = {"seed", "rand", "randn", "randint", "random", "random_sample", "normal", "uniform", "choice",
          "standard_normal", "permutation", "shuffle", "RandomState"}


def _dotted(node: ast.AST) -> str:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
    return ".".join(reversed(parts))


def unseeded_calls(source: str) -> list[tuple[int, str]]:
    """(line, what) for every irreproducible random call in ``source``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import | ast.ImportFrom):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            if "random" in names:
                found.append((node.lineno, "stdlib random"))
        if not isinstance(node, ast.Call):
            continue
        name = _dotted(node.func)
        if name.endswith("default_rng"):
            if not node.args and not node.keywords:
                found.append((node.lineno, "default_rng() without a seed"))
            elif any(isinstance(n, ast.Call) and _dotted(n.func) == "hash" for a in node.args for n in ast.walk(a)):
                found.append((node.lineno, "default_rng(hash(...))"))
        elif name.split(".")[:2] in (["np", "random"], ["numpy", "random"]) and name.split(".")[-1] in LEGACY:
            found.append((node.lineno, f"legacy global generator {name}"))
    return found


def test_the_scanner_finds_what_it_looks_for() -> None:
    bad = (
        "import numpy as np\nimport random\nnp.random.default_rng()\n"
        "np.random.default_rng(hash(('a', 'b')) % 2**32)\nnp.random.seed(1)\nx = np.random.randn(3)\n"
    )
    assert [line for line, _ in unseeded_calls(bad)] == [2, 3, 4, 5, 6]
    assert unseeded_calls("import numpy as np\nrng = np.random.default_rng(7)\nrng.random(3)\n") == []


def test_every_generator_in_the_repository_is_seeded() -> None:
    offenders = [
        f"{path.relative_to(REPO)}:{line}: {what}"
        for folder in FOLDERS
        for path in sorted((REPO / folder).rglob("*.py"))
        for line, what in unseeded_calls(path.read_text(encoding="utf-8"))
    ]
    assert offenders == []
