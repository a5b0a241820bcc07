"""The runtime protocol (lipschitz_ctl.runtime): lookup by name, laws, the shared design, the by-name codec."""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.errors import ConfigError
from lipschitz_ctl.runtime.registry import get_runtime, runtime_for_joints, runtime_names
from msg_utils.codec import Layout
from msg_utils.conversions import make_array
from msg_utils.errors import MalformedMessageError


def test_runtimes_are_found_by_name_and_by_joints() -> None:
    assert {"megatorque", "flexible-link"} <= set(runtime_names())
    assert get_runtime("megatorque").joint_names == ("base", "elbow")
    assert runtime_for_joints(("elbow", "base")).name == "megatorque"
    assert runtime_for_joints(("motor",)).name == "flexible-link"
    with pytest.raises(ConfigError, match=r"scenario 'example-9-9' has no ROS runtime; registered: \[.*'megatorque'"):
        get_runtime("example-9-9")
    with pytest.raises(ConfigError, match=r"cannot tell the scenario from joints \['wrist'\]"):
        runtime_for_joints(("wrist",))


def test_laws_inputs_and_estimators_come_from_the_declaration() -> None:
    arm = get_runtime("megatorque")
    assert arm.law_name() == "adaptive" and arm.controller_inputs() == ("joint_states", "estimate")
    assert arm.controller_inputs("ideal") == ("joint_states",)
    assert arm.estimator_method() == "adaptive" and list(arm.estimators) == ["adaptive", "ls", "gradient"]
    with pytest.raises(ConfigError, match=r"controller law must be one of \['adaptive', 'ideal'\], got 'pid'"):
        arm.law_name("pid")
    fl = get_runtime("flexible-link")
    assert fl.controller_inputs() == ("observer",) and not fl.has_estimator
    with pytest.raises(ConfigError, match="scenario 'flexible-link' has no parameter estimator"):
        fl.estimator_method()


def test_the_flexible_link_design_is_computed_once_per_setup_and_only_when_needed() -> None:
    from lipschitz_ctl.scenarios.flexible_link import build_design

    cfg = load_scenario_config("flexible-link")
    setup = get_runtime("flexible-link").setup(cfg)
    setup.driver()
    assert setup.design_computations == 0  # the plant needs no design
    obs, law = setup.observer(), setup.law()
    setup.observer()
    assert setup.design_computations == 1
    # the gains are the Sec. 2.5 design's, L (2.51) in the observer and K (2.58) in the law
    d = build_design(cfg)
    np.testing.assert_array_equal(obs.inner.L, d.observer.L)  # type: ignore[attr-defined]
    np.testing.assert_array_equal(law.controller.K, d.controller.K)  # type: ignore[attr-defined]


def test_layout_reads_by_name_in_any_order() -> None:
    lay = Layout("test state", ("a", "b", "c"))
    msg = make_array(("c", "a", "b"), [3.0, 1.0, 2.0], 0.5)
    values, stamp = lay.decode(msg)
    assert values.tolist() == [1.0, 2.0, 3.0] and stamp == 0.5
    assert lay.field(values, "b") == 2.0 and lay.fields(values, ("c", "a")).tolist() == [3.0, 1.0]
    same, _ = lay.decode(lay.encode([1.0, 2.0, 3.0], 0.5))
    assert same.tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(MalformedMessageError, match=r"test state: labels .* \(missing \['c'\], unknown \['d'\]\)"):
        lay.decode(make_array(("a", "b", "d"), [1.0, 2.0, 3.0], 0.5))
    with pytest.raises(MalformedMessageError, match="test state has no element 'x'"):
        lay.index("x")
    with pytest.raises(MalformedMessageError, match="duplicate labels"):
        Layout("bad", ("a", "a"))


def test_arm_estimate_round_trips_by_name() -> None:
    from lipschitz_ctl.estimation.base_link_estimator import BaseLinkEstimator
    from lipschitz_ctl.pipelines.megatorque import ARM_ESTIMATE, pack_arm_estimate, unpack_arm_estimate

    est = BaseLinkEstimator.from_config(load_scenario_config("megatorque"))
    for k in range(60):  # past a window reset (T = 0.1 s)
        e = est.step(0.002 * k, 0.002, 0.01 * np.sin(k / 7), 0.3 * np.cos(k / 5))
    v = pack_arm_estimate(e)
    assert ARM_ESTIMATE.field(v, "t0") == e.t0 and ARM_ESTIMATE.field(v, "I_hat") == e.I_hat
    assert ARM_ESTIMATE.fields(v, ("I0", "I1", "d0", "d1", "fv", "fc")).tolist() == e.theta_hat.tolist()
    # through the wire with the labels shuffled: the law sees the same estimate
    order = list(reversed(ARM_ESTIMATE.labels))
    msg = make_array(order, [ARM_ESTIMATE.field(v, k) for k in order], 0.118)
    back, _ = ARM_ESTIMATE.decode(msg)
    u = unpack_arm_estimate(e.t, back)
    assert u.t0 == e.t0 and u.reset == e.reset
    for a, b in ((u.theta_hat, e.theta_hat), (u.theta_star, e.theta_star), (u.phi_star, e.phi_star)):
        assert a.tolist() == b.tolist()
