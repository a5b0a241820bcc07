"""Issue 10, item 10: every node executable exits 0, without a traceback, on SIGINT and SIGTERM.

At the moments that matter: while the plant waits for its subscribers at start-up, mid-run in
real time and in lockstep (the plant publishing at 500 Hz, the others in their callbacks),
and after the plant's run has finished. The recorder's bag is closed cleanly by either signal.
(Repeated many times in ``benchmarks/node_shutdown.py``; here one run of each.)
"""

from __future__ import annotations

import signal

import pytest

from lipschitz_ctl.harness.processes import NODES, NodeProcess, stop_and_collect

INT, TERM = signal.SIGINT, signal.SIGTERM
#: Which signal each node gets mid-run; the two modes swap them, so every node sees both.
MID_RUN_SIGNALS = {
    "realtime": {"plant": INT, "observer": TERM, "estimator": INT, "controller": TERM, "recorder": INT},
    "lockstep": {"plant": TERM, "observer": INT, "estimator": TERM, "controller": INT, "recorder": TERM},
}


def assert_clean_exits(procs: dict[str, NodeProcess], rcs: dict[str, int]) -> None:
    for name, rc in rcs.items():
        out = procs[name].output()
        assert rc == 0 and "Traceback" not in out and "RCLError" not in out, procs[name].tail()


def start_all(g, **plant_params) -> dict[str, NodeProcess]:
    procs = {n: g.start(n) for n in ("observer", "estimator", "controller")}
    procs["recorder"] = g.start("recorder", bag_dir=str(g.workdir), bag_name="bag")
    procs["plant"] = g.start("plant", **plant_params)
    return procs


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_every_node_exits_0_on_sigint_or_sigterm_mid_run(launch, mode):
    g = launch(mode)
    procs = start_all(g, start_subscribers=4, start_delay_s=0.5)
    probe = g.probe()
    states = probe.subscribe("/joint_states", mode=mode)
    cmds = probe.subscribe("/joint_commands", mode=mode)
    probe.spin_until(lambda: len(states) >= 250 and len(cmds) >= 250, 60, "the loop running")
    sigs = MID_RUN_SIGNALS[mode]
    for name, p in procs.items():  # all at once: every node is mid-callback-stream when its signal lands
        p.send(sigs[name])
    rcs = {name: p.wait(20) for name, p in procs.items()}
    assert_clean_exits(procs, rcs)
    assert (g.workdir / "bag" / "metadata.yaml").is_file()  # the recorder closed its bag
    assert "bag closed" in procs["recorder"].output()


@pytest.mark.parametrize("sig", [INT, TERM], ids=["SIGINT", "SIGTERM"])
def test_every_node_exits_0_on_a_signal_while_waiting_at_start_up(launch, sig):
    g = launch("realtime")
    # the plant waits for 99 subscribers that never come; the others wait for its first sample
    procs = start_all(g, start_subscribers=99, startup_timeout_s=600.0)
    probe = g.probe()
    states = probe.subscribe("/joint_states")
    probe.wait_for_nodes(NODES, 60)
    probe.spin_for(0.3)
    rcs = stop_and_collect(list(procs.values()), sig)
    assert_clean_exits(procs, rcs)
    assert states == []  # it really was still waiting


def test_plant_exits_0_after_its_run_finished(launch):
    g = launch("lockstep")
    probe = g.probe()
    states = probe.subscribe("/joint_states", mode="lockstep")
    procs = {n: g.start(n) for n in ("observer", "estimator", "controller")}
    # 4 subscribers: the three nodes and the probe, so that the probe sees the whole 0.2 s run
    procs["plant"] = g.start("plant", duration_s=0.2, start_subscribers=4, start_delay_s=1.5)
    probe.spin_until(lambda: len(states) >= 100, 60, "the 0.2 s run")
    probe.spin_for(0.5)
    assert len(states) == 100 and procs["plant"].alive  # finished, idle, still up
    rcs = stop_and_collect([procs["plant"]], TERM)
    rcs |= stop_and_collect([procs[n] for n in ("observer", "estimator", "controller")], INT)
    assert_clean_exits(procs, rcs)


def test_a_node_that_does_not_exit_reports_its_stacks(launch):
    """A stop that times out says where the node is: the launcher asks for every thread's Python stack
    (``STACK_DUMP_SIGNAL``) and the timeout's message carries it (a node is held here by ignoring its
    stop signal: SIGCONT is not one, so the node keeps spinning)."""
    from lipschitz_ctl.harness.processes import LaunchTimeout

    g = launch("realtime")
    proc = g.start("observer")
    g.probe().wait_for_nodes(["observer"], 60)
    proc.send(signal.SIGCONT)  # no stop: the wait below runs out
    with pytest.raises(LaunchTimeout, match=r"still running after 0\.5 s") as err:
        proc.wait(0.5)
    text = str(err.value)
    assert "Current thread" in text and "entry.py" in text and "_run" in text, text
    assert stop_and_collect([proc], INT) == {"observer": 0}  # the dump did not disturb it
