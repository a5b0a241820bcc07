"""``lipschitz-ctl bench``: run the benchmarks in ``benchmarks/`` and print one table.

Each ``benchmarks/<name>.py`` defines ``run(quick: bool = False) -> BenchResult``
and, run as a script, prints its own table. Timings are reported next to a
baseline measured in the same process (ratios), because these machines are
noisy.
"""

from __future__ import annotations

import argparse
import importlib.util
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ConfigError

BENCH_DIR = Path(__file__).resolve().parents[1] / "benchmarks"


@dataclass
class BenchResult:
    """One benchmark's table and the numbers that go into ``bench --json``.

    ``summary`` is merged into the top level of the JSON output.
    """

    title: str
    columns: list[str]
    rows: list[list[Any]]
    summary: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def best_time(fn: Callable[[], Any], *, repeat: int = 5, min_time: float = 0.0) -> float:
    """Smallest wall time of ``repeat`` calls (at least until ``min_time`` s were spent)."""
    best = float("inf")
    spent = 0.0
    k = 0
    while k < repeat or spent < min_time:
        t0 = time.perf_counter()
        fn()
        dt = time.perf_counter() - t0
        best = min(best, dt)
        spent += dt
        k += 1
    return best


def format_cell(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def md_cell(text: Any) -> str:
    """A Markdown table cell: ``|`` escaped so |e1| does not split the cell."""
    return str(text).replace("|", "\\|")


def print_result(res: BenchResult, file: Any = None) -> None:
    """Print one benchmark as a rich table."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    # escape: "[ms]" in a header or "[0, 1]" in a cell is text, not rich markup
    table = Table(title=escape(res.title))
    for c in res.columns:
        table.add_column(escape(c))
    for row in res.rows:
        table.add_row(*(escape(format_cell(x)) for x in row))
    console = Console(file=file or sys.stdout, width=140)
    console.print(table)
    for note in res.notes:
        console.print(f"  note: {escape(note)}")


def markdown(results: Sequence[BenchResult]) -> str:
    """Results as Markdown tables, with the machine described."""
    import os

    lines = [
        "# Benchmark results",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"{platform.platform()}. Produced by `lipschitz-ctl bench --markdown benchmarks/RESULTS.md`.",
        "",
    ]
    for r in results:
        lines += [f"## {r.title}", "", "| " + " | ".join(md_cell(c) for c in r.columns) + " |",
                  "|" + "---|" * len(r.columns)]
        lines += ["| " + " | ".join(md_cell(format_cell(x)) for x in row) + " |" for row in r.rows]
        lines += [""] + [f"- {n}" for n in r.notes] + [""]
    return "\n".join(lines)


def available() -> dict[str, Path]:
    """Benchmark scripts in the source tree's ``benchmarks/`` (name → path)."""
    if not BENCH_DIR.is_dir():
        return {}
    return {p.stem: p for p in sorted(BENCH_DIR.glob("*.py")) if not p.stem.startswith("_")}


def _import_path(name: str, path: Path) -> Any:
    """Import ``path`` as module ``lipschitz_ctl_benchmarks.<name>`` (registered, so dataclasses work)."""
    qualified = f"lipschitz_ctl_benchmarks.{name}"
    if qualified in sys.modules:
        return sys.modules[qualified]
    spec = importlib.util.spec_from_file_location(qualified, path)
    if spec is None or spec.loader is None:
        raise ConfigError(f"cannot load benchmark {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[qualified] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[qualified]
        raise
    return module


def load(name: str, path: Path) -> Any:
    module = _import_path(name, path)
    if not hasattr(module, "run"):
        raise ConfigError(f"benchmark {path} defines no run(quick=...)")
    return module


def data_module(name: str) -> Any:
    """A shared helper of the benchmarks, ``benchmarks/_<name>.py`` (e.g. the CAREX cases), for benchmarks and tests."""
    path = BENCH_DIR / f"_{name}.py"
    if not path.is_file():
        raise ConfigError(f"no benchmark data module {path} (bench runs from a source checkout)")
    return _import_path(f"_{name}", path)


def run_benchmarks(names: Sequence[str] | None = None, *, quick: bool = False) -> list[BenchResult]:
    """Run the named benchmarks (all by default) in a fixed order."""
    found = available()
    if not found:
        raise ConfigError(f"no benchmarks found in {BENCH_DIR} (bench runs from a source checkout)")
    chosen = list(names) if names else list(found)
    unknown = [n for n in chosen if n not in found]
    if unknown:
        raise ConfigError(f"unknown benchmark(s) {unknown}; known: {sorted(found)}")
    from rich.console import Console
    from rich.progress import Progress

    results = []
    with Progress(transient=True, console=Console(stderr=True)) as progress:
        task = progress.add_task("benchmarks", total=len(chosen))
        for name in chosen:
            progress.update(task, description=f"benchmark {name}")
            results.append(load(name, found[name]).run(quick=quick))
            progress.advance(task)
    return results


def cmd_bench(args: argparse.Namespace) -> int:
    from .scenarios.base import dumps

    results = run_benchmarks(args.only, quick=args.quick)
    if args.markdown:
        Path(args.markdown).write_text(markdown(results))
    if args.json:
        summary: dict[str, Any] = {}
        for r in results:
            summary.update(r.summary)
        sys.stdout.write(dumps(summary) + "\n")
    else:
        for r in results:
            print_result(r)
    return 0


def add_command(sub: Any) -> None:
    """Add ``bench`` to the CLI."""
    p = sub.add_parser(
        "bench",
        help="run the benchmarks and print one table",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  lipschitz-ctl bench\n  lipschitz-ctl bench --only delta --json\n"
        "  lipschitz-ctl bench --markdown benchmarks/RESULTS.md",
    )
    p.add_argument("--only", nargs="+", metavar="NAME", help=f"run only these ({', '.join(available())})")
    p.add_argument("--quick", action="store_true", help="smaller sizes / shorter runs")
    p.add_argument("--json", action="store_true", help="print the summary numbers as JSON")
    p.add_argument("--markdown", type=Path, help="also write the tables as Markdown to this file")
    p.set_defaults(func=cmd_bench)
