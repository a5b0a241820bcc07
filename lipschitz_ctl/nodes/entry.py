"""Console entry points: ``ros2 run lipschitz_ctl plant|observer|controller|estimator|recorder``.

Each builds one node from its ``--ros-args`` (``--params-file config/…``,
``-p name:=value``) and spins it on an ``EventsExecutor`` (the 500 Hz path;
never the MultiThreadedExecutor).

Shutdown (SIGINT, SIGTERM, SIGHUP; exit status 0, no traceback)
----------------------------------------------------------------
rclpy's own signal handlers are not installed: they shut the context down
from a helper thread (and Python's SIGINT handler raises KeyboardInterrupt)
at an arbitrary point of whatever callback is running, so a publish in that
callback fails with ``RCLError: publisher's context is invalid`` — the
traceback and exit status 1 seen on Ctrl-C. Here the handlers only *record*
the request (:class:`StopRequest`); the spin runs in slices of
:data:`SPIN_SLICE_S`, so the loop sees the request within one slice, after
the running callback has returned, and tears down in order: executor,
``on_exit`` (the recorder closes its bag, the plant stops), node, context.
Nothing calls into rcl after the context is shut down. The plant's
``shutdown_when_done`` takes the same path (``finished``): it no longer
shuts the context down from inside its own timer callback.

The handlers are installed before numpy, rclpy or the node module are
imported; a signal that arrives earlier still, while the interpreter and the
entry-point script start (measured on a loaded 2-core machine: ~0.15 s after
exec for one process, up to ~0.3 s when five start at once; the node imports
used to add 0.5-0.8 s), gets Python's default behaviour (SIGTERM: killed, -15;
SIGINT: KeyboardInterrupt) — no participant, no bag is open yet then.

DDS transport
-------------
Before the participant exists, :mod:`.dds_transport` selects the shipped
UDPv4-only Fast DDS profile (no shared memory: a SIGKILLed peer can stall SHM
publishers for ~2 s) and removes shared-memory files that killed Fast DDS
processes left in ``/dev/shm``.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

#: Signals that end a node cleanly.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: Longest time [s] the spin runs before it looks at a pending stop request (the Ctrl-C latency).
SPIN_SLICE_S = 0.1


class StopRequest:
    """What the signal handlers record: the first stop signal received (0 = none)."""

    def __init__(self) -> None:
        self.signum = 0

    def __call__(self, signum: int, frame: Any) -> None:
        # Runs in the main thread between two bytecodes of whatever is running, possibly in the
        # middle of a callback: touch nothing but this attribute (no rcl, no locks, no futures).
        if not self.signum:
            self.signum = signum

    def install(self) -> StopRequest:
        for sig in STOP_SIGNALS:
            signal.signal(sig, self)
        return self


#: Signal on which a node process writes every thread's Python stack to stderr (``faulthandler``).
STACK_DUMP_SIGNAL = signal.SIGUSR1


def _run(
    make: Callable[[Any], Any],
    argv: Sequence[str] | None,
    *,
    on_exit: Callable[[Any], None] | None = None,
    finished: Callable[[Any], bool] | None = None,
) -> int:
    """Build a node with ``make(context)``, spin it until a stop signal (or ``finished(node)``), tear down.

    Returns the exit status: 0 after a stop signal, ``finished`` or an external context
    shutdown; 2 for a :class:`~lipschitz_ctl.errors.LipschitzCtlError` while building the node
    (one line on stderr). Anything else (a bug) propagates with its traceback.
    """
    stop = StopRequest().install()  # first: before the slow imports below
    import faulthandler
    import gc

    # SIGUSR1: every thread's Python stack to stderr (the launcher asks for it when a node does not exit)
    faulthandler.register(STACK_DUMP_SIGNAL, all_threads=True)

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    from ..errors import LipschitzCtlError
    from .dds_transport import clean_stale_shm, isolate_discovery, use_udp_profile

    args = list(sys.argv if argv is None else argv)
    isolate_discovery()
    try:
        transport = use_udp_profile()  # before the first participant exists
    except LipschitzCtlError as exc:
        print(f"{args[0] if args else 'node'}: error: {exc}", file=sys.stderr)
        return 2
    stale = clean_stale_shm()
    ctx = Context()
    rclpy.init(args=args, context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    executor = None
    try:
        if stop.signum:
            return 0
        node = make(ctx)
        log = node.get_logger()
        log.debug(transport)
        if stale:
            log.info(f"removed {len(stale)} stale Fast DDS shared-memory files left by killed processes")
        # Fewer, later cyclic-GC pauses on the 500 Hz path: freeze the start-up heap, collect
        # generation 0 every 50,000 net allocations instead of 700.
        gc.collect()
        gc.freeze()
        gc.set_threshold(50_000, 20, 20)
        executor = EventsExecutor(context=ctx)
        executor.add_node(node)
        # EventsExecutor.spin() of rclpy 7.1.6 never fires timers here (measured: a 10 ms timer
        # stays silent for 5 s); spin_once does, and returns after one event or SPIN_SLICE_S.
        # (spin_until_future_complete fires them too, but leaks ~32 bytes per call in rclpy 7.1.6:
        # measured 1.57 MB per 50,000 calls, i.e. ~19 KB/min in 0.1-s slices; spin_once: 0.)
        try:
            while not stop.signum and ctx.ok() and not (finished is not None and finished(node)):
                executor.spin_once(timeout_sec=SPIN_SLICE_S)
        except ExternalShutdownException:
            pass
        return 0
    except LipschitzCtlError as exc:
        print(f"{args[0] if args else 'node'}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if executor is not None:
            # Out of the executor first, as the in-process harness does: a node still added to an
            # EventsExecutor whose shutdown had not finished hung in destroy_node (rclpy's
            # destroy_when_not_in_use) once in a few fault-suite runs at load, 20 s and more.
            if node is not None:
                try:
                    executor.remove_node(node)
                except Exception:  # the executor may already be shut down
                    pass
            executor.shutdown(timeout_sec=5.0)
        if node is not None:
            if on_exit is not None:
                on_exit(node)
            if not _destroy_within(node, DESTROY_TIMEOUT_S):
                _exit_now(f"destroy_node did not return within {DESTROY_TIMEOUT_S:g} s (rclpy waits for the "
                          "node to be out of use); exiting without it")
        ctx.try_shutdown()


#: How long a node process waits for rclpy's ``destroy_node`` at exit before it exits without it.
DESTROY_TIMEOUT_S = 10.0


def _destroy_within(node: Any, timeout_s: float) -> bool:
    """``node.destroy_node()`` on a helper thread; whether it returned within ``timeout_s``.

    rclpy 7's ``destroy_node`` ends in ``destroy_when_not_in_use``, which waits for every user of
    the node's handle; once in a few fault-suite runs at load (the node out of the executor, the
    executor shut down, every entity destroyed) it waited for good — a node that ignored Ctrl-C.
    """
    import threading

    done = threading.Event()

    def destroy() -> None:
        try:
            node.destroy_node()
        finally:
            done.set()

    threading.Thread(target=destroy, name="destroy_node", daemon=True).start()
    return done.wait(timeout_s)


def _exit_now(why: str) -> None:
    """Say why (with every thread's stack) and end the process with status 0, skipping the interpreter's
    teardown, which would wait for the same rclpy handles. The node's own work is done by then: its loop
    has stopped and ``on_exit`` ran (the recorder's bag is closed)."""
    import faulthandler
    import os

    print(f"warning: {why}", file=sys.stderr)
    faulthandler.dump_traceback(all_threads=True)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


# Each *_main imports its node module inside ``make`` (i.e. after _run installed the signal
# handlers): importing numpy, rclpy and the node takes ~0.5 s, a window in which a signal
# would otherwise get Python's default handling.


def plant_main(argv: Sequence[str] | None = None) -> int:
    """``plant``: the simulated arm (or flexible link) behind its driver, a lifecycle node.

    It configures and activates itself unless its parameter ``wait_for_manager`` is true; then it
    stays unconfigured until a lifecycle manager calls ``/plant/change_state``.
    """

    def make(ctx: Any) -> Any:
        from .plant import PlantNode

        node = PlantNode(context=ctx, keep_log=False)
        if not node.p["wait_for_manager"]:  # else a lifecycle manager calls /plant/change_state
            node.trigger_configure()
            node.trigger_activate()
        return node

    def on_exit(node: Any) -> None:
        node.stop()
        node.power_down()  # zero torque (no rcl call: the executor is already shut down)

    def finished(node: Any) -> bool:
        return bool(node.finished and node.p["shutdown_when_done"])

    return _run(make, argv, on_exit=on_exit, finished=finished)


def observer_main(argv: Sequence[str] | None = None) -> int:
    """``observer``: the scenario's state observer."""

    def make(ctx: Any) -> Any:
        from .observer import ObserverNode

        return ObserverNode(context=ctx)

    return _run(make, argv)


def controller_main(argv: Sequence[str] | None = None) -> int:
    """``controller``: the scenario's control law."""

    def make(ctx: Any) -> Any:
        from .controller import ControllerNode

        return ControllerNode(context=ctx)

    return _run(make, argv)


def estimator_main(argv: Sequence[str] | None = None) -> int:
    """``estimator``: the adaptive estimator of Ch. 5."""

    def make(ctx: Any) -> Any:
        from .estimator import EstimatorNode

        return EstimatorNode(context=ctx)

    return _run(make, argv)


def recorder_main(argv: Sequence[str] | None = None) -> int:
    """``recorder``: every topic into an MCAP bag; the bag is closed on exit, SIGINT and SIGTERM."""

    def make(ctx: Any) -> Any:
        from .recorder import RecorderNode

        return RecorderNode(context=ctx)

    def on_exit(node: Any) -> None:
        node.close()

    return _run(make, argv, on_exit=on_exit)


def ros2_control_contract_main(argv: Sequence[str] | None = None) -> int:
    """``ros2_control_contract``: the simulated arm behind ros2_control's topic contract."""

    def make(ctx: Any) -> Any:
        from .ros2_control_contract import Ros2ControlContractNode

        return Ros2ControlContractNode(context=ctx)

    return _run(make, argv, finished=lambda node: bool(node.finished))
