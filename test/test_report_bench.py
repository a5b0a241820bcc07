"""`lipschitz-ctl report` and `lipschitz-ctl bench`: real runs, real content."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from lipschitz_ctl.bench import BenchResult, available, markdown
from lipschitz_ctl.cli import main
from lipschitz_ctl.report import THESIS_FIGURES, figure_number, make_report


def test_report_for_example_2_1(tmp_path: Path) -> None:
    path = make_report(tmp_path, scenarios=["flexible-link"], ros=False)
    text = path.read_text()
    # every figure of Example 2.1 is embedded and exists
    links = re.findall(r"!\[Figure (2\.\d)\]\(([^)]+)\)", text)
    assert sorted(n for n, _ in links) == ["2.1", "2.2", "2.3", "2.4"]
    for _n, rel in links:
        assert (tmp_path / rel).is_file()
    # printed numbers next to ours with a relative error column
    row = next(line for line in text.splitlines() if line.startswith("| ‖P_o‖_F"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[2]) == pytest.approx(43.7, rel=1e-3)
    assert float(cells[3]) < 1e-4
    assert "## Errata and decisions" in text and "anti-stabilizing" in text
    # the missing figures of the other chapters are listed, not hidden
    assert "missing: 3.1" in text


def test_report_unknown_scenario_is_an_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", "--only", "nope", "--no-ros", "--out", "/tmp/never"]) == 2
    assert "unknown scenario(s) ['nope']" in capsys.readouterr().err


def test_figure_numbers() -> None:
    assert figure_number(Path("x/figure_5_12.png")) == "5.12"
    assert figure_number(Path("out/fig4_6_tracking.png")) == "4.6"
    assert figure_number(Path("plot.png")) is None
    assert len(THESIS_FIGURES) == 26 and THESIS_FIGURES[0] == "2.1" and THESIS_FIGURES[-1] == "5.15"


def test_bench_delta_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert "delta" in available()
    assert main(["bench", "--only", "delta", "--quick", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["delta_ms"]) == {"delta_n4_ms", "delta_n12_ms", "delta_n20_ms"}
    assert all(v > 0 for v in data["delta_ms"].values())


def test_bench_markdown_describes_machine() -> None:
    md = markdown([BenchResult("t", ["a", "b"], [[1, 2.5]])])
    assert "Machine:" in md and "| a | b |" in md and "| 1 | 2.5 |" in md


def test_bench_unknown(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--only", "nope"]) == 2
    assert "unknown benchmark(s) ['nope']" in capsys.readouterr().err


def test_every_benchmark_defines_run() -> None:
    from lipschitz_ctl.bench import load

    for name, path in available().items():
        module = load(name, path)
        assert callable(module.run), name
