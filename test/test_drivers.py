"""Drivers: lifecycle, the simulated Megatorque (quantization, saturation, latching velocity trip),
the generic simulated model driver (flexible link), bag replay, and the arm's velocity observer."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from scipy.integrate import solve_ivp

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.drivers.bag_replay import BagReplayDriver
from lipschitz_ctl.drivers.base import DriverState, JointDriver
from lipschitz_ctl.drivers.megatorque import VELOCITY_TRIP, SimulatedMegatorque
from lipschitz_ctl.drivers.simulated_model import SimulatedModelDriver
from lipschitz_ctl.errors import BagError, DriverError, ValidationError
from lipschitz_ctl.estimation.joint_velocity_observer import JointVelocityObserver, alpha_beta_gains
from lipschitz_ctl.models.flexible_link import FlexibleLinkModel
from lipschitz_ctl.models.megatorque_sim import ArmSimulator
from lipschitz_ctl.runtime.registry import get_runtime
from msg_utils import bags, conversions, qos, topics

QUANTUM = 2 * math.pi / 156400


@pytest.fixture(scope="module")
def arm_cfg():
    return load_scenario_config("megatorque")


def arm(cfg, trip=VELOCITY_TRIP) -> SimulatedMegatorque:
    return SimulatedMegatorque(ArmSimulator.from_config(cfg), [0, 0, 0, 0], dt=0.002, velocity_trip=trip)


def test_lifecycle_order_is_enforced(arm_cfg):
    d = arm(arm_cfg)
    assert isinstance(d, JointDriver) and d.state is DriverState.UNCONFIGURED
    with pytest.raises(DriverError, match="cannot read a driver in state unconfigured"):
        d.read()
    with pytest.raises(DriverError, match="cannot activate a driver in state unconfigured"):
        d.activate()
    d.configure()
    with pytest.raises(DriverError, match="cannot write a driver in state inactive"):
        d.write([0.0, 0.0])
    d.activate()
    assert d.read().position.shape == (2,)
    with pytest.raises(DriverError, match="cannot reset a driver in state active"):
        d.reset()
    d.deactivate()
    d.cleanup()
    assert d.state is DriverState.UNCONFIGURED


def test_quantized_positions_and_saturation(arm_cfg):
    d = arm(arm_cfg)
    d.configure()
    d.activate()
    applied = d.write([1000.0, -1000.0])
    assert applied.tolist() == [240.0, -40.0]
    r = d.read()
    counts = r.position / QUANTUM
    assert np.allclose(counts, np.round(counts), atol=1e-6)
    assert np.max(np.abs(r.position - np.asarray([r.truth["q[0]"], r.truth["q[1]"]]))) <= QUANTUM / 2 + 1e-15
    assert r.effort.tolist() == [240.0, -40.0]


def test_bad_effort_is_refused_before_anything_changes(arm_cfg):
    d = arm(arm_cfg)
    d.configure()
    d.activate()
    d.write([1.0, 2.0])
    before = d.read().truth
    with pytest.raises(ValidationError, match="NaN/Inf"):
        d.write([float("nan"), 0.0])
    with pytest.raises(ValidationError, match="effort must have 2 entries, got 3"):
        d.write([0.0, 0.0, 0.0])
    assert d.read().truth == before and d.applied.tolist() == [1.0, 2.0]


def test_list_writes_and_flat_truth_equal_the_array_path_bit_for_bit(arm_cfg):
    """The per-tick fast paths (a list effort; ``ArmSimulator.truth_flat``) against the numpy paths:
    two drivers fed the same random efforts (saturating, signed zeros, integers) through 2,000 ticks,
    one as lists and one as arrays, stay identical in applied effort, readings and truth."""
    from lipschitz_ctl.drivers.megatorque import flatten_truth

    rng = np.random.default_rng(5)
    fast, ref = arm(arm_cfg), arm(arm_cfg)
    for d in (fast, ref):
        d.configure()
        d.activate()
    for k in range(2000):
        e = (rng.normal(size=2) * [300.0, 50.0]).tolist()
        if k % 97 == 0:
            e = [-0.0, 0.0]
        if k % 89 == 0:
            e = [int(rng.integers(-500, 500)), int(rng.integers(-60, 60))]
        a = fast.write(list(e))
        b = ref.write(np.asarray(e, dtype=float))
        assert a.tolist() == b.tolist() and [math.copysign(1, v) for v in a] == [math.copysign(1, v) for v in b]
        ra, rb = fast.read(), ref.read()
        assert ra.position.tolist() == rb.position.tolist() and ra.velocity.tolist() == rb.velocity.tolist()
        assert ra.effort.tolist() == rb.effort.tolist()
        assert list(ra.truth.items()) == list(flatten_truth(fast.sim.truth()).items()) == list(rb.truth.items())
    with pytest.raises(ValidationError, match=r"effort holds NaN/Inf: \[1.0, inf\]"):
        fast.write([1, math.inf])
    with pytest.raises(ValidationError, match=r"effort holds NaN/Inf: \[1.0, inf\]"):
        ref.write(np.asarray([1, math.inf]))


def test_velocity_trip_latches_until_explicit_reset(arm_cfg):
    d = arm(arm_cfg)
    d.configure()
    d.activate()
    k = 0
    while d.state is DriverState.ACTIVE:
        d.write([0.0, 40.0])  # full elbow torque spins the elbow past 3 rev/s
        d.read()
        k += 1
        assert k < 5000, "the elbow never exceeded 3 rev/s"
    assert d.state is DriverState.ERROR and "3 rev/s" in d.fault
    speed_at_trip = abs(d.read().velocity[1])
    assert speed_at_trip > 6 * math.pi
    for _ in range(500):  # zero torque while tripped: friction slows the elbow well below the limit
        assert d.write([0.0, 40.0]).tolist() == [0.0, 0.0]
        r = d.read()
    assert abs(r.velocity[1]) < 6 * math.pi and d.state is DriverState.ERROR  # still latched
    d.reset()
    assert d.state is DriverState.INACTIVE
    d.activate()
    assert d.write([0.0, 4.0]).tolist() == [0.0, 4.0] and d.trips == 1


def test_scenario_driver_trip_threshold(arm_cfg):
    setup = get_runtime("megatorque").setup(arm_cfg)
    assert setup.driver().velocity_trip == pytest.approx(6 * math.pi)
    assert setup.driver({"velocity_trip_rev_s": 3.5}).velocity_trip == pytest.approx(7 * math.pi)


def test_the_trip_message_names_the_configured_limit(arm_cfg):
    d = arm(arm_cfg, trip=7 * math.pi)  # 3.5 rev/s (the ROS nodes' setting); it used to say "3 rev/s"
    d.configure()
    d.activate()
    for _ in range(5000):
        d.write([0.0, 40.0])
        d.read()
        if d.state is DriverState.ERROR:
            break
    assert d.state is DriverState.ERROR and "> 21.991 rad/s (3.5 rev/s)" in d.fault, d.fault


def test_flexible_link_driver_matches_an_independent_integration():
    cfg = load_scenario_config("flexible-link")
    model = FlexibleLinkModel.from_config(cfg["model"])
    d = get_runtime("flexible-link").setup(cfg).driver()
    assert isinstance(d, SimulatedModelDriver)
    d.configure()
    d.activate()
    u = 0.3
    for _ in range(500):
        d.write([u])
    r = d.read()
    ref = solve_ivp(lambda t, x: model.rhs(t, x, np.array([u])), (0, 0.5), np.ones(4), rtol=1e-11, atol=1e-12)
    x_ref = ref.y[:, -1]
    assert r.t == pytest.approx(0.5)
    assert np.max(np.abs(np.array(list(r.truth.values())) - x_ref)) < 1e-9
    assert r.position[0] == pytest.approx(x_ref[0], abs=1e-9) and r.velocity[0] == pytest.approx(x_ref[1], abs=1e-9)


def test_bag_replay_driver_plays_the_recorded_states(tmp_path):
    bag = tmp_path / "b"
    spec = {topics.JOINT_STATES: (topics.JOINT_STATE_TYPE, qos.sensor_profile())}
    with bags.BagWriter(bag, spec) as w:
        for k in range(20):
            m = conversions.make_joint_state(("elbow", "base"), [k, -k], [2 * k, -2 * k], [0.5, 1.5], 0.002 * k)
            w.write(topics.JOINT_STATES, k, serialize_message(m))
    d = BagReplayDriver(bag, ("base", "elbow"), dt=0.002)
    d.configure()
    d.activate()
    got = [d.read() for _ in range(d.remaining)]
    assert [r.position.tolist() for r in got] == [[-k, k] for k in range(20)]
    assert got[5].t == pytest.approx(0.01) and got[3].effort.tolist() == [1.5, 0.5]
    with pytest.raises(DriverError, match="exhausted after 20 joint states"):
        d.read()
    wrong = BagReplayDriver(bag, ("motor",), dt=0.002)
    with pytest.raises(BagError, match="records joints"):
        wrong.configure()


def test_alpha_beta_gains_place_a_double_pole():
    dt, w = 0.002, 60.0
    a, b = alpha_beta_gains(w, dt)
    # one predict (Φ = [[1, dt], [0, 1]]) + correct step of the error with a perfect model
    F = np.array([[1 - a, 0.0], [-b / dt, 1.0]]) @ np.array([[1.0, dt], [0.0, 1.0]])
    assert np.allclose(np.linalg.eigvals(F), math.exp(-w * dt), atol=1e-6)


def test_velocity_observer_beats_the_drive_against_ground_truth(arm_cfg):
    """Closed loop of Sec. 5.2.3 for 2 s (offline order); RMS velocity error after 0.1 s vs the true q̇."""
    from lipschitz_ctl.controllers.mechanical import AdaptiveBaseController
    from lipschitz_ctl.estimation.base_link_estimator import BaseLinkEstimator
    from lipschitz_ctl.models.megatorque_reference import ElbowTorqueSchedule

    sim = ArmSimulator.from_config(arm_cfg)
    est = BaseLinkEstimator.from_config(arm_cfg)
    ctl = AdaptiveBaseController.from_config(arm_cfg)
    elbow = ElbowTorqueSchedule.from_config(arm_cfg)
    obs = JointVelocityObserver.from_config(arm_cfg, bandwidth=60.0)
    dt, tau = 0.002, np.zeros(2)
    e_obs, e_drv = [], []
    for k in range(1000):
        t = k * dt
        q, v = sim.measure()
        truth = sim.truth()["qd"]
        xh = obs.step(t, q, tau)
        if t >= 0.1:
            e_obs.append(xh[2:] - truth)
            e_drv.append(v - truth)
        e = est.step(t, dt, q[0], v[0])
        tau = np.clip([ctl.step(t, dt, q[0], v[0], e), elbow(t)], [-240, -40], [240, 40])
        sim.step(tau, dt)
    rms_obs = np.sqrt(np.mean(np.square(e_obs), axis=0))
    rms_drv = np.sqrt(np.mean(np.square(e_drv), axis=0))
    # the drive's error is set by the 0.02 rad/s quantum of (Q(q_k) - Q(q_k-1)) / dt
    assert np.all(rms_drv > 0.2 * QUANTUM / dt)
    assert np.all(rms_obs < rms_drv / 10)
