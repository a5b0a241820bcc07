"""``lipschitz-ctl``: the command-line interface.

Examples
--------
::

    lipschitz-ctl list
    lipschitz-ctl design flexible-link --json
    lipschitz-ctl simulate flexible-link --out out/flexible-link
    lipschitz-ctl simulate flexible-link --set sim.t_final=20 --json
    lipschitz-ctl run megatorque --mode lockstep --seconds 30 --bag bags/

Bad input (an unknown scenario, a malformed override, a design whose
sufficient condition fails, a missing bag) ends with one line on stderr and
exit status 2; there is no traceback unless ``LIPSCHITZ_CTL_DEBUG=1``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .errors import ConfigError, LipschitzCtlError
from .progress import activity

EXIT_USAGE = 2

Handler = Callable[[argparse.Namespace], int]

#: Modules that each add one subcommand through ``add_command(subparsers)``.
EXTRA_COMMAND_MODULES = (
    "lipschitz_ctl.replay", "lipschitz_ctl.report", "lipschitz_ctl.bench", "lipschitz_ctl.certify",
    "lipschitz_ctl.baginfo",
)


def _print_json(value: Any) -> None:
    sys.stdout.write(_json_text(value) + "\n")


def _json_text(value: Any) -> str:
    from .scenarios.base import dumps

    return dumps(value)


def _overrides(args: argparse.Namespace) -> list[str]:
    from .scenarios import get_scenario

    overrides = list(args.set or [])
    for opt in get_scenario(args.scenario).options:
        value = getattr(args, opt.key.replace(".", "_"), None)
        if value is not None:
            overrides.append(f"{opt.key}={value}")
    return overrides


def _scenario_config(args: argparse.Namespace) -> dict[str, Any]:
    """The validated configuration (one-line ConfigError naming the key of a bad value)."""
    from .config import load_scenario_config

    return load_scenario_config(args.scenario, config_file=args.config, overrides=_overrides(args))


def _naming_changes(args: argparse.Namespace) -> Any:
    """Context naming the user's --set/--config in errors of the design or run itself."""
    from .config import naming_changes

    return naming_changes(_overrides(args), args.config)


def _add_config_args(p: argparse.ArgumentParser, *, scenario_optional: bool = False) -> None:
    p.add_argument("scenario", nargs="?" if scenario_optional else None,
                   help="scenario name (see `lipschitz-ctl list`)")
    p.add_argument("--config", type=Path, help="YAML file replacing config/<scenario>.yaml")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override one configuration value (dotted key, YAML value); repeatable",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    # Scenario-specific flags (e.g. --case for example-5-1), accepted for all.
    from .scenarios import all_scenarios

    seen: set[str] = set()
    for scenario in all_scenarios().values():
        for opt in scenario.options:
            if opt.flag in seen:
                continue
            seen.add(opt.flag)
            p.add_argument(
                opt.flag, dest=opt.key.replace(".", "_"), type=opt.type, help=f"{opt.help} ({scenario.name})"
            )


def cmd_list(args: argparse.Namespace) -> int:
    from .runtime.registry import ros_run_names
    from .scenarios import all_scenarios

    ros_names = ros_run_names()
    rows = [
        {
            "name": s.name,
            "section": s.section,
            "summary": s.summary,
            "design": s.design is not None,
            "simulate": s.simulate is not None,
            "run": s.name in ros_names,
        }
        for s in all_scenarios().values()
    ]
    if args.json:
        _print_json(rows)
        return 0
    from rich.table import Table

    from .reporting import wide_console

    table = Table(title="lipschitz_ctl scenarios")
    for col in ("name", "thesis", "summary", "design", "simulate", "run (ROS)"):
        table.add_column(col)
    for r in rows:
        flags = ["yes" if r[k] else "-" for k in ("design", "simulate", "run")]
        table.add_row(str(r["name"]), str(r["section"]), str(r["summary"]), *flags)
    wide_console().print(table)
    return 0


def cmd_design(args: argparse.Namespace) -> int:
    from .scenarios import get_scenario

    if args.system is not None:  # a user's plant from YAML (LMI designs, lipschitz_ctl.certify)
        from .certify import design_system

        designed = design_system(args.system, gain_bound=args.gain_bound, method=args.method)
        _print_json(designed) if args.json else print(_json_text(designed))
        return 0
    if not args.scenario:
        raise ConfigError("give a scenario name or --system FILE.yaml")
    scenario = get_scenario(args.scenario)
    if scenario.design is None:
        raise ConfigError(f"scenario {scenario.name!r} has no design step; try `simulate`")
    cfg = _scenario_config(args)
    with _naming_changes(args):
        result = scenario.design(cfg)
    if args.json:
        _print_json(result)
    else:
        from .reporting import print_design

        print_design(scenario.name, result)
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from .reporting import finish_result
    from .scenarios import get_scenario

    scenario = get_scenario(args.scenario)
    if scenario.simulate is None:
        raise ConfigError(f"scenario {scenario.name!r} has no offline simulation")
    out = args.out or Path("out") / scenario.name
    cfg = _scenario_config(args)
    with activity(f"simulate {scenario.name}"), _naming_changes(args):
        result = scenario.simulate(cfg, out)
    finish_result(scenario.name, result, out, as_json=args.json)
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from .reporting import finish_result
    from .scenarios import get_scenario

    scenario = get_scenario(args.scenario)
    from .runtime.registry import ros_run_names

    if scenario.name not in ros_run_names():
        raise ConfigError(f"scenario {scenario.name!r} has no ROS run; try `simulate`")
    from .harness import run_scenario

    out = args.out or Path("out") / f"{scenario.name}-ros"
    cfg = _scenario_config(args)
    if args.seconds is not None:
        from .config_schemas import check_run_length

        check_run_length(scenario.name, cfg, args.seconds)
    with activity(f"run {scenario.name} over ROS 2 ({args.mode})"), _naming_changes(args):
        bag = None if args.recorder == "off" else args.bag
        recorder = "inprocess" if args.recorder == "off" else args.recorder
        result = run_scenario(scenario.name, cfg, out, mode=args.mode, seconds=args.seconds, bag_dir=bag,
                              recorder=recorder, intra_process=args.transport == "intra")
    finish_result(scenario.name, result, out, as_json=args.json)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lipschitz-ctl",
        description="Adaptive output feedback control of nonlinear systems: design, simulate, run on ROS 2.",
        epilog=(
            "examples:\n"
            "  lipschitz-ctl list\n"
            "  lipschitz-ctl design flexible-link --json\n"
            "  lipschitz-ctl simulate flexible-link --out out/fl --set sim.t_final=20\n"
            "  lipschitz-ctl run megatorque --mode lockstep --seconds 30"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    fmt = argparse.RawDescriptionHelpFormatter

    p = sub.add_parser("list", help="list the scenarios", formatter_class=fmt,
                       epilog="example:\n  lipschitz-ctl list --json")
    p.add_argument("--json", action="store_true", help="print as JSON")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("design", help="compute a scenario's gains and conditions", formatter_class=fmt,
                       epilog="examples:\n  lipschitz-ctl design flexible-link --json\n"
                       "  lipschitz-ctl design flexible-link --set observer.eta=0.2\n"
                       "  lipschitz-ctl design --system config/systems/flexible_link.yaml")
    _add_config_args(p, scenario_optional=True)
    p.add_argument("--system", type=Path, help="design for a system YAML file (A, B, C, Φ) with the LMI methods")
    p.add_argument("--gain-bound", type=float, default=10.0, help="with --system: gains ≤ this × reference norms")
    p.add_argument("--method", choices=["lipschitz", "structured", "one-sided"], help="with --system: one method")
    p.set_defaults(func=cmd_design)

    p = sub.add_parser("simulate", help="run a scenario offline (figures + metrics)", formatter_class=fmt,
                       epilog="examples:\n  lipschitz-ctl simulate flexible-link --out out/fl\n"
                       "  lipschitz-ctl simulate example-5-1 --case 3 --json")
    _add_config_args(p)
    p.add_argument("--out", type=Path, help="output directory (default out/<scenario>)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("run", help="run a scenario over ROS 2 nodes in-process", formatter_class=fmt,
                       epilog="examples:\n  lipschitz-ctl run megatorque --mode lockstep --seconds 30\n"
                       "  lipschitz-ctl run flexible-link --mode realtime --seconds 5 --json")
    _add_config_args(p)
    p.add_argument("--out", type=Path, help="output directory (default out/<scenario>-ros)")
    p.add_argument("--mode", choices=["lockstep", "realtime"], default="lockstep",
                   help="lockstep (deterministic, plant owns /clock) or realtime (wall clock)")
    p.add_argument("--seconds", type=float, default=None, help="simulated/run time [s]")
    p.add_argument("--bag", type=Path, default=Path("bags"), help="directory for the MCAP bag")
    p.add_argument("--recorder", choices=["inprocess", "dds", "process", "off"], default="inprocess",
                   help="record in the loop's process what its nodes publish (default: intra-process, ~2 us per "
                   "message), in the loop's process over DDS (also other processes' publishers), in its own "
                   "process (the colcon recorder executable, as `ros2 bag record`), or not at all")
    p.add_argument("--transport", choices=["intra", "dds"], default="intra",
                   help="between the nodes of the loop's process: the estimate and the command handed over "
                   "in-process, the joint states over DDS (default), or every message over DDS")
    p.set_defaults(func=cmd_run)

    import importlib

    for mod in EXTRA_COMMAND_MODULES:
        try:
            module = importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise
            continue
        module.add_command(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``lipschitz-ctl``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except LipschitzCtlError as exc:
        if os.environ.get("LIPSCHITZ_CTL_DEBUG"):
            raise
        print(f"lipschitz-ctl: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except ModuleNotFoundError as exc:  # ROS 2 or an extra missing (a plain pip install)
        from .requirements import missing_requirement

        hint = missing_requirement(exc)
        if hint is None or os.environ.get("LIPSCHITZ_CTL_DEBUG"):
            raise
        print(f"lipschitz-ctl: error: `{args.command}` {hint.removeprefix('this ')}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("lipschitz-ctl: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
