"""The estimator's output over a replayed bag as data: CSV, an MCAP bag, PNG figures, summary statistics.

``DIR/estimates.csv``: one row per joint-state sample; the first columns are
``t [s]``, ``I_hat [kg m^2]``, ``d_hat [N m]``, ``fv_hat [N m s/rad]``,
``fc_hat [N m]`` (the current estimate theta^*_hat(t) of (5.80) / (5.59)), then
the original ``stamp [s]``, the remaining estimator outputs, the observer state,
whether the estimator was restarted at the sample, and the ground truth when
the bag holds it.

``DIR/estimates/`` (rosbag2 bag, ``estimates.mcap`` + ``metadata.yaml``,
written with :class:`msg_utils.bags.BagWriter`): ``/estimator/estimate`` and
``/observer/state`` as the nodes publish them (labelled
``Float64MultiArray`` + ``stamp`` element), each stamped with the ORIGINAL
sample time and logged at the joint state's original receive time, so the
bag overlays the input bag in Foxglove.

``DIR/estimates.png``: Î, d̂, f̂_v, f̂_c over time (with the truth when present).
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Units of the arm estimate's labels (ARM_ESTIMATE_LABELS) and of the observer state.
UNITS = {
    "I0": "kg m^2", "I1": "kg m^2/s", "d0": "N m", "d1": "N m/s", "fv": "N m s/rad", "fc": "N m",
    "I_hat": "kg m^2", "d_hat": "N m", "fv_hat": "N m s/rad", "fc_hat": "N m",
    "Idot_hat": "kg m^2/s", "ddot_hat": "N m/s", "fvdot_hat": "N m/rad", "fcdot_hat": "N m/s",
    "t0": "s", "reset": "-", "q_hat[0]": "rad", "q_hat[1]": "rad", "qd_hat[0]": "rad/s", "qd_hat[1]": "rad/s",
    "I": "kg m^2", "d": "N m",
}
#: The leading estimate columns, in this order.
LEAD = ("I_hat", "d_hat", "fv_hat", "fc_hat")
#: Samples before this run time are left out of the summary statistics and errors (start-up transient).
SETTLE_S = 2.0


@dataclass
class EstimateTrace:
    """Estimator and observer output per joint-state sample."""

    t: FloatArray  # (N,) run time [s]
    stamp_ns: NDArray[np.int64]  # (N,) original stamp [ns]
    log_ns: NDArray[np.int64]  # (N,) original receive time
    labels: tuple[str, ...]  # estimate labels
    E: FloatArray  # (N, len(labels))
    observer_labels: tuple[str, ...]
    O: FloatArray  # (N, len(observer_labels))
    restarted: NDArray[np.bool_]  # (N,) estimator restarted at this sample
    truth: dict[str, FloatArray] | None = None  # label -> (N,) (NaN where no truth sample)

    @property
    def stamp(self) -> FloatArray:
        return self.stamp_ns.astype(np.float64) * 1e-9

    def column(self, label: str) -> FloatArray:
        return np.asarray(self.E[:, self.labels.index(label)], dtype=float)


def _head(label: str) -> str:
    return f"{label} [{UNITS.get(label, '-')}]"


def csv_columns(trace: EstimateTrace) -> tuple[list[str], FloatArray]:
    """Header and (N, columns) values of ``estimates.csv``."""
    rest = [lab for lab in trace.labels if lab not in LEAD]
    heads = ["t [s]", *(_head(lab) for lab in LEAD), "stamp [s]", *(_head(lab) for lab in rest),
             *(_head(lab) for lab in trace.observer_labels), "estimator_restart [-]"]
    cols = [trace.t, *(trace.column(lab) for lab in LEAD), trace.stamp_ns * 1e-9,
            *(trace.column(lab) for lab in rest),
            *(trace.O[:, i] for i in range(trace.O.shape[1])), trace.restarted.astype(float)]
    for key, values in (trace.truth or {}).items():
        heads.append(f"{key}_true [{UNITS.get(key, '-')}]")
        cols.append(values)
    return heads, np.column_stack(cols)


def write_csv(trace: EstimateTrace, path: Path) -> Path:
    """``estimates.csv`` (see the module docstring); full float precision (``repr``)."""
    heads, values = csv_columns(trace)
    col = heads.index("stamp [s]")
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(heads)
        for row, ns in zip(values, trace.stamp_ns.tolist()):
            cells = [repr(float(v)) for v in row]
            cells[col] = f"{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}"  # the stamp exactly, to the ns
            w.writerow(cells)
    return path


def write_mcap(trace: EstimateTrace, bag_dir: Path) -> Path:
    """The estimates as a rosbag2 MCAP bag at ``bag_dir`` (a new directory); returns the ``.mcap`` path."""
    from rclpy.serialization import serialize_message

    from msg_utils.bags import BagWriter
    from msg_utils.conversions import make_array
    from msg_utils.qos import topic_qos
    from msg_utils.topics import ARRAY_TYPE, ESTIMATE, OBSERVER_STATE

    topics = {ESTIMATE: (ARRAY_TYPE, topic_qos(ESTIMATE, "realtime")),
              OBSERVER_STATE: (ARRAY_TYPE, topic_qos(OBSERVER_STATE, "realtime"))}
    with BagWriter(bag_dir, topics) as writer:
        for k in range(trace.t.size):
            ns, stamp = int(trace.log_ns[k]), float(trace.stamp[k])
            writer.write(ESTIMATE, ns, serialize_message(make_array(trace.labels, trace.E[k], stamp)))
            writer.write(OBSERVER_STATE, ns, serialize_message(make_array(trace.observer_labels, trace.O[k], stamp)))
    return bag_dir / f"{bag_dir.name}.mcap"


def write_figure(trace: EstimateTrace, path: Path, *, title: str = "") -> Path:
    """Î, d̂, f̂_v, f̂_c over run time in four panels (truth dashed when present), PNG."""
    from .scenarios.plotting import plt

    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    truth = trace.truth or {}
    for ax, lab, key in zip(axes, LEAD, ("I", "d", "fv", "fc")):
        ax.plot(trace.t, trace.column(lab), lw=0.8, label=f"{lab} (estimate)")
        if key in truth:
            ax.plot(trace.t, truth[key], "--", lw=0.8, label=f"{key} (truth)")
        ax.set_ylabel(_head(lab))
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _stats(x: FloatArray) -> dict[str, float | None]:
    if x.size == 0:
        return {"mean": None, "std": None, "min": None, "max": None}
    return {"mean": float(np.mean(x)), "std": float(np.std(x)), "min": float(np.min(x)), "max": float(np.max(x))}


def summary(trace: EstimateTrace, *, settle_s: float = SETTLE_S) -> dict[str, Any]:
    """Statistics of Î, d̂, f̂_v, f̂_c over ``t >= settle_s`` and, with truth, the errors vs truth.

    ``vs_truth``: per truth quantity the RMS and largest error of the estimate,
    the truth's standard deviation and the correlation of estimate and truth.
    """
    m = trace.t >= settle_s
    out: dict[str, Any] = {"settle_s": settle_s, "samples_in_statistics": int(np.count_nonzero(m)),
                           "all_finite": bool(np.all(np.isfinite(trace.E)) and np.all(np.isfinite(trace.O))),
                           "statistics": {lab: _stats(trace.column(lab)[m]) for lab in LEAD}}
    if trace.truth:
        errs: dict[str, Any] = {}
        for key, lab in (("I", "I_hat"), ("d", "d_hat"), ("fv", "fv_hat"), ("fc", "fc_hat")):
            if key not in trace.truth:
                continue
            truth = trace.truth[key]
            ok = m & np.isfinite(truth)
            if not np.any(ok):
                continue
            e = trace.column(lab)[ok] - truth[ok]
            std = float(np.std(truth[ok]))
            errs[lab] = {
                "samples": int(np.count_nonzero(ok)),
                "rms_error": float(np.sqrt(np.mean(e**2))),
                "max_abs_error": float(np.max(np.abs(e))),
                "truth_std": std,
                "correlation": float(np.corrcoef(trace.column(lab)[ok], truth[ok])[0, 1]) if std > 0 else None,
            }
        out["vs_truth"] = errs
    return out


def truth_by_stamp(messages: Sequence[Any], stamps: FloatArray,
                   keys: Sequence[str] = ("I", "d")) -> dict[str, FloatArray]:
    """A recorded labelled ground truth (this project's ``/plant/ground_truth``) at the given stamps (NaN if absent)."""
    from msg_utils.batch_decode import decode_arrays
    from msg_utils.errors import MalformedMessageError

    try:
        batch = decode_arrays([m.data for m in messages])
    except MalformedMessageError:
        return {}
    index = {float(s): i for i, s in enumerate(batch.stamp)}
    rows = np.array([index.get(float(s), -1) for s in stamps])
    out: dict[str, FloatArray] = {}
    for key in keys:
        if key not in batch.labels:
            continue
        col = batch.values[:, batch.labels.index(key)]
        v = np.full(stamps.size, np.nan)
        v[rows >= 0] = col[rows[rows >= 0]]
        out[key] = v
    return out


def write_all(trace: EstimateTrace, out_dir: Path, *, title: str = "") -> dict[str, str]:
    """CSV, MCAP bag and figure into ``out_dir`` (created; the bag directory must not exist yet)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths: Mapping[str, Path] = {
        "csv": write_csv(trace, out_dir / "estimates.csv"),
        "mcap": write_mcap(trace, out_dir / "estimates"),
        "figure": write_figure(trace, out_dir / "estimates.png", title=title),
    }
    return {k: str(v) for k, v in paths.items()}
