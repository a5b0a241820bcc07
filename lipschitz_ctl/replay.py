"""``lipschitz-ctl replay BAG``: the estimator and observer offline over a recorded run.

Offline (default): the joint states of the bag are decoded in one batch
(:func:`~lipschitz_ctl.drivers.bag_replay.joint_state_arrays`, the decoding, checks and time
order of :class:`~lipschitz_ctl.drivers.bag_replay.BagReplayDriver`) and fed, as fast as
possible, to the estimator and observer of the scenario's runtime — the tick pipeline the
nodes run (``update(t, period, sample)``), so a lockstep bag is reproduced exactly by
construction. The estimates are compared with the ground truth recorded in the bag (the
runtime's ``replay_errors``) and with the estimates the nodes published live (matched by label). ``--publish``
instead plays every recorded message back onto its topic, with a
``/clock``, at ``--rate`` × the recorded pace.

A truncated or corrupted bag is an error naming what is wrong; with
``--recover`` everything in its complete chunks is used.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from msg_utils import bags
from msg_utils.codec import Layout
from msg_utils.conversions import JointSample
from msg_utils.topics import CLOCK, ESTIMATE, GROUND_TRUTH, JOINT_STATES, OBSERVER_STATE, TOPIC_TYPES

from .drivers.bag_replay import JointStateArrays
from .errors import BagError, ConfigError
from .runtime.spec import RunLogs, RuntimeSetup


@dataclass
class Recorded:
    """Recorded labelled arrays of one topic: stamps (N,) and values (N, n), in the bag's order."""

    labels: tuple[str, ...]
    stamp: np.ndarray
    values: np.ndarray

    def last_by_stamp(self) -> tuple[np.ndarray, np.ndarray]:
        """The distinct stamps (sorted) and the values last recorded with each (what a dict by stamp keeps)."""
        u, rows = _last_rows(self.stamp)
        return u, self.values[rows]


def _last_rows(stamps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct ``stamps`` (sorted) and the index of the last row holding each."""
    u, first_from_end = np.unique(stamps[::-1], return_index=True)
    return u, stamps.size - 1 - first_from_end


def _arrays(messages: bags.TopicMessages | None) -> Recorded | None:
    from msg_utils.batch_decode import decode_arrays
    from msg_utils.errors import MalformedMessageError

    if messages is None or not len(messages):
        return None
    try:
        batch = decode_arrays(messages.block)
    except MalformedMessageError:
        return None
    return Recorded(batch.labels, batch.stamp, batch.values)


def _by_name(rec: Recorded | None, layout: Layout | None) -> Recorded | None:
    """``rec`` with its values in ``layout``'s order, matched by label (None if the labels differ)."""
    if rec is None or layout is None:
        return rec
    if set(rec.labels) != set(layout.labels) or len(rec.labels) != len(layout.labels):
        return None
    order = [rec.labels.index(k) for k in layout.labels]
    return Recorded(layout.labels, rec.stamp, rec.values[:, order])


def _vs_live(stamps: np.ndarray, mine: np.ndarray, live: Recorded) -> dict[str, Any]:
    """Replayed rows ``mine`` (one per stamp of ``stamps``) against the recorded ones, matched by stamp.

    Per stamp the last row counts (replayed and recorded alike), as in a dict keyed by stamp.
    """
    mine_u, mine_rows = _last_rows(stamps)
    live_u, live_vals = live.last_by_stamp()
    common, im, il = np.intersect1d(mine_u, live_u, assume_unique=True, return_indices=True)
    diff = np.abs(mine[mine_rows[im]] - live_vals[il]) if common.size else np.zeros((0,))
    return {
        "matched": int(common.size),
        "replayed": int(mine_u.size),
        "recorded": int(live_u.size),
        "max_abs_diff": float(diff.max()) if diff.size else None,
        "identical": bool(common.size) and bool(diff.size) and float(diff.max()) == 0.0,
    }


def _replay_ticks(setup: RuntimeSetup, js: JointStateArrays, times: list[float], *, method: str,
                  observer_params: Mapping[str, Any]) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The scenario's estimator and observer ``update`` over every sample (the nodes' own tick pipeline)."""
    rt = setup.runtime
    names = rt.joint_names
    dt = setup.period
    estimator = setup.estimator(method) if rt.has_estimator else None
    observer = setup.observer(observer_params) if rt.has_observer else None
    est_rows: list[np.ndarray] = []
    obs_rows: list[np.ndarray] = []
    for k, t in enumerate(times):
        sample = JointSample(names, js.position[k], js.velocity[k], js.effort[k], float(js.stamp[k]))
        if estimator is not None:
            est_rows.append(estimator.update(t, dt, sample))
        if observer is not None:
            obs_rows.append(observer.update(t, dt, sample))
    return (np.array(est_rows) if estimator is not None else None), \
        (np.array(obs_rows) if observer is not None else None)


def replay_offline(
    bag: Path | str,
    *,
    scenario: str | None = None,
    cfg: Mapping[str, Any] | None = None,
    recover: bool = False,
    observer_params: Mapping[str, Any] | None = None,
    method: str = "",
) -> dict[str, Any]:
    """Run the scenario's estimator and observer over the bag's joint states; compare; time it.

    ``method`` is the estimator node's ``method`` parameter the bag was recorded
    with ('' = the runtime's default: for the arm ``adaptive``; or the identification
    methods ``ls`` / ``gradient``). ``observer_params`` are the observer node's
    parameters (``velocity_bandwidth``, ``use_model``, ``max_gap_periods``).

    Returns a JSON-able mapping: sample count, recorded duration, replay time
    and speed (× real time), max abs(replayed − live) per topic, and the
    runtime's errors against the recorded ground truth.

    Raises
    ------
    BagError
        Missing, truncated (without ``recover``) or empty bag.
    """
    from msg_utils.batch_decode import decode_joint_states

    from .config import load_scenario_config
    from .drivers.bag_replay import joint_state_arrays
    from .nodes.common import time_of
    from .replay_decentralized import ROUTES, replay_decentralized, subsystem_count
    from .runtime.registry import get_runtime, runtime_for_joints

    if scenario in ROUTES:  # Chapter 3: per-subsystem topics
        return replay_decentralized(bag, scenario=scenario, cfg=cfg, recover=recover)
    t_load = time.perf_counter()
    # /clock only tells lockstep from real time: an intact bag's metadata counts it, so it is not read
    rec = bags.read_topics(bag, [JOINT_STATES, GROUND_TRUTH, ESTIMATE, OBSERVER_STATE], recover=recover)
    if scenario is None and subsystem_count(rec.bag_counts) > 0:  # the metadata lists per-subsystem topics
        return replay_decentralized(bag, scenario=scenario, cfg=cfg, recover=recover)
    if rec.bag_counts:
        n_clock = rec.bag_counts.get(CLOCK, 0)
    else:  # recovered from a damaged bag: count what survived of /clock
        n_clock = len(bags.recover_raw(bag, [CLOCK]).messages)
    states = rec.get(JOINT_STATES)
    if states is None or not len(states):
        raise BagError(f"bag {bag} holds no {JOINT_STATES}")
    if scenario:
        rt = get_runtime(scenario)
    else:
        rt = runtime_for_joints(decode_joint_states([states.block[0]]).names)
    name = rt.name
    cfg = cfg if cfg is not None else load_scenario_config(name)
    setup = rt.setup(cfg)
    dt = setup.period
    lockstep = n_clock > 0
    # build (and import) the estimator and observer now: replay_s times the replay, not imports or designs
    if rt.has_observer:
        setup.observer(observer_params or {})
    if rt.has_estimator:
        setup.estimator(method)
    load_s = time.perf_counter() - t_load

    # --- the replay proper: decode -> estimator / observer, as fast as possible
    t0 = time.perf_counter()
    js = joint_state_arrays(bag, states, rt.joint_names)
    origin = None if (lockstep or not js.stamp.size) else float(js.stamp[0])
    times = [time_of(s, origin=origin, dt=dt) for s in js.stamp.tolist()]
    E, O = _replay_ticks(setup, js, times, method=method, observer_params=observer_params or {})
    replay_s = time.perf_counter() - t0
    n = int(js.stamp.size)
    duration = float(js.stamp[-1] - js.stamp[0] + dt) if n else 0.0

    out: dict[str, Any] = {
        "bag": str(bag),
        "scenario": name,
        "complete": rec.complete,
        "recovery_error": rec.error or None,
        "mode": "lockstep" if lockstep else "realtime",
        "samples": n,
        "duration_s": duration,
        "load_s": load_s,
        "replay_s": replay_s,
        "speed_x_realtime": duration / replay_s if replay_s > 0 else None,
        "topic_counts": {**({CLOCK: n_clock} if n_clock else {}), **rec.counts()},
        "complete_replay_s": None,
    }
    # --- comparisons (recorded arrays matched to the runtime's layouts by label), vectorized by stamp
    for key, topic, mine, layout in (("estimate", ESTIMATE, E, setup.estimate_layout),
                                     ("observer", OBSERVER_STATE, O, rt.observer_layout)):
        live = _by_name(_arrays(rec.get(topic)), layout)
        if live is None or mine is None or not n:
            continue
        out[f"{key}_vs_live"] = _vs_live(js.stamp, mine, live)
    truth = _arrays(rec.get(GROUND_TRUTH))
    if truth is not None and rt.replay_errors is not None:
        out["vs_truth"] = rt.replay_errors(_replay_logs(setup, js, truth, E, O))
    total = time.perf_counter() - t_load
    out["complete_replay_s"] = total
    out["speed_x_realtime_including_io"] = duration / total if total > 0 else None
    return out


def _replay_logs(setup: RuntimeSetup, js: JointStateArrays, truth: Recorded, est: np.ndarray | None,
                 obs: np.ndarray | None) -> RunLogs:
    """The replayed samples that have recorded ground truth, as :class:`RunLogs` (``commanded``: the
    effort the joint states report; ``tick``: periods since the first such sample). ``est`` / ``obs``:
    the replayed rows, one per joint state (None: no estimator / observer)."""
    truth_u, truth_vals = truth.last_by_stamp()
    at = np.minimum(np.searchsorted(truth_u, js.stamp), max(truth_u.size - 1, 0))
    keep = np.flatnonzero(truth_u[at] == js.stamp) if truth_u.size else np.zeros(0, dtype=np.intp)
    stamps = js.stamp[keep]
    rt = setup.runtime
    dt = setup.period
    tick = np.rint((stamps - stamps[0]) / dt).astype(np.int64) if keep.size else np.zeros(0, dtype=np.int64)
    T = truth_vals[at[keep]] if keep.size else np.zeros((0, len(truth.labels)))
    all_stamps = js.stamp.tolist()
    return RunLogs(
        dt=dt, law="", tick=tick, stamp=stamps, position=js.position[keep], velocity=js.velocity[keep],
        commanded=js.effort[keep], truth=T, truth_labels=truth.labels,
        observer=dict(zip(all_stamps, obs)) if obs is not None else {},
        observer_layout=rt.observer_layout, estimates=dict(zip(all_stamps, est)) if est is not None else {},
        estimate_layout=setup.estimate_layout,
    )


# ---------------------------------------------------------------------------- publish
def _player_qos(topic: str) -> Any:
    """The bag player's QoS: reliable, keep all (latched topics stay latched)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from msg_utils.qos import LATCHED_TOPICS

    durability = DurabilityPolicy.TRANSIENT_LOCAL if topic in LATCHED_TOPICS else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE, durability=durability)


def publish_bag(
    bag: Path | str, *, rate: float = 1.0, recover: bool = False, domain_id: int | None = None,
    wait_subscribers: int = 0, match_timeout_s: float = 10.0, ack_window: int = 0, ack_timeout_s: float = 10.0,
) -> dict[str, Any]:
    """Play every recorded message onto its topic at ``rate`` × the recorded pace, with ``/clock``.

    ``/clock`` is published from the recorded timestamps each time they
    advance (the recorded ``/clock``, if any, is replaced by it). With
    ``wait_subscribers`` it first waits (at most ``match_timeout_s``) until every
    topic has that many subscribers. Every topic whose message type is importable
    is played (also topics of bags this project did not write).

    Flow control: the writers are reliable and keep all; after ``ack_window``
    messages on a topic the player blocks until the matched reliable subscribers
    acknowledged them (``Publisher.wait_for_all_acked``, at most ``ack_timeout_s``
    each), so it is never more than ``ack_window`` messages per topic ahead of its
    slowest reliable subscriber, whatever the load (a subscriber that keeps all,
    or keeps at least ``ack_window``, then receives every message in order).
    ``ack_window`` 0 (the default here; the command line uses 100) disables the
    blocking: the keep-all writers alone then make publish() wait only when Fast DDS's
    history limit is reached. The acknowledgements take a heartbeat period
    (:mod:`lipschitz_ctl.bag_player_dds` shortens it for a fresh process). Returns the achieved message rate next
    to the bag's, the acknowledgement waits and the topics that never matched.
    """
    from rclpy.duration import Duration
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock as ClockMsg

    from msg_utils.topics import message_class

    from .harness.ros_env import ros_context

    if not rate > 0:
        raise ConfigError(f"--rate must be > 0, got {rate}")
    if not (isinstance(ack_window, int) and ack_window >= 0):
        raise ConfigError(f"--ack-window must be an integer >= 0, got {ack_window!r}")
    rec = bags.read_raw(bag, None, recover=recover)
    classes: dict[str, Any] = {}
    skipped: dict[str, str] = {}
    for m in rec.messages:
        if m.topic == CLOCK or m.topic in classes or m.topic in skipped:
            continue
        try:
            classes[m.topic] = message_class(TOPIC_TYPES.get(m.topic, m.msgtype))
        except (ImportError, AttributeError, ValueError):
            skipped[m.topic] = m.msgtype
    msgs = [m for m in rec.messages if m.topic in classes]
    if not msgs:
        raise BagError(f"bag {bag} has no messages to publish (types not importable: {skipped})")
    ack_timeout = Duration(nanoseconds=int(ack_timeout_s * 1e9))
    with ros_context(domain_id) as ctx:
        node = Node("bag_player", context=ctx)
        try:
            # Reliable + keep-all writers, and at most ack_window unacknowledged messages per topic: a slow
            # or starved subscriber makes the player wait instead of losing messages (with keep-last 20 and
            # no window, a loaded machine lost 32 of 500 joint states to a reliable subscriber).
            pubs = {t: node.create_publisher(classes[t], t, _player_qos(t)) for t in classes}
            clock = node.create_publisher(ClockMsg, CLOCK, _player_qos(CLOCK))
            deadline = time.monotonic() + match_timeout_s
            while wait_subscribers and time.monotonic() < deadline and any(
                p.get_subscription_count() < wait_subscribers for p in (*pubs.values(), clock)
            ):
                time.sleep(0.01)
            unmatched = sorted(t for t, p in pubs.items() if p.get_subscription_count() < wait_subscribers)
            t_bag0 = msgs[0].timestamp_ns
            wall0 = time.perf_counter()
            last_clock = -1
            cmsg = ClockMsg()
            lag_max = 0.0
            in_flight = dict.fromkeys(pubs, 0)
            ack_waits = ack_timeouts = 0
            for m in msgs:
                target = wall0 + (m.timestamp_ns - t_bag0) * 1e-9 / rate
                now = time.perf_counter()
                if target > now:
                    time.sleep(target - now)
                else:
                    lag_max = max(lag_max, now - target)
                if m.timestamp_ns != last_clock:
                    cmsg.clock.sec, cmsg.clock.nanosec = divmod(m.timestamp_ns, 1_000_000_000)
                    clock.publish(cmsg)
                    last_clock = m.timestamp_ns
                pubs[m.topic].publish(m.data)
                in_flight[m.topic] += 1
                if ack_window and in_flight[m.topic] >= ack_window:
                    ack_waits += 1
                    ack_timeouts += int(not pubs[m.topic].wait_for_all_acked(ack_timeout))
                    in_flight[m.topic] = 0
            wall = time.perf_counter() - wall0
            for pub in (*pubs.values(), clock):  # reliable: let subscribers receive the tail
                ack_timeouts += int(not pub.wait_for_all_acked(ack_timeout))
        finally:
            node.destroy_node()
    span = (msgs[-1].timestamp_ns - t_bag0) * 1e-9
    return {
        "bag": str(bag),
        "messages": len(msgs),
        "topics": sorted(classes),
        "skipped_topics": skipped,
        "unmatched_topics": unmatched,
        "bag_span_s": span,
        "bag_message_rate_hz": len(msgs) / span if span > 0 else None,
        "wall_s": wall,
        "published_rate_hz": len(msgs) / wall if wall > 0 else None,
        "rate_factor": rate,
        "max_lag_ms": lag_max * 1e3,
        "ack_window": ack_window,
        "ack_waits": ack_waits,
        "ack_timeouts": ack_timeouts,
    }


# -------------------------------------------------------------------------------- CLI
def cmd_replay(args: argparse.Namespace) -> int:
    from . import replay_mapped
    from .config import load_scenario_config
    from .scenarios.base import dumps

    if args.publish:
        from .bag_player_dds import use_fast_heartbeat

        use_fast_heartbeat()  # before this process's first participant: acknowledgements in ms, not 3 s
        result = publish_bag(args.bag, rate=args.rate, recover=args.recover, wait_subscribers=args.wait_subscribers,
                             ack_window=args.ack_window)
    elif replay_mapped.wanted(args):  # a foreign bag (joint / topic mapping) or --out
        result = replay_mapped.run_from_args(args)
    else:
        cfg = None
        if args.config is not None or args.scenario:
            if not args.scenario:
                raise ConfigError("--config needs --scenario")
            cfg = load_scenario_config(args.scenario, config_file=args.config)
        result = replay_offline(args.bag, scenario=args.scenario, cfg=cfg, recover=args.recover, method=args.method)
    if args.json:
        print(dumps(result))
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"replay {args.bag}")
    table.add_column("quantity")
    table.add_column("value")
    for key, value in result.items():
        table.add_row(key, str(value))
    Console().print(table)
    return 0


def add_command(subparsers: Any) -> None:
    """Add ``replay`` to the ``lipschitz-ctl`` subcommands."""
    p = subparsers.add_parser(
        "replay",
        help="run the estimator/observer offline over a recorded bag, or publish it",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  lipschitz-ctl replay bags/megatorque-lockstep-... --json\n"
        "  lipschitz-ctl replay bags/run --publish --rate 1\n"
        "  lipschitz-ctl replay bags/cut-bag --recover\n"
        "  lipschitz-ctl replay my_arm_bag --method gradient --joints base_joint,elbow_joint \\\n"
        "      --commands-topic /effort_controller/commands --out out/my_arm",
    )
    p.add_argument("bag", type=Path, help="bag directory (metadata.yaml + .mcap) or the .mcap file")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--publish", action="store_true", help="play the bag onto its topics with /clock")
    p.add_argument("--rate", type=float, default=1.0, help="--publish: pace factor (1 = as recorded)")
    p.add_argument("--wait-subscribers", type=int, default=0,
                   help="--publish: wait until every topic has this many subscribers")
    p.add_argument("--ack-window", type=int, default=100,
                   help="--publish: wait for the reliable subscribers' acknowledgement after this many messages "
                   "per topic (0 = never)")
    p.add_argument("--recover", action="store_true", help="use the complete chunks of a truncated bag")
    p.add_argument("--scenario", default=None, help="scenario (default: from the recorded joint names)")
    p.add_argument("--config", type=Path, default=None, help="scenario YAML (with --scenario)")
    p.add_argument("--method", choices=["adaptive", "ls", "gradient"], default="",
                   help="the estimator node's method the bag was recorded with (default: the scenario's "
                        "first, adaptive)")
    from .replay_mapped import add_arguments

    add_arguments(p)
    p.set_defaults(func=cmd_replay)
