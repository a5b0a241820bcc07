"""``lipschitz-ctl report``: every thesis example, one Markdown report.

For each scenario: the design values and the simulation (offline), and for
scenarios with a ROS run the lockstep run over the nodes; every figure, every
printed number next to ours with the relative error, and the errata we found
(``docs/decisions.md``). Every number in the report is produced in that run.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import platform
import re
import subprocess
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .bench import md_cell
from .config import load_scenario_config
from .errors import ConfigError, LipschitzCtlError
from .reporting import agreement_text, format_number
from .scenarios import all_scenarios
from .scenarios.base import Comparison, Scenario, ScenarioResult, dumps, write_metrics

#: The figures the thesis shows; the report says which are missing.
THESIS_FIGURES: tuple[str, ...] = (
    *(f"2.{i}" for i in range(1, 5)),
    *(f"3.{i}" for i in range(1, 5)),
    *(f"4.{i}" for i in (2, 3, 4, 6, 7, 8)),
    *(f"5.{i}" for i in range(4, 16)),
)
_FIG_RE = re.compile(r"fig(?:ure)?_?(\d+)_(\d+)")
DOCS = Path(__file__).resolve().parents[1] / "docs"


@dataclass
class Section:
    """What one scenario contributed to the report."""

    scenario: Scenario
    runs: list[tuple[str, ScenarioResult, Path]] = field(default_factory=list)
    design: Any = None
    errors: list[str] = field(default_factory=list)
    seconds: float = 0.0


def figure_number(path: Path) -> str | None:
    """``figure_5_12.png`` or ``fig5_12_name.png`` → ``"5.12"``."""
    m = _FIG_RE.search(path.stem)
    return f"{m.group(1)}.{m.group(2)}" if m else None


def _md_table(rows: Sequence[Comparison]) -> list[str]:
    out = ["| quantity | ours | thesis | rel. error / bound | note |", "|---|---|---|---|---|"]
    for c in rows:
        out.append(
            f"| {md_cell(c.quantity)} | {format_number(c.ours)} | {c.thesis_text} | {agreement_text(c)} | "
            f"{md_cell(c.note)} |"
        )
    return out


def _flat_metrics(metrics: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    items: list[tuple[str, Any]] = []
    for k, v in metrics.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            items += _flat_metrics(v, key + ".")
        elif isinstance(v, list) and len(v) > 6:
            items.append((key, f"[{len(v)} values]"))
        else:
            items.append((key, v))
    return items


def _run_section(scenario: Scenario, out: Path, *, ros: bool, ros_seconds: float | None) -> Section:
    sec = Section(scenario)
    t0 = time.perf_counter()
    base_cfg = load_scenario_config(scenario.name)
    try:
        if scenario.design is not None:
            sec.design = scenario.design(base_cfg)
        if scenario.simulate is not None:
            variants = list(scenario.report_variants) or [("", ())]
            for label, overrides in variants:
                cfg = load_scenario_config(scenario.name, overrides=overrides)
                sub = out / scenario.name / (label.replace(" ", "-") if label else "offline")
                res = scenario.simulate(cfg, sub)
                write_metrics(res, sub)
                sec.runs.append((f"offline {label}".strip(), res, sub))
        from .runtime.registry import runtime_names

        if ros and scenario.name in runtime_names():
            from .harness import run_scenario

            sub = out / scenario.name / "ros-lockstep"
            res = run_scenario(scenario.name, base_cfg, sub, mode="lockstep", seconds=ros_seconds, bag_dir=out / "bags")
            write_metrics(res, sub)
            sec.runs.append(("ROS 2 nodes, lockstep", res, sub))
    except LipschitzCtlError as exc:
        sec.errors.append(f"{type(exc).__name__}: {exc}")
    sec.seconds = time.perf_counter() - t0
    return sec


def _git_revision() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=10,
                             cwd=Path(__file__).resolve().parents[1])
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def render(sections: Sequence[Section], out: Path, extra: Sequence[str] = ()) -> str:
    """The Markdown text of the report (figure links relative to ``out``)."""
    found: dict[str, Path] = {}
    for sec in sections:
        for _label, res, _sub in sec.runs:
            for fig in res.figures:
                num = figure_number(fig)
                if num and num not in found:
                    found[num] = fig
    missing = [f for f in THESIS_FIGURES if f not in found]
    lines = [
        "# lipschitz_ctl: the thesis's examples reproduced",
        "",
        f"Generated {_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')} by `lipschitz-ctl report` "
        f"at revision {_git_revision()} on {platform.machine()} / Python {platform.python_version()}. "
        "Every number and figure below was produced in this run.",
        "",
        "## Summary",
        "",
        "| scenario | thesis | runs | figures | printed numbers compared | max rel. error | time [s] | status |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for sec in sections:
        comps = [c for _l, r, _s in sec.runs for c in r.comparison]
        rels = [c.rel_error for c in comps if c.rel_error is not None]
        figs = sum(len(r.figures) for _l, r, _s in sec.runs)
        status = "error" if sec.errors else "ok"
        lines.append(
            f"| {sec.scenario.name} | {sec.scenario.section} | {len(sec.runs)} | {figs} | "
            f"{sum(c.thesis is not None for c in comps)} | {max(rels):.2e} | {sec.seconds:.1f} | {status} |"
            if rels
            else f"| {sec.scenario.name} | {sec.scenario.section} | {len(sec.runs)} | {figs} | 0 | - | "
            f"{sec.seconds:.1f} | {status} |"
        )
    lines += [
        "",
        f"Thesis figures present: {len(THESIS_FIGURES) - len(missing)} of {len(THESIS_FIGURES)}"
        + (f"; missing: {', '.join(missing)}." if missing else "."),
        "",
    ]
    for sec in sections:
        lines += [f"## {sec.scenario.section}: `{sec.scenario.name}`", "", sec.scenario.summary, ""]
        for err in sec.errors:
            lines += [f"**Failed:** {err}", ""]
        if sec.design is not None:
            lines += ["<details><summary>design values (JSON)</summary>", "", "```json",
                      dumps(sec.design), "```", "", "</details>", ""]
        for label, res, _sub in sec.runs:
            lines += [f"### {label}", ""]
            if res.comparison:
                lines += [*_md_table(res.comparison), ""]
            metrics = _flat_metrics(res.metrics)
            if metrics:
                lines += ["| metric | value |", "|---|---|"]
                lines += [f"| {md_cell(k)} | {md_cell(format_number(v))} |" for k, v in metrics]
                lines += [""]
            for note in res.notes:
                lines += [f"- {note}"]
            if res.notes:
                lines += [""]
            for fig in res.figures:
                rel = Path(fig).resolve().relative_to(out.resolve()) if Path(fig).resolve().is_relative_to(
                    out.resolve()) else fig
                num = figure_number(Path(fig))
                lines += [f"![Figure {num or Path(fig).stem}]({rel})", ""]
            for key, art in res.artifacts.items():
                lines += [f"- {key}: `{art}`"]
            lines += [""]
    lines += list(extra)
    decisions = DOCS / "decisions.md"
    if decisions.is_file():
        text = decisions.read_text()
        text = re.sub(r"^# .*\n", "", text, count=1)
        lines += ["## Errata and decisions", "", "From `docs/decisions.md` (each verified numerically):", "",
                  text.replace("\n## ", "\n### ")]
    return "\n".join(lines) + "\n"


def make_report(
    out: Path, *, scenarios: Sequence[str] | None = None, ros: bool = True, ros_seconds: float | None = None
) -> Path:
    """Run the scenarios and write ``out/report.md``; returns its path."""
    from rich.console import Console
    from rich.progress import Progress

    known = all_scenarios()
    names = list(scenarios) if scenarios else list(known)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ConfigError(f"unknown scenario(s) {unknown}; known: {sorted(known)}")
    out.mkdir(parents=True, exist_ok=True)
    sections = []
    with Progress(console=Console(stderr=True)) as progress:
        task = progress.add_task("report", total=len(names))
        for name in names:
            progress.update(task, description=f"report: {name}")
            sections.append(_run_section(known[name], out, ros=ros, ros_seconds=ros_seconds))
            progress.advance(task)
    extra: list[str] = []
    if "flexible-link" in names:  # the certified-design comparison (lipschitz_ctl.certify)
        from .certify import report_section

        extra = report_section(out)
    path = out / "report.md"
    path.write_text(render(sections, out, extra))
    failed = [s.scenario.name for s in sections if s.errors]
    if failed:
        raise ConfigError(f"report written to {path}, but these scenarios failed: {failed}")
    return path


def cmd_report(args: argparse.Namespace) -> int:
    path = make_report(args.out, scenarios=args.only, ros=not args.no_ros, ros_seconds=args.ros_seconds)
    print(f"report: {path}")
    return 0


def add_command(sub: Any) -> None:
    """Add ``report`` to the CLI."""
    p = sub.add_parser(
        "report",
        help="run every thesis example and write one Markdown report",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  lipschitz-ctl report --out out/report\n"
        "  lipschitz-ctl report --only flexible-link megatorque --no-ros",
    )
    p.add_argument("--out", type=Path, default=Path("out/report"), help="output directory (default out/report)")
    p.add_argument("--only", nargs="+", metavar="SCENARIO", help="only these scenarios")
    p.add_argument("--no-ros", action="store_true", help="skip the ROS runs")
    p.add_argument("--ros-seconds", type=float, default=None, help="length of the ROS runs (default: scenario's)")
    p.set_defaults(func=cmd_report)
