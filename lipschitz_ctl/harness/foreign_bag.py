"""A bag as a ros2_control robot records it, written with rosbags alone (not this project's writer).

The "hold-out" recording for the foreign-bag replay: the two-link Megatorque
arm (5.100) integrated by :class:`~lipschitz_ctl.models.megatorque_sim.ArmSimulator`
(resolver-quantized positions 2 pi / 156400, drive difference velocity), its
base driven by a PD + feed-forward tracking controller that knows nothing of
this project's controllers, its elbow by a torque schedule, so that the base
sees the time-varying inertia I(t) (5.103) and disturbance d(t) (5.104).

What the bag holds, as ``joint_state_broadcaster`` and ``forward_command_controller``
publish it:

* ``/joint_states`` (``sensor_msgs/JointState``): names ``joint_names``
  (default ``elbow_joint, base_joint``: not the controller's order), the header
  stamped with wall-clock-like times from ``epoch_ns``, ``effort`` = the torque
  applied over the period that ended at the sample (empty with
  ``effort_in_states=False``);
* ``/effort_controller/commands`` (``std_msgs/Float64MultiArray``): the command
  in the controller's joint order ``command_joints``, no layout labels, no
  stamp element, logged ``command_latency_s`` after the joint state it answers.

No labels, no ``/plant/ground_truth``: the truth is returned (and optionally
saved as ``.npz`` beside the bag) for the tests to judge against.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

JOINT_STATES_TOPIC = "/joint_states"
COMMANDS_TOPIC = "/effort_controller/commands"


@dataclass
class ForeignBagSpec:
    """What :func:`write_foreign_bag` records (defaults: the hold-out bag of issue 12)."""

    seconds: float = 20.0
    dt: float = 0.002
    joint_names: tuple[str, ...] = ("elbow_joint", "base_joint")  # order in /joint_states
    command_joints: tuple[str, ...] = ("base_joint", "elbow_joint")  # the controller's order
    elbow_torques: tuple[float, ...] = (4.0, 3.0)  # N m
    elbow_switch_times: tuple[float, ...] = (10.0,)  # s
    amplitude: float = 0.5  # q_d1 = amplitude sin(omega t)
    omega: float = math.pi
    kp: float = 1225.0  # 1/s^2 (35^2)
    kd: float = 70.0  # 1/s
    inertia_nominal: float = 3.4  # kg m^2 the PD is scaled with
    epoch_ns: int = 1_766_000_000_250_000_000  # first header stamp [ns]
    command_latency_s: float = 0.0003
    effort_in_states: bool = True
    #: Sample indices not recorded (a gap in /joint_states and /commands).
    drop_samples: Sequence[int] = field(default_factory=tuple)
    #: Sample index -> ns added to its header stamp (to write a bag with stamps out of order).
    stamp_shift_ns: Mapping[int, int] = field(default_factory=dict)


@dataclass
class ForeignBagTruth:
    """What the simulation knew, per recorded joint-state sample (arrays of N)."""

    t: FloatArray  # run time [s] = stamp - first stamp
    stamp: FloatArray  # header stamp [s]
    q: FloatArray  # (N, 2) true [q1, q2]
    qd: FloatArray  # (N, 2)
    q_meas: FloatArray  # (N, 2) quantized, [base, elbow]
    qd_meas: FloatArray  # (N, 2) drive velocity
    tau: FloatArray  # (N, 2) torque applied over the period ending at the sample
    I: FloatArray  # (5.103)
    d: FloatArray  # (5.104)

    def save(self, path: Path | str) -> None:
        np.savez(path, **{k: getattr(self, k) for k in ("t", "stamp", "q", "qd", "q_meas", "qd_meas", "tau", "I", "d")})


def _elbow(spec: ForeignBagSpec, t: float) -> float:
    k = sum(1 for s in spec.elbow_switch_times if t >= s)
    return float(spec.elbow_torques[min(k, len(spec.elbow_torques) - 1)])


def write_foreign_bag(path: Path | str, spec: ForeignBagSpec | None = None) -> ForeignBagTruth:
    """Simulate the arm and write the bag at ``path`` (a new directory) with rosbags' writer.

    Returns the truth of every recorded joint-state sample.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from ..models.megatorque import MegatorqueParams
    from ..models.megatorque_sim import ArmSimulator

    spec = spec or ForeignBagSpec()
    params = MegatorqueParams()
    sim = ArmSimulator(params, [0.0, 0.0, 0.0, 0.0])
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    JointState, Header = T["sensor_msgs/msg/JointState"], T["std_msgs/msg/Header"]
    Time = T["builtin_interfaces/msg/Time"]
    Array, Layout = T["std_msgs/msg/Float64MultiArray"], T["std_msgs/msg/MultiArrayLayout"]
    js_type, arr_type = "sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray"
    idx = {"base_joint": 0, "elbow_joint": 1}
    order_states = [idx[n] for n in spec.joint_names]
    order_cmd = [idx[n] for n in spec.command_joints]
    n = round(spec.seconds / spec.dt)
    drop = set(int(i) for i in spec.drop_samples)
    rows: dict[str, list[Any]] = {k: [] for k in ("t", "stamp", "q", "qd", "q_meas", "qd_meas", "tau", "I", "d")}
    tau_prev = np.zeros(2)
    epoch_ns = int(spec.epoch_ns)
    with Writer(Path(path), version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        c_js = writer.add_connection(JOINT_STATES_TOPIC, js_type, typestore=store)
        c_cmd = writer.add_connection(COMMANDS_TOPIC, arr_type, typestore=store)
        for k in range(n):
            t = k * spec.dt
            q_m, v_m = sim.measure()
            truth = sim.truth()
            stamp_ns = epoch_ns + round(t * 1e9)
            # the foreign controller: PD + feed-forward on the measured base, elbow schedule
            qd = spec.amplitude * math.sin(spec.omega * t)
            vd = spec.amplitude * spec.omega * math.cos(spec.omega * t)
            ad = -spec.amplitude * spec.omega**2 * math.sin(spec.omega * t)
            tau1 = spec.inertia_nominal * (ad - spec.kp * (q_m[0] - qd) - spec.kd * (v_m[0] - vd))
            tau = np.array([tau1, _elbow(spec, t)])
            if k not in drop:
                hdr_ns = stamp_ns + int(spec.stamp_shift_ns.get(k, 0))
                msg = JointState(
                    header=Header(stamp=Time(sec=hdr_ns // 1_000_000_000, nanosec=hdr_ns % 1_000_000_000),
                                  frame_id=""),
                    name=list(spec.joint_names),
                    position=np.array([q_m[i] for i in order_states]),
                    velocity=np.array([v_m[i] for i in order_states]),
                    effort=np.array([tau_prev[i] for i in order_states]) if spec.effort_in_states
                    else np.zeros(0),
                )
                writer.write(c_js, stamp_ns, store.serialize_cdr(msg, js_type))
                cmd = Array(layout=Layout(dim=[], data_offset=0), data=np.array([tau[i] for i in order_cmd]))
                writer.write(c_cmd, stamp_ns + round(spec.command_latency_s * 1e9), store.serialize_cdr(cmd, arr_type))
                rows["t"].append(t)
                rows["stamp"].append(hdr_ns)
                rows["q"].append(truth["q"])
                rows["qd"].append(truth["qd"])
                rows["q_meas"].append(q_m)
                rows["qd_meas"].append(v_m)
                rows["tau"].append(tau_prev.copy())
                rows["I"].append(truth["I"])  # (5.103)
                rows["d"].append(truth["d"])  # (5.104) with the elbow torque of the period just ended
            sim.step(tau, spec.dt)
            tau_prev = sim.truth()["tau_applied"]
    ns = np.asarray(rows.pop("stamp"), dtype=np.int64)
    arr = {k: np.asarray(v, dtype=float) for k, v in rows.items()}
    arr["t"] = (ns - ns[0]).astype(np.float64) * 1e-9  # exact to the ns, as the replay computes it
    arr["stamp"] = ns.astype(np.float64) * 1e-9
    return ForeignBagTruth(**arr)
