"""Replay of a bag this project did not write (issue 12): a hold-out recording as a ros2_control robot makes it.

The bag (:mod:`lipschitz_ctl.harness.foreign_bag`) is written with rosbags alone: 20 s at 500 Hz,
joints ``elbow_joint, base_joint`` (not the scenario's names, not its order), resolver-quantized
positions, efforts as unlabelled ``Float64MultiArray`` on ``/effort_controller/commands`` without a
stamp element, the arm (5.100) simulated with the elbow producing the base-link disturbance d(t)
(5.104). The truth comes from the generator, never from the bag.

Judged against independent computations:

* the CSV's estimates equal the library's ``BaseLinkIdentifier.run`` called on the generator's
  in-memory samples (no bag, no mapping): the bag path loses nothing and reorders correctly;
* d-hat tracks d(t) within the bounds the library's own Sec. 5.2.3 test sets for the same estimator
  (test_base_link_identification.py: gradient RMS error < 0.35 std(d), LS < std(d), i.e. better than
  the constant predictor), and with the correlation an error uncorrelated with d would give at those
  bounds: 1 / sqrt(1 + 0.35^2) = 0.944 (gradient), 1 / sqrt(2) = 0.707 (LS).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from lipschitz_ctl.bag_input import joint_map, read_mapped
from lipschitz_ctl.cli import main
from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.errors import BagError, ConfigError
from lipschitz_ctl.harness.foreign_bag import COMMANDS_TOPIC, ForeignBagSpec, write_foreign_bag
from lipschitz_ctl.replay_mapped import replay_mapped

SCEN = ("base", "elbow")
JOINTS = "base_joint,elbow_joint"
HEADER = ["t [s]", "I_hat [kg m^2]", "d_hat [N m]", "fv_hat [N m s/rad]", "fc_hat [N m]"]


@pytest.fixture(scope="module")
def holdout(tmp_path_factory):
    bag = tmp_path_factory.mktemp("holdout") / "arm_bag"
    return bag, write_foreign_bag(bag)


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open() as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def tracking(d_hat: np.ndarray, d: np.ndarray, t: np.ndarray) -> tuple[float, float, float]:
    m = t >= 2.0
    e = d_hat[m] - d[m]
    return float(np.sqrt(np.mean(e**2))), float(np.std(d[m])), float(np.corrcoef(d_hat[m], d[m])[0, 1])


def test_holdout_bag_gradient_cli_writes_csv_mcap_figure_and_tracks_d(holdout, tmp_path, capsys):
    from lipschitz_ctl.estimation.base_link_identification import BaseLinkIdentifier
    from msg_utils import bags
    from msg_utils.batch_decode import decode_arrays

    bag, truth = holdout
    out = tmp_path / "out"
    assert main(["replay", str(bag), "--method", "gradient", "--joints", JOINTS, "--commands-topic", COMMANDS_TOPIC,
                 "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["samples"] == truth.t.size == 10000
    assert summary["recorded_joints"] == ["elbow_joint", "base_joint"] and summary["torque_from"] == "commands"
    assert summary["commands_used"] == 10000 and summary["gaps"]["count"] == 0 and summary["all_finite"]
    head, data = read_csv(out / "estimates.csv")
    assert head[:5] == HEADER
    assert data.shape[0] == truth.t.size and np.all(np.isfinite(data))
    assert np.array_equal(data[:, 0], truth.t)
    # independent: the library on the generator's own samples (base column, torque applied before each sample)
    cfg = load_scenario_config("megatorque")
    lib = BaseLinkIdentifier.from_config(cfg, algorithm="gradient").run(truth.t, truth.q_meas[:, 0],
                                                                        truth.qd_meas[:, 0], command_torque(truth))
    assert np.allclose(data[:, 1:5], lib.theta_star, rtol=1e-12, atol=1e-9)
    rms, std, corr = tracking(data[:, 2], truth.d, truth.t)
    assert rms < 0.35 * std  # measured 4.78 vs std 20.7
    assert corr > 1.0 / math.sqrt(1.0 + 0.35**2)  # measured 0.973
    assert summary["statistics"]["d_hat"]["std"] == pytest.approx(float(np.std(data[truth.t >= 2.0, 2])))
    # the MCAP bag: every estimate and observer state, at the original receive times and stamps
    rec = bags.read_raw(out / "estimates")
    assert rec.bag_counts == {"/estimator/estimate": 10000, "/observer/state": 10000}
    est = [m for m in rec.messages if m.topic == "/estimator/estimate"]
    src = [m for m in bags.read_raw(bag, ["/joint_states"]).messages]
    assert [m.timestamp_ns for m in est] == [m.timestamp_ns for m in src]
    batch = decode_arrays([m.data for m in est])
    assert np.array_equal(batch.stamp, truth.stamp) and batch.labels[6:10] == ("I_hat", "d_hat", "fv_hat", "fc_hat")
    assert np.array_equal(batch.values[:, 7], data[:, 2])
    png = (out / "estimates.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def command_torque(truth) -> np.ndarray:
    """The base command of sample k-1 (what forward_command_controller was sent), from the generator's truth.

    ``truth.tau`` is what the drive applied (saturated at 240 N m); the unsaturated command is re-derived
    from the generator's PD law on the same measured samples.
    """
    spec = ForeignBagSpec()
    a, w, t = spec.amplitude, spec.omega, truth.t
    u = spec.inertia_nominal * (-a * w**2 * np.sin(w * t) - spec.kp * (truth.q_meas[:, 0] - a * np.sin(w * t))
                                - spec.kd * (truth.qd_meas[:, 0] - a * w * np.cos(w * t)))
    return np.concatenate([[0.0], u[:-1]])


def test_holdout_bag_ls_from_effort_tracks_d(holdout, tmp_path):
    bag, truth = holdout
    res = replay_mapped(bag, joint_map(SCEN, joints=JOINTS), method="ls", out=tmp_path / "ls")
    assert res["torque_from"] == "effort" and res["samples"] == 10000 and res["all_finite"]
    _, data = read_csv(tmp_path / "ls" / "estimates.csv")
    rms, std, corr = tracking(data[:, 2], truth.d, truth.t)
    assert rms < std  # measured 12.4 vs 20.7
    assert corr > 1.0 / math.sqrt(2.0)  # measured 0.81


def test_effort_and_command_torque_differ_only_where_the_drive_saturated(holdout):
    bag, truth = holdout
    eff = read_mapped(bag, joint_map(SCEN, joints=JOINTS))
    cmd = read_mapped(bag, joint_map(SCEN, joints=JOINTS, commands_topic=COMMANDS_TOPIC))
    assert np.array_equal(eff.effort, truth.tau)  # JointState.effort, reordered to (base, elbow)
    sat = np.abs(cmd.effort[:, 0]) > 240.0
    assert 0 < np.count_nonzero(sat) < 100  # the start-up transient only
    assert np.array_equal(cmd.effort[~sat], eff.effort[~sat])
    assert np.array_equal(eff.effort[sat, 0], np.sign(cmd.effort[sat, 0]) * 240.0)
    assert np.array_equal(eff.position, truth.q_meas) and np.array_equal(eff.velocity, truth.qd_meas)


def test_yaml_joint_map_equals_the_options(holdout, tmp_path):
    bag, _ = holdout
    f = tmp_path / "map.yaml"
    f.write_text("joints: {base: base_joint, elbow: elbow_joint}\ncommands_topic: /effort_controller/commands\n"
                 "command_joints: [base_joint, elbow_joint]\ntorque_from: commands\n")
    a = read_mapped(bag, joint_map(SCEN, map_file=f))
    b = read_mapped(bag, joint_map(SCEN, joints=JOINTS, commands_topic=COMMANDS_TOPIC))
    names = ("base_joint", "elbow_joint")
    assert (a.jmap.bag_joints, a.jmap.command_order, a.jmap.torque_from) == (names, names, "commands")
    assert (b.jmap.bag_joints, b.jmap.command_order, b.jmap.torque_from) == (names, names, "commands")
    assert np.array_equal(a.effort, b.effort)
    f.write_text("joints: [base_joint, elbow_joint]\nwrist: x\n")
    with pytest.raises(ConfigError, match=r"unknown keys \['wrist'\]"):
        joint_map(SCEN, map_file=f)


@pytest.mark.parametrize(("options", "error", "match"), [
    (dict(joints="base_joint,wrist_joint"), BagError,
     r"joint\(s\) \['wrist_joint'\] \(--joints\) not in /joint_states, which records \['elbow_joint', 'base_joint'\]"),
    (dict(joints="base_joint"), ConfigError, r"--joints names 1 joints \['base_joint'\]; the scenario has 2"),
    (dict(joints=JOINTS, joint_states_topic="/robot/joint_states"), BagError,
     r"no messages on /robot/joint_states \(--joint-states-topic\); its topics: .*'/joint_states'"),
    (dict(joints=JOINTS, commands_topic="/forward_effort_controller/commands"), BagError,
     r"no messages on /forward_effort_controller/commands \(--commands-topic\)"),
    (dict(joints=JOINTS, commands_topic=COMMANDS_TOPIC, command_joints="base_joint,elbow_joint,wrist_joint"), BagError,
     r"command 0 on /effort_controller/commands has 2 values, expected 3 for the command joints"),
    (dict(joints=JOINTS, torque_from="commands"), ConfigError, r"--torque-from commands needs --commands-topic"),
    (dict(joints=JOINTS, joint_states_topic=COMMANDS_TOPIC), BagError,
     r"/effort_controller/commands \(--joint-states-topic\) is std_msgs/msg/Float64MultiArray, expected "
     r"sensor_msgs/msg/JointState"),
])
def test_inconsistent_mapping_is_a_one_line_error(tmp_path, options, error, match):
    bag = tmp_path / "short"
    write_foreign_bag(bag, ForeignBagSpec(seconds=0.1))
    with pytest.raises(error, match=match):
        read_mapped(bag, joint_map(SCEN, **options))


def test_cli_error_is_one_line(tmp_path, capsys):
    bag = tmp_path / "short"
    write_foreign_bag(bag, ForeignBagSpec(seconds=0.1))
    assert main(["replay", str(bag), "--joints", "base,elbow", "--method", "ls"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "['base', 'elbow']" in err and "Traceback" not in err


def test_no_effort_in_states_and_non_monotonic_stamps(tmp_path):
    bag = tmp_path / "noeffort"
    write_foreign_bag(bag, ForeignBagSpec(seconds=0.1, effort_in_states=False))
    with pytest.raises(BagError, match=r"carries no effort; take the torque from the commands"):
        read_mapped(bag, joint_map(SCEN, joints=JOINTS))
    assert read_mapped(bag, joint_map(SCEN, joints=JOINTS, commands_topic=COMMANDS_TOPIC)).commands == 50
    back = tmp_path / "backwards"
    write_foreign_bag(back, ForeignBagSpec(seconds=0.1, stamp_shift_ns={30: -5_000_000}))
    with pytest.raises(BagError, match=r"header stamps do not increase at message 30: .* s after .* s \(1 such\)"):
        read_mapped(back, joint_map(SCEN, joints=JOINTS))


def test_gaps_are_reported_and_handled(tmp_path):
    bag = tmp_path / "gappy"
    drop = [*range(500, 510), *range(700, 800)]  # 22 ms (integrated) and 202 ms (restart)
    truth = write_foreign_bag(bag, ForeignBagSpec(seconds=2.0, drop_samples=drop))
    res = replay_mapped(bag, joint_map(SCEN, joints=JOINTS), method="gradient", out=tmp_path / "o")
    g = res["gaps"]
    assert res["samples"] == 1000 - 110 == truth.t.size
    assert g["count"] == 2 and g["largest_s"] == pytest.approx(0.202, rel=1e-9)
    assert [x["length_s"] for x in g["first"]] == [pytest.approx(0.022, rel=1e-9), pytest.approx(0.202, rel=1e-9)]
    assert g["integrated_across"] == 1 and g["estimator_restarted"] == 1 and g["observer_reanchored"] == 1
    head, data = read_csv(tmp_path / "o" / "estimates.csv")
    restart = data[:, head.index("estimator_restart [-]")]
    assert np.flatnonzero(restart).tolist() == [700 - 10] and np.all(np.isfinite(data))
