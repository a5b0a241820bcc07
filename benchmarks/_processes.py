"""Helpers of the process-level benchmarks (node_shutdown, dds_transport, recorder_flush).

Not a benchmark itself (the leading underscore keeps ``lipschitz-ctl bench`` from running it).
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]


def launcher(install: Path | None = None) -> Any:
    """A private copy of the process launcher (:mod:`lipschitz_ctl.harness.processes`).

    ``install``: another colcon install base (its ``install/``), e.g. main's for a before/after
    comparison; the copy reads these paths at call time (the package's own module is untouched).
    """
    spec = importlib.util.spec_from_file_location(
        "lipschitz_ctl.harness._processes_copy", REPO / "lipschitz_ctl" / "harness" / "processes.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    if install is not None:
        mod.INSTALL = install / "lipschitz_ctl"
        mod.EXE_DIR = mod.INSTALL / "lib" / "lipschitz_ctl"
        mod.SHARE_CONFIG = mod.INSTALL / "share" / "lipschitz_ctl" / "config"
    return mod


def proc_cpu_s(pid: int) -> float:
    """CPU time (user + system) of a running process [s], from ``/proc/<pid>/stat``."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def bench_main(doc: str, run: Any, options: dict[str, tuple[Any, Any, str]]) -> int:
    """Command line of a process benchmark: ``--quick`` and ``--<option>`` for each of ``options``.

    ``options``: ``name -> (type, default, help)``; the parsed values go to ``run(quick, **values)``
    and its table is printed.
    """
    import argparse

    from lipschitz_ctl.bench import print_result

    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    for name, (typ, default, text) in options.items():
        ap.add_argument(f"--{name.replace('_', '-')}", type=typ, default=default, help=text)
    ap.add_argument("--quick", action="store_true", help="a short run")
    values = vars(ap.parse_args())
    quick = values.pop("quick")
    print_result(run(quick, **values))
    return 0
