"""Start the suite's node executables as real processes, watch them, signal them, clean up.

Used by the fault-injection suite (``test/faults``) and the soak benchmark
(``benchmarks/soak.py``). The one launcher (no ``ros2 launch`` on these machines): every
node is the colcon-installed executable (``install/lipschitz_ctl/lib/lipschitz_ctl/<node>``,
what ``ros2 run`` runs) with ``--params-file config/ros.yaml --params-file`` the scenario
runtime's node file (``config/megatorque_nodes.yaml``, ...) and node-qualified ``-p node:key:=value`` overrides, on its
own DDS domain with localhost discovery.

API
---
``domain_lease()`` (from :mod:`.ros_env`)
    Context manager yielding a ROS domain id no other run of this machine holds (file locks).
``Graph(workdir, domain_id, mode="realtime")``
    Context manager; ``start(node, name=None, env=None, **params) -> NodeProcess``; ``probe()`` (an rclpy node on
    the same domain, in this process); ``close()`` (also on exit, even when the test failed):
    SIGKILL + reap every process still running, close the logs.
``NodeProcess``
    ``wait_for_output(regex, timeout)``, ``send(signal)``, ``wait(timeout) -> exit status``,
    ``kill()``, ``output()`` (stdout + stderr so far), ``alive``.
``Probe``
    ``subscribe(topic) -> list[(receive_time, msg)]`` (filled while spinning),
    ``wait_for_nodes(names, timeout)``, ``spin_until(predicate, timeout)``, ``spin_for(seconds)``.

Every wait is bounded and raises :class:`LaunchTimeout` with the tail of the node's log.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .ros_env import domain_lease

__all__ = [
    "EXE_DIR", "INSTALL", "NODES", "Graph", "LaunchTimeout", "NodeProcess", "Probe", "domain_lease", "install_prefix",
    "stop_and_collect",
]

REPO = Path(__file__).resolve().parents[2]


def install_prefix() -> Path:
    """The colcon install prefix of this package that the node processes run from.

    A source checkout's own ``install/lipschitz_ctl`` (``make setup`` builds it); inside a colcon
    workspace (the checkout is ``<ws>/src/lipschitz_ctl``) the workspace's
    ``<ws>/install/lipschitz_ctl``; otherwise the prefix the ament index (``AMENT_PREFIX_PATH``)
    resolves. The checkout's own install is returned when none exists, so that the launcher's
    "run make setup" error names it.
    """
    own = REPO / "install" / "lipschitz_ctl"
    candidates = [own]
    if REPO.parent.name == "src":
        candidates.append(REPO.parents[1] / "install" / "lipschitz_ctl")
    for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if entry:
            candidates.append(Path(entry))
    for prefix in candidates:
        if (prefix / "lib" / "lipschitz_ctl" / "plant").is_file():
            return prefix
    return own


#: The colcon install the node executables come from (see :func:`install_prefix`).
INSTALL = install_prefix()
EXE_DIR = INSTALL / "lib" / "lipschitz_ctl"
SHARE_CONFIG = INSTALL / "share" / "lipschitz_ctl" / "config"
NODES = ("plant", "observer", "estimator", "controller", "recorder")
#: Executables that are not part of the suite's graph but can be started by :meth:`Graph.start`.
OTHER_EXECUTABLES = ("ros2_control_contract",)


#: Niceness of real-time node processes: a control loop is given CPU before the machine's other work,
#: as a robot's controller would be (ros2_control runs its loop at real-time priority). Needs
#: CAP_SYS_NICE (root); without it ``nice`` says so in the node's log and runs at the default.
REALTIME_NICE = -10


class LaunchTimeout(AssertionError):
    """A bounded wait of the launcher ran out (the message carries the node's log tail)."""


def node_env(domain_id: int, extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """What ``source install/setup.bash`` sets for this package, on ``domain_id``, localhost only."""
    env = dict(os.environ)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(INSTALL), env.get("AMENT_PREFIX_PATH", "")]).strip(os.pathsep)
    site = INSTALL / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")]).strip(os.pathsep)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.pop("LIPSCHITZ_CTL_CONFIG_DIR", None)
    env["PYTHONUNBUFFERED"] = "1"  # log lines reach the file as they are written
    env.update(extra or {})
    return env


def ros_value(value: Any) -> str:
    """A Python value in ``-p key:=value`` form (YAML: true/false, numbers, [lists], strings)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(ros_value(v) for v in value) + "]"
    return str(value)


class NodeProcess:
    """One running node executable; stdout and stderr go to ``log_path``."""

    def __init__(self, name: str, cmd: Sequence[str], env: Mapping[str, str], log_path: Path) -> None:
        self.name = name
        self.cmd = list(cmd)
        self.log_path = log_path
        self._log = log_path.open("wb")
        self.popen = subprocess.Popen(self.cmd, env=dict(env), stdout=self._log, stderr=subprocess.STDOUT)
        self.started_at = time.monotonic()

    @property
    def pid(self) -> int:
        return self.popen.pid

    @property
    def alive(self) -> bool:
        return self.popen.poll() is None

    @property
    def returncode(self) -> int | None:
        return self.popen.poll()

    def output(self) -> str:
        """Everything the node printed so far (stdout and stderr)."""
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def tail(self, chars: int = 3000) -> str:
        return f"--- {self.name} (pid {self.pid}, rc {self.returncode}) log tail:\n{self.output()[-chars:]}"

    def wait_for_output(self, pattern: str, timeout: float) -> re.Match[str]:
        """Wait (bounded) until the log matches ``pattern`` (a regex); the match."""
        rx = re.compile(pattern)
        end = time.monotonic() + timeout
        while True:
            m = rx.search(self.output())
            if m:
                return m
            if not self.alive:
                raise LaunchTimeout(f"{self.name} exited before printing {pattern!r}\n{self.tail()}")
            if time.monotonic() > end:
                raise LaunchTimeout(f"{self.name} did not print {pattern!r} within {timeout} s\n{self.tail()}")
            time.sleep(0.02)

    def send(self, sig: int) -> None:
        """Send ``sig`` (e.g. ``signal.SIGINT``) if the process is still running."""
        if self.alive:
            self.popen.send_signal(sig)

    def wait(self, timeout: float) -> int:
        """Wait (bounded) for the process to end; its exit status (negative: killed by that signal).

        Raises
        ------
        LaunchTimeout
            Still running after ``timeout``: the message has its log tail with every thread's Python
            stack (:data:`~lipschitz_ctl.nodes.entry.STACK_DUMP_SIGNAL`, asked for here).
        """
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.dump_stacks()
            raise LaunchTimeout(f"{self.name} still running after {timeout} s\n{self.tail(12000)}") from None

    def dump_stacks(self, settle_s: float = 1.0) -> None:
        """Ask a running node process for every thread's Python stack (written to its log); with py-spy
        installed beside this Python (a profiling tool, not a dependency), every thread's native stack too."""
        from ..nodes.entry import STACK_DUMP_SIGNAL

        if not self.alive:
            return
        self.popen.send_signal(STACK_DUMP_SIGNAL)
        time.sleep(settle_s)
        spy = Path(sys.executable).with_name("py-spy")
        if spy.is_file() and self.alive:
            try:
                out = subprocess.run([str(spy), "dump", "--native", "--pid", str(self.pid)], capture_output=True,
                                     text=True, timeout=30)
                self._log.write(f"\n--- py-spy dump --native:\n{out.stdout}{out.stderr}".encode())
            except (OSError, subprocess.SubprocessError) as exc:
                self._log.write(f"\n--- py-spy dump failed: {exc}\n".encode())

    def kill(self) -> int:
        """SIGKILL (if running) and reap; the exit status."""
        if self.alive:
            self.popen.kill()
        rc = self.popen.wait(timeout=30)
        self._log.flush()
        return rc

    def close(self) -> None:
        self.kill()
        self._log.close()


class Probe:
    """An rclpy node in this process on the graph's domain, spun only inside bounded waits."""

    def __init__(self, domain_id: int, name: str = "fault_probe") -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.experimental import EventsExecutor

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        # the EventsExecutor: a probe recording 500 Hz topics must keep up (the SingleThreadedExecutor
        # lost most of the ground truth on a loaded machine)
        self.executor = EventsExecutor(context=self.context)
        self._subs: dict[str, Any] = {}
        self.executor.add_node(self.node)

    def subscribe(
        self, topic: str, msgtype: type | None = None, qos: Any = None, *, mode: str = "realtime"
    ) -> list[tuple[float, Any]]:
        """Record every message of ``topic`` as ``(time.monotonic() at receipt, msg)``.

        The type and QoS default to the suite's (:mod:`msg_utils.topics`, :func:`msg_utils.qos.topic_qos`,
        with a 1000-message history so that bursts are not lost between spins).
        """
        from msg_utils.qos import topic_qos
        from msg_utils.topics import TOPIC_TYPES, message_class

        got: list[tuple[float, Any]] = []
        self._subs[topic] = self.node.create_subscription(
            msgtype or message_class(TOPIC_TYPES[topic]), topic, lambda m: got.append((time.monotonic(), m)),
            qos if qos is not None else topic_qos(topic, mode, depth=1000),
        )
        return got

    def unsubscribe(self, topic: str) -> None:
        """Stop recording ``topic`` (what was recorded stays in its list)."""
        sub = self._subs.pop(topic, None)
        if sub is not None:
            self.node.destroy_subscription(sub)

    def wait_for_nodes(self, names: Sequence[str], timeout: float) -> None:
        """Spin until every node in ``names`` is in the ROS graph (constructed, not necessarily spinning)."""
        want = set(names)
        self.spin_until(lambda: want <= set(self.node.get_node_names()), timeout, f"nodes {sorted(want)} in the graph")

    def spin_until(
        self, predicate: Callable[[], bool], timeout: float, what: str = "condition", *, check_period: float = 0.02
    ) -> None:
        """Spin until ``predicate()`` holds; :class:`LaunchTimeout` after ``timeout`` s.

        The predicate is evaluated at most once per ``check_period`` s of spinning (and once more
        before giving up), not after every callback: a predicate that looks at everything recorded
        so far costs more as the recording grows, and evaluated per callback it kept the probe from
        keeping up with 500 Hz topics on a loaded machine (their history overflowed, the probe saw a
        thinned-out recording, and a wait on "a second of samples" never ended).
        """
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                raise LaunchTimeout(f"probe: {what} not reached within {timeout} s")
            check = min(time.monotonic() + check_period, end)
            while True:
                self.executor.spin_once(timeout_sec=max(min(0.05, check - time.monotonic()), 0.0))
                if time.monotonic() >= check:
                    break

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(end - time.monotonic(), 0.0)))

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()


class Graph:
    """Node processes of one test on one domain; everything is killed on :meth:`close`.

    Parameters
    ----------
    workdir
        Where the logs (``<name>.log``) go (a test's ``tmp_path``).
    domain_id
        ROS domain of every process (see :func:`domain_lease`).
    mode
        ``realtime`` or ``lockstep`` (lockstep also sets ``use_sim_time``).
    scenario
        Picks its runtime's node-parameter file (``ScenarioRuntime.node_params_file``).
    env
        Extra environment variables of every process.
    nice
        Niceness of the node processes; default :data:`REALTIME_NICE` in real time, unchanged in
        lockstep (where time does not depend on the scheduler).
    """

    def __init__(
        self,
        workdir: Path,
        domain_id: int,
        *,
        mode: str = "realtime",
        scenario: str = "megatorque",
        env: Mapping[str, str] | None = None,
        nice: int | None = None,
    ) -> None:
        if not (EXE_DIR / "plant").exists():
            raise LaunchTimeout(f"colcon install missing ({EXE_DIR}): run `make setup` first")
        self.workdir = Path(workdir)
        self.domain_id = domain_id
        self.mode = mode
        self.env = node_env(domain_id, env)
        from ..runtime.registry import get_runtime

        self.params_files = [SHARE_CONFIG / "ros.yaml", SHARE_CONFIG / get_runtime(scenario).node_params_file]
        self.procs: dict[str, NodeProcess] = {}
        self._probes: list[Probe] = []
        self.nice = (REALTIME_NICE if mode == "realtime" else None) if nice is None else nice

    def start(
        self, node: str, *, name: str | None = None, env: Mapping[str, str] | None = None,
        prefix: Sequence[str] = (), ros_args: Sequence[str] = (), **params: Any
    ) -> NodeProcess:
        """Start executable ``node`` with ``params`` as ``-p <node>:<key>:=<value>``.

        ``name`` keys the process in :attr:`procs` and names its log (default: ``node``;
        a restarted node needs a new one); ``env`` adds to the graph's environment; ``prefix``
        is put before the command (e.g. ``["ip", "netns", "exec", "host_a"]``); ``ros_args`` are
        appended after the parameters (e.g. ``["-r", "/joint_commands:=/effort_controller/commands"]``).
        """
        if node not in (*NODES, *OTHER_EXECUTABLES):
            raise ValueError(f"unknown node executable {node!r}; known {(*NODES, *OTHER_EXECUTABLES)}")
        key = name or node
        if key in self.procs and self.procs[key].alive:
            raise ValueError(f"{key} is running already")
        sets: dict[str, Any] = {"mode": self.mode}
        if self.mode == "lockstep":
            sets["use_sim_time"] = True
        sets.update(params)
        niceness = ["nice", "-n", str(self.nice)] if self.nice else []
        cmd = [*prefix, *niceness, str(EXE_DIR / node), "--ros-args"]
        for f in self.params_files:
            cmd += ["--params-file", str(f)]
        for k, v in sets.items():
            cmd += ["-p", f"{node}:{k}:={ros_value(v)}"]
        cmd += list(ros_args)
        proc = NodeProcess(key, cmd, {**self.env, **(env or {})}, self.workdir / f"{key}.log")
        self.procs[key] = proc
        return proc

    def probe(self) -> Probe:
        """An rclpy probe node on this domain (closed with the graph)."""
        p = Probe(self.domain_id)
        self._probes.append(p)
        return p

    def close(self) -> None:
        """SIGKILL and reap every process still running, close the logs and probes (idempotent)."""
        for proc in self.procs.values():
            proc.close()
        for p in self._probes:
            with contextlib.suppress(Exception):
                p.close()
        self._probes.clear()

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def stop_and_collect(procs: Sequence[NodeProcess], sig: int = signal.SIGINT, timeout: float = 20.0) -> dict[str, int]:
    """Send ``sig`` to every process, wait (bounded) for each; ``{name: exit status}``."""
    for p in procs:
        p.send(sig)
    return {p.name: p.wait(timeout) for p in procs}
