"""Printing results for people: tables of our numbers next to the thesis's."""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .scenarios.base import Comparison, ScenarioResult, dumps, write_metrics


def wide_console() -> Any:
    """A rich Console at least 120 columns wide (tables stay readable in logs and pipes)."""
    import shutil

    from rich.console import Console

    return Console(width=max(120, shutil.get_terminal_size((120, 24)).columns))


def format_number(x: Any) -> str:
    """Compact rendering of a number (or ``-`` for None)."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        return f"{float(x):.6g}"
    return str(x)


def comparison_table(title: str, rows: Sequence[Comparison]) -> Any:
    """A rich Table of ours vs thesis with relative errors."""
    from rich.table import Table

    table = Table(title=title)
    for col in ("quantity", "ours", "thesis", "rel. error / bound", "note"):
        table.add_column(col)
    for c in rows:
        table.add_row(c.quantity, format_number(c.ours), c.thesis_text, agreement_text(c), c.note)
    return table


def agreement_text(c: Comparison) -> str:
    """Relative error of a printed value, or whether a printed bound holds."""
    if c.satisfied is not None:
        return "holds" if c.satisfied else "VIOLATED"
    rel = c.rel_error
    return "-" if rel is None else f"{rel:.2e}"


def print_design(name: str, result: Mapping[str, Any] | Sequence[Mapping[str, Any]]) -> None:
    """Print a design result (matrices as aligned arrays); a list of results is printed one by one."""
    if not isinstance(result, Mapping):
        for i, item in enumerate(result):
            print_design(f"{name} [{i + 1}/{len(result)}]", item)
        return
    console = wide_console()
    console.rule(f"design: {name}")
    for key, value in result.items():
        if isinstance(value, (list, np.ndarray)) and np.asarray(value, dtype=object).ndim == 2:
            try:
                arr = np.asarray(value, dtype=float)
                console.print(f"[bold]{key}[/bold] =\n{np.array2string(arr, precision=6, suppress_small=True)}")
                continue
            except (TypeError, ValueError):
                pass
        console.print(f"[bold]{key}[/bold] = {value}")


def finish_result(name: str, result: ScenarioResult, out: Path, *, as_json: bool) -> None:
    """Write metrics.json into ``out`` and print either JSON or a readable summary."""
    path = write_metrics(result, out)
    if as_json:
        sys.stdout.write(dumps(result.metrics) + "\n")
        return
    console = wide_console()
    if result.comparison:
        console.print(comparison_table(f"{name}: ours vs thesis", result.comparison))
    for note in result.notes:
        console.print(f"note: {note}")
    for fig in result.figures:
        console.print(f"figure: {fig}")
    for key, art in result.artifacts.items():
        if key != "metrics":
            console.print(f"{key}: {art}")
    console.print(f"metrics: {path}")
