"""``lipschitz-ctl replay BAG``: the estimator and observer offline over a recorded run.

Offline (default): the joint states of the bag are decoded in one batch
(the decoding, checks and time order of
:class:`~lipschitz_ctl.drivers.bag_replay.BagReplayDriver`) and fed, as fast
as possible, to the estimator and observer the nodes use: for the arm
through their batch ``run`` methods (bit for bit the node adapters' per-sample
``step``, with the inputs validated once, not at every sample), for the other
scenarios through the node adapters themselves. The estimates are compared
with the ground truth recorded in the bag and with the estimates the nodes
published live (a lockstep bag must be reproduced exactly). ``--publish``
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
from msg_utils.topics import CLOCK, ESTIMATE, GROUND_TRUTH, JOINT_STATES, OBSERVER_STATE, TOPIC_TYPES

from .errors import BagError, ConfigError

JOINTS_TO_SCENARIO = {("base", "elbow"): "megatorque", ("motor",): "flexible-link"}


@dataclass
class Recorded:
    """Recorded labelled arrays of one topic, by stamp."""

    labels: tuple[str, ...]
    by_stamp: dict[float, np.ndarray]


def _arrays(messages: list[bags.RawMessage], topic: str) -> Recorded | None:
    from msg_utils.batch_decode import decode_arrays
    from msg_utils.errors import MalformedMessageError

    raws = [m.data for m in messages if m.topic == topic]
    if not raws:
        return None
    try:
        batch = decode_arrays(raws)
    except MalformedMessageError:
        return None
    return Recorded(batch.labels, {float(s): batch.values[i] for i, s in enumerate(batch.stamp)})


def _scenario_of(names: tuple[str, ...]) -> str:
    for joints, scenario in JOINTS_TO_SCENARIO.items():
        if set(joints) == set(names):
            return scenario
    raise ConfigError(f"cannot tell the scenario from joints {list(names)}; pass --scenario")


@dataclass
class JointStates:
    """The bag's joint states in time order, joints in the scenario's order: stamps (N,), arrays (N, n)."""

    stamp: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


def _joint_states(bag: Path | str, messages: list[bags.RawMessage], joint_names: tuple[str, ...]) -> JointStates:
    """Decode every ``/joint_states`` message in one batch, as ``BagReplayDriver`` does (same checks and order).

    Raises
    ------
    BagError
        Undecodable joint states or joints other than ``joint_names``.
    """
    from msg_utils.batch_decode import decode_joint_states
    from msg_utils.errors import MalformedMessageError

    try:
        batch = decode_joint_states([m.data for m in messages if m.topic == JOINT_STATES])
    except MalformedMessageError as exc:
        raise BagError(f"bag {bag}: {JOINT_STATES} cannot be decoded ({exc})") from exc
    if set(batch.names) != set(joint_names):
        raise BagError(f"bag {bag} records joints {list(batch.names)}, expected {list(joint_names)}")
    order = [batch.names.index(n) for n in joint_names]
    idx = np.argsort(batch.stamp, kind="stable")
    rows = np.ix_(idx, np.array(order, dtype=np.intp))
    return JointStates(batch.stamp[idx], batch.position[rows], batch.velocity[rows], batch.effort[rows])


def _replay_arm(
    cfg: Mapping[str, Any], dt: float, js: JointStates, times: list[float], observer_params: Mapping[str, Any]
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Megatorque: the estimator and observer over all samples through their batch ``run`` methods.

    Row k equals what the node adapters (``ArmEstimator``, ``ArmVelocityObserver``)
    return for sample k, bit for bit: same inner classes, same arithmetic, the
    inputs validated once instead of per sample.
    """
    from .estimation.base_link_estimator import BaseLinkEstimator
    from .estimation.joint_velocity_observer import JointVelocityObserver
    from .nodes.adapters import ARM_ESTIMATE_LABELS, periods_between

    est = BaseLinkEstimator.from_config(cfg).run(times, dt, js.position[:, 0], js.velocity[:, 0])
    # pack_arm_estimate, for all rows at once: theta_hat, theta_star, phi_star, t0, reset
    E = np.column_stack([est.theta_hat, est.theta_star, est.phi_star, est.t0, est.reset.astype(float)])
    observer = JointVelocityObserver.from_config(
        cfg, bandwidth=float(observer_params.get("velocity_bandwidth", 60.0)),
        use_model=bool(observer_params.get("use_model", True)),
    )
    periods = [periods_between(p, t, dt) for p, t in zip([None, *times[:-1]], times)]
    O = observer.run(times, js.position, js.effort, periods)
    return E, O, ARM_ESTIMATE_LABELS


def _replay_adapters(
    name: str, cfg: Mapping[str, Any], dt: float, joint_names: tuple[str, ...], js: JointStates, times: list[float],
    *, method: str = "adaptive", observer_params: Mapping[str, Any] | None = None,
) -> tuple[np.ndarray | None, np.ndarray, tuple[str, ...]]:
    """The node adapters sample by sample (estimate rows or None, observer rows, labels).

    Used for the scenarios without batch methods, for the arm's identification
    methods (``method`` = ``ls`` / ``gradient``, the estimator node's ``method`` parameter) and
    for bags with gaps longer than the observers' re-anchoring cap (the nodes restart the
    observer there) or with the loop open (zero effort twice in a row: the estimator holds its
    adaptation); the batch path has neither branch.
    """
    from msg_utils.conversions import JointSample

    from .nodes.adapters import make_estimator, make_observer

    op = observer_params or {}
    estimator = make_estimator(name, cfg, method=method)
    observer = make_observer(name, cfg, bandwidth=float(op.get("velocity_bandwidth", 60.0)),
                             use_model=bool(op.get("use_model", True)))
    est_rows: list[np.ndarray] = []
    obs_rows: list[np.ndarray] = []
    for k, t in enumerate(times):
        sample = JointSample(joint_names, js.position[k], js.velocity[k], js.effort[k], float(js.stamp[k]))
        if estimator is not None:
            est_rows.append(estimator.step(t, dt, sample))
        obs_rows.append(observer.step(t, dt, sample))
    E = np.array(est_rows) if estimator is not None else None
    return E, np.array(obs_rows), estimator.labels if estimator is not None else ()


def replay_offline(
    bag: Path | str,
    *,
    scenario: str | None = None,
    cfg: Mapping[str, Any] | None = None,
    recover: bool = False,
    observer_params: Mapping[str, Any] | None = None,
    method: str = "adaptive",
) -> dict[str, Any]:
    """Run the scenario's estimator and observer over the bag's joint states; compare; time it.

    ``method`` is the estimator node's ``method`` parameter the bag was recorded
    with (``adaptive``, or the identification methods ``ls`` / ``gradient``).

    Returns a JSON-able mapping: sample count, recorded duration, replay time
    and speed (× real time), max |replayed − live| per topic, and errors
    against the recorded ground truth.

    Raises
    ------
    BagError
        Missing, truncated (without ``recover``) or empty bag.
    """
    from .config import load_scenario_config
    from .nodes.adapters import wiring
    from .nodes.common import time_of

    t_load = time.perf_counter()
    # /clock only tells lockstep from real time: an intact bag's metadata counts it, so it is not read
    rec = bags.read_raw(bag, [JOINT_STATES, GROUND_TRUTH, ESTIMATE, OBSERVER_STATE], recover=recover)
    if rec.bag_counts:
        n_clock = rec.bag_counts.get(CLOCK, 0)
    else:  # recovered from a damaged bag: count what survived of /clock
        n_clock = len(bags.recover_raw(bag, [CLOCK]).messages)
    if not any(m.topic == JOINT_STATES for m in rec.messages):
        raise BagError(f"bag {bag} holds no {JOINT_STATES}")
    from msg_utils.batch_decode import decode_joint_states

    first_names = decode_joint_states([next(m.data for m in rec.messages if m.topic == JOINT_STATES)]).names
    name = scenario or _scenario_of(first_names)
    cfg = cfg if cfg is not None else load_scenario_config(name)
    w = wiring(name, cfg)
    lockstep = n_clock > 0
    if name == "megatorque":  # import the arm's estimator and observer now: replay_s times the replay, not imports
        from .estimation import (
            base_link_estimator,  # noqa: F401
            joint_velocity_observer,  # noqa: F401
        )
    load_s = time.perf_counter() - t_load

    # --- the replay proper: decode -> estimator / observer, as fast as possible
    t0 = time.perf_counter()
    js = _joint_states(bag, rec.messages, w.joint_names)
    if lockstep or not js.stamp.size:
        times = [time_of(s, origin=None, dt=w.dt) for s in js.stamp.tolist()]
    else:
        origin = float(js.stamp[0])
        times = [time_of(s, origin=origin, dt=w.dt) for s in js.stamp.tolist()]
    E: np.ndarray | None
    from .nodes.adapters import MAX_GAP_PERIODS, periods_between

    gaps = max((periods_between(p, t, w.dt) for p, t in zip([None, *times[:-1]], times)), default=1)
    zero = ~np.any(js.effort != 0.0, axis=1)
    open_loop = bool(np.any(zero[1:] & zero[:-1]))  # the estimator node holds (5.93) there (ArmEstimator)
    if name == "megatorque" and method == "adaptive" and gaps <= MAX_GAP_PERIODS and not open_loop:
        E, O, labels = _replay_arm(cfg, w.dt, js, times, observer_params or {})
    else:
        E, O, labels = _replay_adapters(name, cfg, w.dt, w.joint_names, js, times, method=method,
                                        observer_params=observer_params)
    stamps = js.stamp.tolist()
    est_out: dict[float, np.ndarray] = dict(zip(stamps, E)) if E is not None else {}
    obs_out: dict[float, np.ndarray] = dict(zip(stamps, O))
    replay_s = time.perf_counter() - t0
    n = len(stamps)
    duration = float(stamps[-1] - stamps[0] + w.dt) if n else 0.0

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
        "topic_counts": {**({CLOCK: n_clock} if n_clock else {}), **bags.topic_counts(rec.messages)},
        "complete_replay_s": None,
    }
    # --- comparisons
    for key, topic, mine in (("estimate", ESTIMATE, est_out), ("observer", OBSERVER_STATE, obs_out)):
        live = _arrays(rec.messages, topic)
        if live is None or not mine:
            continue
        common = [s for s in mine if s in live.by_stamp]
        diff = np.array([np.abs(mine[s] - live.by_stamp[s]) for s in common]) if common else np.zeros((0,))
        out[f"{key}_vs_live"] = {
            "matched": len(common),
            "replayed": len(mine),
            "recorded": len(live.by_stamp),
            "max_abs_diff": float(diff.max()) if diff.size else None,
            "identical": bool(common) and bool(diff.size) and float(diff.max()) == 0.0,
        }
    truth = _arrays(rec.messages, GROUND_TRUTH)
    if truth is not None:
        out["vs_truth"] = _truth_errors(name, truth, est_out, obs_out, js, labels)
    total = time.perf_counter() - t_load
    out["complete_replay_s"] = total
    out["speed_x_realtime_including_io"] = duration / total if total > 0 else None
    return out


def _truth_errors(
    name: str, truth: Recorded, est: dict[float, np.ndarray], obs: dict[float, np.ndarray], js: JointStates,
    est_labels: tuple[str, ...],
) -> dict[str, Any]:
    lab = {k: i for i, k in enumerate(truth.labels)}
    keep = [i for i, s in enumerate(js.stamp.tolist()) if s in truth.by_stamp]
    stamps = [float(js.stamp[i]) for i in keep]
    T = np.array([truth.by_stamp[s] for s in stamps])
    out: dict[str, Any] = {}
    if not stamps:
        return out
    t = np.array(stamps) - stamps[0]
    after = t >= 2.0 - 1e-9
    if name == "megatorque" and est:
        E = np.array([est[s] for s in stamps])
        elab = {k: i for i, k in enumerate(est_labels)}
        if np.any(after):
            out["I_hat_rms_error"] = float(np.sqrt(np.mean((E[after, elab["I_hat"]] - T[after, lab["I"]]) ** 2)))
            out["d_hat_rms_error"] = float(np.sqrt(np.mean((E[after, elab["d_hat"]] - T[after, lab["d"]]) ** 2)))
    if name == "megatorque" and obs:
        O = np.array([obs[s] for s in stamps])
        skip = t >= 0.1
        qd = T[:, [lab["qd[0]"], lab["qd[1]"]]]
        drive = js.velocity[keep]
        out["velocity_rms_error_observer"] = np.sqrt(np.mean((O[skip, 2:4] - qd[skip]) ** 2, axis=0)).tolist()
        out["velocity_rms_error_drive"] = np.sqrt(np.mean((drive[skip] - qd[skip]) ** 2, axis=0)).tolist()
    if name == "flexible-link" and obs:
        O = np.array([obs[s] for s in stamps])
        X = T[:, : O.shape[1]]
        out["x_hat_error_final"] = float(np.linalg.norm(O[-1] - X[-1]))
        out["x_hat_error_initial"] = float(np.linalg.norm(O[0] - X[0]))
    return out


# ---------------------------------------------------------------------------- publish
def _player_qos(topic: str) -> Any:
    """The bag player's QoS: reliable, keep all (latched topics stay latched)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from msg_utils.qos import LATCHED_TOPICS

    durability = DurabilityPolicy.TRANSIENT_LOCAL if topic in LATCHED_TOPICS else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE, durability=durability)


def publish_bag(
    bag: Path | str, *, rate: float = 1.0, recover: bool = False, domain_id: int | None = None,
    wait_subscribers: int = 0, match_timeout_s: float = 10.0,
) -> dict[str, Any]:
    """Play every recorded message onto its topic at ``rate`` × the recorded pace, with ``/clock``.

    ``/clock`` is published from the recorded timestamps each time they
    advance (the recorded ``/clock``, if any, is replaced by it). With
    ``wait_subscribers`` it first waits (at most ``match_timeout_s``) until every
    topic has that many subscribers. Returns the achieved message rate next to
    the bag's.
    """
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock as ClockMsg

    from msg_utils.topics import message_class

    from .harness.ros_env import ros_context

    if not rate > 0:
        raise ConfigError(f"--rate must be > 0, got {rate}")
    rec = bags.read_raw(bag, None, recover=recover)
    msgs = [m for m in rec.messages if m.topic != CLOCK and m.topic in TOPIC_TYPES]
    if not msgs:
        raise BagError(f"bag {bag} has no messages to publish")
    with ros_context(domain_id) as ctx:
        node = Node("bag_player", context=ctx)
        try:
            # Reliable + keep-all: a subscriber that falls behind makes publish() wait (flow control)
            # instead of the writer's keep-last history overwriting what it has not acknowledged yet
            # (with keep-last 20, a loaded machine lost 32 of 500 joint states to a reliable subscriber).
            pubs = {t: node.create_publisher(message_class(TOPIC_TYPES[t]), t, _player_qos(t))
                    for t in {m.topic for m in msgs}}
            clock = node.create_publisher(ClockMsg, CLOCK, _player_qos(CLOCK))
            deadline = time.monotonic() + match_timeout_s
            while wait_subscribers and time.monotonic() < deadline and any(
                p.get_subscription_count() < wait_subscribers for p in (*pubs.values(), clock)
            ):
                time.sleep(0.01)
            t_bag0 = msgs[0].timestamp_ns
            wall0 = time.perf_counter()
            last_clock = -1
            cmsg = ClockMsg()
            lag_max = 0.0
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
            wall = time.perf_counter() - wall0
            from rclpy.duration import Duration

            for pub in (*pubs.values(), clock):  # reliable: let subscribers receive the tail
                pub.wait_for_all_acked(Duration(seconds=5))
        finally:
            node.destroy_node()
    span = (msgs[-1].timestamp_ns - t_bag0) * 1e-9
    return {
        "bag": str(bag),
        "messages": len(msgs),
        "bag_span_s": span,
        "bag_message_rate_hz": len(msgs) / span if span > 0 else None,
        "wall_s": wall,
        "published_rate_hz": len(msgs) / wall if wall > 0 else None,
        "rate_factor": rate,
        "max_lag_ms": lag_max * 1e3,
    }


# -------------------------------------------------------------------------------- CLI
def cmd_replay(args: argparse.Namespace) -> int:
    from .config import load_scenario_config
    from .scenarios.base import dumps

    if args.publish:
        result = publish_bag(args.bag, rate=args.rate, recover=args.recover, wait_subscribers=args.wait_subscribers)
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
        "  lipschitz-ctl replay bags/cut-bag --recover",
    )
    p.add_argument("bag", type=Path, help="bag directory (metadata.yaml + .mcap) or the .mcap file")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--publish", action="store_true", help="play the bag onto its topics with /clock")
    p.add_argument("--rate", type=float, default=1.0, help="--publish: pace factor (1 = as recorded)")
    p.add_argument("--wait-subscribers", type=int, default=0,
                   help="--publish: wait until every topic has this many subscribers")
    p.add_argument("--recover", action="store_true", help="use the complete chunks of a truncated bag")
    p.add_argument("--scenario", default=None, help="scenario (default: from the recorded joint names)")
    p.add_argument("--config", type=Path, default=None, help="scenario YAML (with --scenario)")
    p.add_argument("--method", choices=["adaptive", "ls", "gradient"], default="adaptive",
                   help="the estimator node's method the bag was recorded with (default adaptive)")
    p.set_defaults(func=cmd_replay)
