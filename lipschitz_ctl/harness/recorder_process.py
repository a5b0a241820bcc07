"""The recorder as its own process beside the in-process loop (what ``ros2 bag record`` is).

:class:`RecorderProcess` starts the colcon ``recorder`` executable on the loop's DDS domain and
stands in for the in-process :class:`~lipschitz_ctl.nodes.recorder.RecorderNode` in
:class:`~lipschitz_ctl.harness.loop.Loop`: ``counts`` (what the recorder reports on
:data:`~lipschitz_ctl.nodes.recorder.COUNTS_TOPIC`), ``path`` and ``close()`` (SIGINT, the bag is
closed by the process; exit status 0 required). It is an rclpy node of the loop's context (the
subscription to the counts), so the loop's executor spins it like the others.
"""

from __future__ import annotations

import signal
import tempfile
from pathlib import Path
from typing import Any

from rclpy.node import Node

from msg_utils.topics import MATCHES

from ..errors import LipschitzCtlError
from ..nodes.readiness import parse
from ..nodes.recorder import COUNTS_TOPIC
from .processes import Graph


class RecorderProcessError(LipschitzCtlError):
    """The recorder process did not start, report or exit cleanly."""


class RecorderProcess(Node):
    """A recorder process on ``context``'s domain, recording to ``bag_dir / bag_name``.

    ``params``: the recorder's parameters (``-p recorder:<key>:=<value>``; ``mode`` and
    ``use_sim_time`` follow ``mode``).
    """

    def __init__(self, *, context: Any, mode: str, bag_dir: Path, bag_name: str, params: dict[str, Any]) -> None:
        from diagnostic_msgs.msg import DiagnosticStatus

        from msg_utils.qos import latched_profile

        super().__init__("recorder_process_proxy", context=context)
        self.path = Path(bag_dir).resolve() / bag_name
        self._counts: dict[str, int] = {}
        self.matched: dict[str, int] = {}  # the recorder's start-up handshake report: publishers per topic
        self.create_subscription(DiagnosticStatus, COUNTS_TOPIC, self._on_counts, latched_profile())
        self.create_subscription(DiagnosticStatus, MATCHES, self._on_matches, latched_profile())
        self._logs = tempfile.TemporaryDirectory(prefix="recorder-process-")
        self._graph = Graph(Path(self._logs.name), context.get_domain_id(), mode=mode)
        sets = {k: v for k, v in params.items() if k not in ("mode", "use_sim_time")}
        sets.update(bag_dir=str(Path(bag_dir).resolve()), bag_name=bag_name)
        self.proc = self._graph.start("recorder", **sets)
        self.exit_status: int | None = None

    def _on_matches(self, msg: Any) -> None:
        if msg.name == "recorder":
            self.matched = dict(parse(msg).matched)

    def _on_counts(self, msg: Any) -> None:
        self._counts = {kv.key: int(kv.value) for kv in msg.values}

    @property
    def counts(self) -> dict[str, int]:
        """Messages per topic the recorder process has written (as last reported)."""
        return dict(self._counts)

    def close(self) -> Path:
        """SIGINT the process (it closes the bag), wait for it (bounded), return the bag path (idempotent).

        Raises
        ------
        RecorderProcessError
            If the process does not exit with status 0 within 20 s (its log tail is in the message).
        """
        if self.exit_status is None:
            if self.proc.alive:
                self.proc.send(signal.SIGINT)
            self.exit_status = self.proc.wait(20.0)
            tail = self.proc.tail(1500)
            self._graph.close()
            self._logs.cleanup()
            if self.exit_status != 0:
                raise RecorderProcessError(f"recorder process exited with status {self.exit_status}: {tail}")
        return self.path

    def destroy_node(self) -> None:
        if self.exit_status is None:  # torn down without close() (a failed run): do not leave it running
            self.proc.kill()
            self._graph.close()
            self._logs.cleanup()
            self.exit_status = -9
        super().destroy_node()
