"""Issue 11: the plant is a managed (lifecycle) node, driven from another process by the standard services.

The colcon ``plant`` executable runs with ``wait_for_manager:=true``; this process is its lifecycle
manager (``/plant/change_state``, ``/plant/get_state``, lifecycle_msgs) and its controller (it echoes
every sample's stamp with a constant effort). Asserted: the state after every transition, that no
sample is published and no torque applied while the node is not active (the drive reports
``inactive`` and a zero applied effort on /diagnostics, the commands sent meanwhile are dropped
as ``not_running``), that activation starts a run and a second activation a new one (a new epoch),
and a clean exit after shutdown. Lockstep: the counts are exact whatever the load.
"""

from __future__ import annotations

import signal
import time
from typing import Any

from lipschitz_ctl.harness.processes import Probe

from .test_safety import latest, wait_diag

EFFORT = [50.0, 5.0]
# lifecycle_msgs/msg/State ids
UNCONFIGURED, INACTIVE, ACTIVE, FINALIZED = 1, 2, 3, 4


class Manager:
    """The lifecycle client side of the probe: change_state / get_state with bounded waits."""

    def __init__(self, probe: Probe, node: str = "plant") -> None:
        from lifecycle_msgs.srv import ChangeState, GetState

        self.probe = probe
        self.change = probe.node.create_client(ChangeState, f"/{node}/change_state")
        self.get = probe.node.create_client(GetState, f"/{node}/get_state")
        probe.spin_until(lambda: self.change.service_is_ready() and self.get.service_is_ready(), 60,
                         "the plant's lifecycle services")

    def _call(self, client: Any, request: Any) -> Any:
        fut = client.call_async(request)
        self.probe.spin_until(fut.done, 30, f"{client.srv_name} to answer")
        return fut.result()

    def state(self) -> tuple[int, str]:
        from lifecycle_msgs.srv import GetState

        res = self._call(self.get, GetState.Request())
        return int(res.current_state.id), str(res.current_state.label)

    def transition(self, label: str) -> bool:
        from lifecycle_msgs.srv import ChangeState

        req = ChangeState.Request()
        req.transition.label = label
        return bool(self._call(self.change, req).success)


def test_plant_lifecycle_through_the_standard_services_from_another_process(launch):
    from std_msgs.msg import Float64MultiArray

    from msg_utils.conversions import make_array
    from msg_utils.qos import topic_qos

    g = launch("lockstep")
    plant = g.start("plant", wait_for_manager=True, autostart=False, diagnostics_period_s=0.1,
                    lockstep_timeout_s=0.5)
    probe = g.probe()
    states = probe.subscribe("/joint_states", mode="lockstep")
    origins = probe.subscribe("/plant/origin", mode="lockstep")
    diags = probe.subscribe("/diagnostics", mode="lockstep")
    cmd = probe.node.create_publisher(Float64MultiArray, "/joint_commands", topic_qos("/joint_commands", "lockstep"))
    answered: set[float] = set()

    def echo() -> None:
        """Answer every sample received since the last call (the controller's job) with EFFORT."""
        for _, m in states:
            s = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            if s not in answered:
                answered.add(s)
                cmd.publish(make_array(["base", "elbow"], EFFORT, s))

    def spin_echoing(pred: Any, timeout: float, what: str) -> None:
        def ok() -> bool:
            echo()
            return bool(pred())
        probe.spin_until(ok, timeout, what)

    mgr = Manager(probe)
    assert mgr.state() == (UNCONFIGURED, "unconfigured")
    assert mgr.transition("configure")
    assert mgr.state() == (INACTIVE, "inactive")
    probe.spin_until(lambda: cmd.get_subscription_count() >= 1, 30, "the plant's command subscription")
    for k in range(20):  # commands while inactive: dropped, nothing applied
        cmd.publish(make_array(["base", "elbow"], [200.0, 30.0], 0.002 * k))
    wait_diag(probe, diags, "plant", lambda st: float(st[2].get("dropped.not_running", 0)) >= 20, 30,
              "the 20 commands dropped while inactive")
    st = latest(diags, "plant")
    assert st is not None and st[2]["lifecycle_state"] == "inactive" and st[2]["drive_state"] == "inactive"
    assert float(st[2]["applied_effort_max"]) == 0.0 and not states

    assert mgr.transition("activate")
    assert mgr.state() == (ACTIVE, "active")
    spin_echoing(lambda: len(states) >= 100, 60, "100 samples of the first run")
    efforts = [list(m.effort) for _, m in states]
    assert efforts[0] == [0.0, 0.0] and EFFORT in efforts  # the echoed commands are applied

    assert mgr.transition("deactivate")
    assert mgr.state() == (INACTIVE, "inactive")
    since = time.monotonic()
    wait_diag(probe, diags, "plant", lambda st: st[2]["lifecycle_state"] == "inactive", 30, "inactive reported",
              since=since)
    n_run1 = int(float(latest(diags, "plant", since)[2]["ticks"]))  # what the first run published, every one received
    probe.spin_until(lambda: len(states) >= n_run1, 30, f"the first run's {n_run1} samples")
    for k in range(20):
        cmd.publish(make_array(["base", "elbow"], [200.0, 30.0], 10.0 + 0.002 * k))
    before = float(latest(diags, "plant")[2].get("dropped.not_running", 0))
    wait_diag(probe, diags, "plant", lambda st: float(st[2].get("dropped.not_running", 0)) >= before + 20, 30,
              "the commands dropped while deactivated")
    st = latest(diags, "plant")
    assert st[2]["drive_state"] == "inactive" and float(st[2]["applied_effort_max"]) == 0.0
    assert len(states) == n_run1  # no sample while inactive

    assert mgr.transition("activate")  # a second activation: a new run (new epoch, k = 0)
    spin_echoing(lambda: len(states) >= n_run1 + 50, 60, "50 samples of the second run")
    first_of_run2 = states[n_run1][1].header.stamp
    assert (first_of_run2.sec, first_of_run2.nanosec) == (0, 0)
    assert len(origins) == 2 and origins[0][1].frame_id != origins[1][1].frame_id

    assert mgr.transition("deactivate") and mgr.transition("cleanup")
    assert mgr.state() == (UNCONFIGURED, "unconfigured")
    assert mgr.transition("shutdown")
    assert mgr.state() == (FINALIZED, "finalized")
    plant.send(signal.SIGINT)
    assert plant.wait(20) == 0 and "Traceback" not in plant.output(), plant.tail()
