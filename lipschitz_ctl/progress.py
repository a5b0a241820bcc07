"""Progress reporting for long CLI work (rich progress bars on stderr).

Algorithms stay free of any UI: a long loop calls :func:`update` with the
fraction done; outside :func:`activity` that is a no-op costing one
context-variable lookup. The CLI wraps ``simulate``/``run``/``replay`` in
:func:`activity`, so stdout stays clean for ``--json``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar

_reporter: ContextVar[Callable[[float, str | None], None] | None] = ContextVar("lipschitz_ctl_progress", default=None)


def update(fraction: float, description: str | None = None) -> None:
    """Report ``fraction`` (0..1) of the current activity done (no-op when none is active)."""
    rep = _reporter.get()
    if rep is not None:
        rep(fraction, description)


@contextmanager
def activity(description: str, *, enabled: bool = True) -> Iterator[None]:
    """Show a progress bar (with elapsed time) on stderr while the block runs."""
    if not enabled:
        yield
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    console = Console(stderr=True)
    with Progress(
        SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
        TimeElapsedColumn(), console=console, transient=True,
    ) as progress:
        task = progress.add_task(description, total=1.0)

        def report(fraction: float, desc: str | None) -> None:
            progress.update(task, completed=max(0.0, min(1.0, fraction)), description=desc or description)

        token = _reporter.set(report)
        try:
            yield
        finally:
            _reporter.reset(token)
