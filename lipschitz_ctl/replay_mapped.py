"""``lipschitz-ctl replay BAG --joints ... [--out DIR]``: the arm's estimator over any arm's recording.

The bag is read through a :class:`~lipschitz_ctl.bag_input.JointMap`
(:func:`~lipschitz_ctl.bag_input.read_mapped`), then the estimator and
observer the nodes run (the node adapters' ``step``, sample by sample) are fed
every joint state at its run time ``stamp - first stamp``. The estimation
step is the bag's median sample period (the scenario's control period is
replaced by it when they differ by more than 0.1 %).

Gaps. Across an interval up to ``MAX_GAP_PERIODS`` periods the estimator's
filters are integrated over it with the reported torque held (what they do
after missed samples live) and the observer predicts over it; across a longer
one the torque over the gap is unknown, so the estimator is restarted at the
sample after it (fresh filters and estimates, counted) and the observer
re-anchors on the measurement (its own rule, counted).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .bag_input import JointMap, MappedRecording, read_mapped
from .errors import ConfigError
from .estimates_output import EstimateTrace, summary, truth_by_stamp, write_all

SCENARIO = "megatorque"
#: Relative difference between the bag's median period and the scenario's control period that is tolerated.
PERIOD_TOLERANCE = 1e-3


def estimate(rec: MappedRecording, cfg: Mapping[str, Any], *, method: str = "adaptive",
             observer_params: Mapping[str, Any] | None = None) -> tuple[EstimateTrace, dict[str, Any]]:
    """Run the arm's estimator (``method``) and velocity observer over ``rec``; return the trace and how gaps went.

    Raises
    ------
    ConfigError
        Unknown ``method``.
    """
    from msg_utils.conversions import JointSample

    from .runtime.registry import get_runtime
    from .runtime.ticks import MAX_GAP_PERIODS

    setup = get_runtime(SCENARIO).setup(cfg)
    dt = setup.period
    op = observer_params or {}

    def new_estimator() -> Any:
        return setup.estimator(method)

    estimator = new_estimator()
    observer = setup.observer({"max_gap_periods": MAX_GAP_PERIODS,
                               "velocity_bandwidth": float(op.get("velocity_bandwidth", 60.0)),
                               "use_model": bool(op.get("use_model", True))})
    t = rec.t
    n = t.size
    E = np.empty((n, len(estimator.layout.labels)))
    O = np.empty((n, len(observer.layout.labels)))
    restarted = np.zeros(n, dtype=bool)
    cap = (MAX_GAP_PERIODS + 0.5) * dt
    integrated = 0
    names = rec.jmap.scenario_joints
    after_gap = set(rec.gaps.after)
    for k in range(n):
        tk = float(t[k])
        if k and tk - float(t[k - 1]) > cap:
            estimator = new_estimator()
            restarted[k] = True
        elif k in after_gap:
            integrated += 1
        sample = JointSample(names, rec.position[k], rec.velocity[k], rec.effort[k], float(rec.stamp[k]))
        E[k] = estimator.update(tk, dt, sample)
        O[k] = observer.update(tk, dt, sample)
    trace = EstimateTrace(t=t, stamp_ns=rec.stamp_ns, log_ns=rec.log_ns, labels=tuple(estimator.layout.labels), E=E,
                          observer_labels=tuple(observer.layout.labels), O=O, restarted=restarted)
    handling = {
        "integrated_across": integrated,
        "estimator_restarted": int(np.count_nonzero(restarted)),
        "observer_reanchored": int(getattr(observer, "resets", 0)),
        "rule": f"gaps up to {MAX_GAP_PERIODS} periods ({MAX_GAP_PERIODS * dt:.3g} s): integrated with the reported "
                "torque held; longer: estimator restarted after the gap, observer re-anchored on the measurement",
    }
    return trace, handling


def replay_mapped(
    bag: Path | str, jmap: JointMap, *, cfg: Mapping[str, Any] | None = None, method: str = "adaptive",
    recover: bool = False, gap_factor: float = 3.0, out: Path | None = None,
    observer_params: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Read ``bag`` through ``jmap``, estimate, and (with ``out``) write CSV / MCAP / figure; return the summary.

    Raises
    ------
    BagError, ConfigError
        See :func:`~lipschitz_ctl.bag_input.read_mapped`; an ``out`` whose bag directory exists.
    """
    from msg_utils.topics import GROUND_TRUTH

    from .config import load_scenario_config

    if out is not None and (Path(out) / "estimates").exists():
        raise ConfigError(f"--out {out}: {Path(out) / 'estimates'} exists already (bags are never overwritten)")
    t_start = time.perf_counter()
    cfg = copy.deepcopy(dict(cfg if cfg is not None else load_scenario_config(SCENARIO)))
    rec = read_mapped(bag, jmap, recover=recover, gap_factor=gap_factor, keep_topics=[GROUND_TRUTH])
    dt_cfg = float(cfg["drive"]["control_period"])
    dt = rec.gaps.median_period_s if rec.stamp.size > 1 else dt_cfg
    if not abs(dt - dt_cfg) <= PERIOD_TOLERANCE * dt_cfg:
        cfg["drive"] = {**cfg["drive"], "control_period": dt}
    else:
        dt = dt_cfg
    trace, handling = estimate(rec, cfg, method=method, observer_params=observer_params)
    if GROUND_TRUTH in rec.messages:
        trace.truth = truth_by_stamp(rec.messages[GROUND_TRUTH], rec.stamp) or None
    g = rec.gaps
    result: dict[str, Any] = {
        "bag": str(bag),
        "method": method,
        "samples": int(trace.t.size),
        "duration_s": float(trace.t[-1] - trace.t[0]) if trace.t.size else 0.0,
        "period_s": dt,
        "scenario_control_period_s": dt_cfg,
        "joints": dict(zip(jmap.scenario_joints, jmap.bag_joints)),
        "recorded_joints": list(rec.recorded_joints),
        "joint_states_topic": jmap.joint_states_topic,
        "torque_from": jmap.torque_from,
        "commands_topic": jmap.commands_topic,
        "command_joints": list(jmap.command_order) if jmap.torque_from == "commands" else None,
        "commands_used": rec.commands,
        "stamps_from": rec.stamps_from,
        "topic_counts": rec.topic_counts,
        "gaps": {"factor": g.factor, "median_period_s": g.median_period_s, "count": g.count,
                 "largest_s": g.largest_s, "first": [{"t_s": a, "length_s": b} for a, b in g.gaps], **handling},
        **summary(trace),
    }
    if out is not None:
        result["outputs"] = write_all(trace, Path(out), title=f"{Path(bag).name}: {method}")
    result["wall_s"] = time.perf_counter() - t_start
    return result


# ------------------------------------------------------------------------------ CLI
#: ``replay`` options that select this path (any of them given, or ``--out``).
MAPPING_OPTIONS = ("joints", "joint_map", "joint_states_topic", "commands_topic", "command_joints", "torque_from",
                   "out")


def wanted(args: Any) -> bool:
    """Whether the ``replay`` arguments ask for the mapped replay."""
    return any(getattr(args, k, None) is not None for k in MAPPING_OPTIONS)


def run_from_args(args: Any) -> dict[str, Any]:
    """``replay`` with mapping options / ``--out`` (``args`` of :func:`add_arguments` + replay's own)."""
    from .config import load_scenario_config
    from .runtime.registry import get_runtime

    if args.scenario not in (None, SCENARIO):
        raise ConfigError(f"--joints/--out replay the arm's estimator: --scenario must be {SCENARIO!r}, "
                          f"got {args.scenario!r}")
    cfg = load_scenario_config(SCENARIO, config_file=args.config)
    from .bag_input import joint_map

    jmap = joint_map(get_runtime(SCENARIO).joint_names, joints=args.joints, map_file=args.joint_map,
                     joint_states_topic=args.joint_states_topic, commands_topic=args.commands_topic,
                     command_joints=args.command_joints, torque_from=args.torque_from)
    return replay_mapped(args.bag, jmap, cfg=cfg, method=args.method, recover=args.recover,
                         gap_factor=args.gap_factor, out=args.out)


def add_arguments(p: Any) -> None:
    """The mapping options of ``lipschitz-ctl replay``."""
    g = p.add_argument_group("a bag this project did not write (any of these, or --out, selects it)")
    g.add_argument("--joints", default=None,
                   help="recorded joint names in the scenario's order, e.g. base_joint,elbow_joint")
    g.add_argument("--joint-map", type=Path, default=None, help="YAML joint/topic map (see lipschitz_ctl.bag_input)")
    g.add_argument("--joint-states-topic", default=None, help="sensor_msgs/JointState topic (default /joint_states)")
    g.add_argument("--commands-topic", default=None,
                   help="std_msgs/Float64MultiArray effort commands, e.g. /effort_controller/commands")
    g.add_argument("--command-joints", default=None,
                   help="recorded joint names in the command's element order (default: --joints)")
    g.add_argument("--torque-from", choices=["effort", "commands"], default=None,
                   help="applied torque: JointState.effort or the last command (default: commands if "
                   "--commands-topic, else effort)")
    g.add_argument("--gap-factor", type=float, default=3.0,
                   help="an interval longer than this x the median period is reported as a gap (default 3)")
    g.add_argument("--out", type=Path, default=None,
                   help="write DIR/estimates.csv, DIR/estimates/ (MCAP bag) and DIR/estimates.png")
