"""Fixtures of the fault-injection suite: a :class:`~lipschitz_ctl.harness.processes.Graph` per test on its own domain.

Every process a test starts is SIGKILLed and reaped at teardown, also when the test failed.
Lockstep runs whose every sample is counted give the plant ``start_delay_s=1.5`` after its
subscribers are matched (as test_ros_multiprocess does): a reader the plant has matched may not
have matched the plant yet (issue 10, item 3, the start-up race).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from lipschitz_ctl.harness.processes import EXE_DIR, Graph, domain_lease


@pytest.fixture
def launch(tmp_path: Path) -> Iterator[Callable[..., Graph]]:
    """``launch(mode="realtime", domain_id=None, env=None) -> Graph``, closed at teardown.

    Without ``domain_id`` the graph gets a newly leased domain; pass an earlier graph's
    ``domain_id`` to start a second run on the same domain (e.g. after a kill).
    """
    if not (EXE_DIR / "plant").exists():
        pytest.fail(f"colcon install missing ({EXE_DIR}): run `make setup` first")
    graphs: list[Graph] = []
    leases: list[Any] = []

    def make(mode: str = "realtime", domain_id: int | None = None, **kwargs: Any) -> Graph:
        did = domain_id
        if did is None:
            lease = domain_lease()
            did = lease.__enter__()
            leases.append(lease)
        workdir = tmp_path / f"graph{len(graphs)}"
        workdir.mkdir()
        g = Graph(workdir, did, mode=mode, **kwargs)
        graphs.append(g)
        return g

    try:
        yield make
    finally:
        for g in graphs:
            g.close()
        for lease in reversed(leases):
            lease.__exit__(None, None, None)
