"""Console entry points: ``ros2 run lipschitz_ctl plant|observer|controller|estimator|recorder``.

Each builds one node from its ``--ros-args`` (``--params-file config/…``,
``-p name:=value``) and spins it on an ``EventsExecutor`` (the 500 Hz path;
never the MultiThreadedExecutor). rclpy's signal handlers turn SIGINT and
SIGTERM into a context shutdown, which ends the spin; the ``finally`` then
tears the node down — for the recorder that closes the bag cleanly (MCAP
summary and ``metadata.yaml`` written).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

from ..errors import LipschitzCtlError


def _run(
    make: Callable[[Any], Any], argv: Sequence[str] | None, *, on_exit: Callable[[Any], None] | None = None
) -> int:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.task import Future

    from ..harness.ros_env import isolate_discovery

    isolate_discovery()
    args = list(sys.argv if argv is None else argv)
    ctx = Context()
    rclpy.init(args=args, context=ctx)
    # SIGINT and SIGTERM end the spin (within one 0.5 s slice) and run the clean-up below.
    import signal

    def _shutdown(signum: int, frame: Any) -> None:
        ctx.try_shutdown()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _shutdown)
    node = None
    try:
        node = make(ctx)
        # Fewer, later cyclic-GC pauses on the 500 Hz path: freeze the start-up heap, collect
        # generation 0 every 50,000 net allocations instead of 700.
        import gc

        gc.collect()
        gc.freeze()
        gc.set_threshold(50_000, 20, 20)
        executor = EventsExecutor(context=ctx)
        executor.add_node(node)
        # EventsExecutor.spin() of rclpy 7.1.6 never fires timers here (measured: a 10 ms timer
        # stays silent for 5 s); spin_until_future_complete does, so spin in bounded slices of it.
        never = Future()
        try:
            while ctx.ok():
                executor.spin_until_future_complete(never, timeout_sec=0.5)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            executor.shutdown(timeout_sec=1.0)
        return 0
    except LipschitzCtlError as exc:
        print(f"{args[0] if args else 'node'}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            if on_exit is not None:
                on_exit(node)
            node.destroy_node()
        if ctx.ok():
            rclpy.shutdown(context=ctx)


def plant_main(argv: Sequence[str] | None = None) -> int:
    """``plant``: the simulated arm (or flexible link) behind its driver."""
    from .plant import PlantNode

    def on_exit(node: Any) -> None:
        node.stop()

    return _run(lambda ctx: PlantNode(context=ctx, keep_log=False), argv, on_exit=on_exit)


def observer_main(argv: Sequence[str] | None = None) -> int:
    """``observer``: the scenario's state observer."""
    from .observer import ObserverNode

    return _run(lambda ctx: ObserverNode(context=ctx), argv)


def controller_main(argv: Sequence[str] | None = None) -> int:
    """``controller``: the scenario's control law."""
    from .controller import ControllerNode

    return _run(lambda ctx: ControllerNode(context=ctx), argv)


def estimator_main(argv: Sequence[str] | None = None) -> int:
    """``estimator``: the adaptive estimator of Ch. 5."""
    from .estimator import EstimatorNode

    return _run(lambda ctx: EstimatorNode(context=ctx), argv)


def recorder_main(argv: Sequence[str] | None = None) -> int:
    """``recorder``: every topic into an MCAP bag; the bag is closed on exit, SIGINT and SIGTERM."""
    from .recorder import RecorderNode

    def on_exit(node: Any) -> None:
        node.close()

    return _run(lambda ctx: RecorderNode(context=ctx), argv, on_exit=on_exit)
