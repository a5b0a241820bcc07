"""``lipschitz-ctl bag info BAG``: what ``ros2 bag info`` shows, plus the gaps of every topic.

``ros2 bag info`` is not available from PyPI; this reads any rosbag2 MCAP bag
(written by this project, by ``ros2 bag record`` or by rosbags) with rosbags,
or, with ``--recover``, the complete chunks of a truncated one with mcap.

Per topic: message type, count, first and last receive (log) time, the mean
rate ``(count - 1) / (last - first)``, the median period and the gaps: the
intervals between successive messages longer than ``gap_factor`` × the
median period (count, the largest, and the first few with their start).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError

#: Gaps listed per topic (all are counted).
GAPS_LISTED = 10


def topic_timing(stamps_ns: Sequence[int] | np.ndarray, *, gap_factor: float = 3.0) -> dict[str, Any]:
    """Count, span, rate, median period and gaps of one topic's receive times [ns].

    Parameters
    ----------
    stamps_ns
        Receive (log) times of the topic's messages in bag order.
    gap_factor
        An interval longer than ``gap_factor`` × the median period is a gap (> 1).

    Returns
    -------
    dict
        ``count``, ``first_s``, ``last_s``, ``span_s``, ``rate_hz`` (None below 2
        messages), ``median_period_s``, ``gaps`` (count), ``largest_gap_s``,
        ``gap_list`` (up to 10 ``{"start_s", "length_s"}``), ``non_monotonic``
        (intervals < 0).

    Raises
    ------
    ConfigError
        If ``gap_factor`` is not a finite number > 1.
    """
    if not (np.isfinite(gap_factor) and gap_factor > 1.0):
        raise ConfigError(f"--gap-factor must be a finite number > 1, got {gap_factor}")
    t = np.asarray(stamps_ns, dtype=np.int64)
    out: dict[str, Any] = {"count": int(t.size)}
    if t.size == 0:
        return out
    out.update(first_s=int(t[0]) * 1e-9, last_s=int(t[-1]) * 1e-9, span_s=int(t[-1] - t[0]) * 1e-9)
    if t.size < 2:
        out.update(rate_hz=None, median_period_s=None, gaps=0, largest_gap_s=None, gap_list=[], non_monotonic=0)
        return out
    dt = np.diff(t).astype(float) * 1e-9
    span = out["span_s"]
    median = float(np.median(dt))
    gap_idx = np.flatnonzero(dt > gap_factor * median) if median > 0 else np.zeros(0, dtype=np.intp)
    out.update(
        rate_hz=(t.size - 1) / span if span > 0 else None,
        median_period_s=median,
        gaps=int(gap_idx.size),
        largest_gap_s=float(dt[gap_idx].max()) if gap_idx.size else None,
        gap_list=[{"start_s": int(t[i]) * 1e-9, "length_s": float(dt[i])} for i in gap_idx[:GAPS_LISTED]],
        non_monotonic=int(np.count_nonzero(dt < 0)),
    )
    return out


def bag_info(bag: Path | str, *, recover: bool = False, gap_factor: float = 3.0) -> dict[str, Any]:
    """Topics, types, counts, rates, gaps and time span of a rosbag2 MCAP bag.

    Parameters
    ----------
    bag
        Bag directory (``metadata.yaml`` + ``.mcap``) or the ``.mcap`` file.
    recover
        Read the complete chunks of a truncated or corrupted bag (mcap's
        non-seeking reader) instead of failing.
    gap_factor
        See :func:`topic_timing`.

    Returns
    -------
    dict
        ``bag``, ``complete``, ``recovery_error``, ``messages``, ``start_s``,
        ``end_s``, ``duration_s`` and ``topics`` (topic -> ``type`` +
        :func:`topic_timing`), topics sorted by name.

    Raises
    ------
    BagError
        Missing bag, or unreadable without ``recover``.
    ConfigError
        Bad ``gap_factor``.
    """
    from msg_utils import bags

    topic_timing([], gap_factor=gap_factor)  # validate before reading
    rec = bags.read_raw(bag, None, recover=recover)
    types: dict[str, str] = {}
    stamps: dict[str, list[int]] = {}
    for m in rec.messages:
        types.setdefault(m.topic, m.msgtype)
        stamps.setdefault(m.topic, []).append(m.timestamp_ns)
    for topic, count in rec.bag_counts.items():  # topics registered without messages
        if count == 0:
            stamps.setdefault(topic, [])
    if rec.bag_counts:
        types.update(_connection_types(bag))
    topics = {topic: {"type": types.get(topic, ""), **topic_timing(stamps[topic], gap_factor=gap_factor)}
              for topic in sorted(stamps)}
    all_ns = [m.timestamp_ns for m in rec.messages]
    out: dict[str, Any] = {
        "bag": str(bag),
        "complete": rec.complete,
        "recovery_error": rec.error or None,
        "messages": len(all_ns),
        "start_s": min(all_ns) * 1e-9 if all_ns else None,
        "end_s": max(all_ns) * 1e-9 if all_ns else None,
        "duration_s": (max(all_ns) - min(all_ns)) * 1e-9 if all_ns else 0.0,
        "gap_factor": gap_factor,
        "topics": topics,
    }
    return out


def _connection_types(bag: Path | str) -> dict[str, str]:
    """topic -> message type of every connection of an intact bag (also those without messages)."""
    from rosbags.highlevel import AnyReader

    from msg_utils.bags import typestore

    p = Path(bag)
    with AnyReader([p.parent if p.is_file() else p], default_typestore=typestore()) as reader:  # type: ignore[arg-type]
        return {c.topic: c.msgtype for c in reader.connections}


def _fmt_s(v: Any) -> str:
    return "-" if v is None else f"{v:.6f}"


def cmd_bag_info(args: argparse.Namespace) -> int:
    from .scenarios.base import dumps

    info = bag_info(args.bag, recover=args.recover, gap_factor=args.gap_factor)
    if args.json:
        print(dumps(info))
        return 0
    state = "complete" if info["complete"] else f"RECOVERED ({info['recovery_error']})"
    lines = [f"bag:       {info['bag']} ({state})", f"messages:  {info['messages']}",
             f"start:     {_fmt_s(info['start_s'])} s", f"end:       {_fmt_s(info['end_s'])} s",
             f"duration:  {info['duration_s']:.6f} s",
             f"topics (first/last: s from the start; gap: interval > {info['gap_factor']:g} x median period):"]
    t0 = info["start_s"] or 0.0
    for topic, t in info["topics"].items():
        rate = t.get("rate_hz")
        first, last = (None if t.get(k) is None else t[k] - t0 for k in ("first_s", "last_s"))
        lines.append(f"  {topic} | {t['type']} | count {t['count']} | rate "
                     f"{'-' if rate is None else f'{rate:.3f}'} Hz | first {_fmt_s(first)} | last {_fmt_s(last)} | "
                     f"gaps {t.get('gaps', 0)} (largest {_fmt_s(t.get('largest_gap_s'))} s)")
    print("\n".join(lines))
    return 0


def add_command(subparsers: Any) -> None:
    """Add ``bag`` (with ``bag info``) to the ``lipschitz-ctl`` subcommands."""
    p = subparsers.add_parser("bag", help="inspect a rosbag2 MCAP bag (ros2 bag info)",
                              formatter_class=argparse.RawDescriptionHelpFormatter,
                              epilog="example:\n  lipschitz-ctl bag info bags/run --json")
    sub = p.add_subparsers(dest="bag_command", required=True, metavar="BAG_COMMAND")
    q = sub.add_parser(
        "info", help="topics, types, counts, rates, gaps, time span",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  lipschitz-ctl bag info bags/run\n  lipschitz-ctl bag info bags/run --json --gap-factor 5\n"
        "  lipschitz-ctl bag info bags/cut-bag --recover",
    )
    q.add_argument("bag", type=Path, help="bag directory (metadata.yaml + .mcap) or the .mcap file")
    q.add_argument("--json", action="store_true", help="print as JSON")
    q.add_argument("--recover", action="store_true", help="read the complete chunks of a truncated bag")
    q.add_argument("--gap-factor", type=float, default=3.0,
                   help="an interval longer than this x the topic's median period is a gap (default 3)")
    q.set_defaults(func=cmd_bag_info)
