"""nodes/entry.py's exit path: a node process never hangs in rclpy's teardown after its stop signal."""

from __future__ import annotations

import subprocess
import sys
import threading

from lipschitz_ctl.nodes.entry import _destroy_within


class _Node:
    """Something with rclpy's ``destroy_node`` signature whose call blocks until ``release`` is set."""

    def __init__(self, release: threading.Event | None = None) -> None:
        self.release = release
        self.destroyed = False

    def destroy_node(self) -> None:
        if self.release is not None:
            self.release.wait(30)
        self.destroyed = True


def test_a_destroy_that_does_not_return_is_reported_and_one_that_does_is_waited_for():
    release = threading.Event()
    stuck = _Node(release)
    assert _destroy_within(stuck, 0.2) is False and not stuck.destroyed
    release.set()
    quick = _Node()
    assert _destroy_within(quick, 10.0) is True and quick.destroyed


def test_exiting_without_the_teardown_says_why_with_the_stacks_and_exits_0():
    code = "from lipschitz_ctl.nodes.entry import _exit_now; _exit_now('destroy_node stuck'); print('not here')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "not here" not in out.stdout
    assert "warning: destroy_node stuck" in out.stderr and "Current thread" in out.stderr, out.stderr
