"""The README's library example runs as written and gives the numbers it claims."""

from __future__ import annotations

import re

import numpy as np
from conftest import REPO


def test_readme_library_example_runs() -> None:
    text = (REPO / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S)
    assert code is not None
    scope: dict = {}
    exec(compile(code.group(1), "README.md", "exec"), scope)
    assert f"{scope['ctl'].design.delta:.6f}" == "0.355163"
    assert np.allclose(scope["P"], scope["ctl"].design.P, rtol=1e-10)


def test_readme_names_the_two_commands() -> None:
    text = (REPO / "README.md").read_text()
    assert "make run" in text and "make test" in text
    assert "make test" in (REPO / ".ci" / "run").read_text()
