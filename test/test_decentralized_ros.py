"""Chapter 3's decentralized controller over ROS: one controller node per subsystem (real rclpy, real DDS).

Lockstep reproduces the offline sampled loop (simulate_loop) bit for bit — x, x̂ and u at every
sample — for the ARE and the LMI gains of Example 3.1 and for N = 10 subsystems (five copies of
Example 3.1); every controller node subscribes only its own output; one node and one /diagnostics
status per subsystem; the bag holds every message the run published.
"""

from __future__ import annotations

import numpy as np
import pytest

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.harness.large_scale import DecentralizedLoop, DecentralizedOptions
from lipschitz_ctl.models.large_scale import replicated
from lipschitz_ctl.scenarios.large_scale import decentralized_gains, simulate_loop


def offline(plant, K, L, opts: DecentralizedOptions, steps: int):
    return simulate_loop(plant, K, L, t_final=steps * opts.dt, dt=opts.dt, x0=opts.x0, xhat0=opts.xhat0)


def assert_bit_for_bit(tr, off) -> None:
    assert tr.t.shape == off.t.shape
    assert np.array_equal(tr.t, off.t)
    assert np.array_equal(tr.x, off.x) and np.array_equal(tr.xhat, off.xhat) and np.array_equal(tr.u, off.u)


def own_topics(node) -> set[str]:
    return {s.topic_name for s in node.subscriptions} - {"/clock", "/parameter_events"}


@pytest.mark.parametrize("route", ["are", "lmi"])
def test_lockstep_equals_the_offline_sampled_loop_bit_for_bit(route, tmp_path):
    from msg_utils import bags

    cfg = load_scenario_config(f"large-scale-{route}")
    plant, K, L = decentralized_gains(cfg, route)
    opts = DecentralizedOptions(seconds=0.2, dt=float(cfg["sim"]["dt"]), x0=float(cfg["plant"]["x0"]),
                                xhat0=float(cfg["plant"]["xhat0"]), record=True, bag_dir=tmp_path, bag_name="ls")
    with DecentralizedLoop(plant, K, L, opts) as loop:
        loop.run()
        tr = loop.trace()
        published = loop.published_counts()
        pol = loop.plant.loop.policy
        assert pol.fresh == loop.steps + 1 and loop.plant.loop.lockstep_timeouts == 0 and pol.trips == 0
        names = [c.get_name() for c in loop.controllers]
        subs = [own_topics(c) for c in loop.controllers]
        bag = loop.bag
    off = offline(plant, K, L, opts, loop.steps)
    assert_bit_for_bit(tr, off)
    assert tr.x.shape == (201, 5) and np.all(np.isfinite(tr.x))
    assert names == ["controller_1", "controller_2"]
    assert subs == [{"/subsystem_1/y"}, {"/subsystem_2/y"}]  # each sees its own output only
    counts: dict[str, int] = {}
    for _ in bags.iter_raw(bag, counts=counts):
        pass
    assert {t: counts.get(t, 0) for t in published} == published
    assert published["/subsystem_1/y"] == published["/subsystem_2/u"] == 201


def test_ten_subsystems_run_in_lockstep_one_node_and_one_status_each():
    from diagnostic_msgs.msg import DiagnosticArray

    cfg = load_scenario_config("large-scale-are")
    plant2, K2, L2 = decentralized_gains(cfg, "are")
    plant = replicated(plant2, 5)
    K, L = K2 * 5, L2 * 5
    opts = DecentralizedOptions(seconds=0.1, dt=float(cfg["sim"]["dt"]), x0=5.0, xhat0=0.0, diagnostics_period_s=0.05)
    statuses: set[str] = set()
    with DecentralizedLoop(plant, K, L, opts) as loop:
        import rclpy

        probe = rclpy.create_node("diag_probe", context=loop.context)
        probe.create_subscription(DiagnosticArray, "/diagnostics",
                                  lambda m: statuses.update(s.name for s in m.status), 100)
        loop.executor.add_node(probe)
        loop.nodes["diag_probe"] = probe
        loop.run()
        graph = set(probe.get_node_names())
        loop.spin_until(lambda: len(statuses) >= 11, 30.0, "a status of every node")
        tr = loop.trace()
        subs = [own_topics(c) for c in loop.controllers]
    assert_bit_for_bit(tr, offline(plant, K, L, opts, loop.steps))
    want = {f"controller_{i}" for i in range(1, 11)} | {"large_scale_plant"}
    assert want <= graph
    assert {f"lipschitz_ctl: {n}" for n in want} <= statuses
    assert subs == [{f"/subsystem_{i}/y"} for i in range(1, 11)]
    # five uncoupled copies of Example 3.1 from the same x(0): every copy follows the same trajectory
    np.testing.assert_allclose(tr.x[:, 5:10], tr.x[:, 0:5], rtol=1e-12, atol=1e-12)


def test_cli_run_large_scale_are_lockstep_json(tmp_path, capfd):
    import json
    from pathlib import Path

    from lipschitz_ctl import cli

    rc = cli.main(["run", "large-scale-are", "--mode", "lockstep", "--seconds", "0.05", "--json",
                   "--bag", str(tmp_path / "bags"), "--out", str(tmp_path / "out")])
    assert rc == 0
    m = json.loads(capfd.readouterr().out)
    assert m["equals_offline"] is True and m["max_abs_diff_x_vs_offline"] == 0.0
    assert m["controller_nodes"] == ["controller_1", "controller_2"] and m["samples"] == 51
    assert m["fresh_commands"] == 51 and m["missed_ticks"] == 0 and m["lockstep_timeouts"] == 0
    assert set(m["closed_loop"]) >= {"final_norm_x", "peak_norm_x", "peak_abs_u"}
    assert (Path(m["bag"]) / "metadata.yaml").is_file() and Path(m["bag"]).name.startswith("large-scale-are-lockstep")
    # replay: every controller over its recorded outputs reproduces its recorded inputs exactly
    rc = cli.main(["replay", m["bag"], "--json"])
    assert rc == 0
    r = json.loads(capfd.readouterr().out)
    assert r["scenario"] == "large-scale-are" and r["mode"] == "lockstep" and r["subsystems"] == 2
    assert r["identical"] is True
    assert [(p["replayed"], p["matched"], p["max_abs_diff"]) for p in r["inputs_vs_live"]] == [(51, 51, 0.0)] * 2


def test_a_silent_subsystem_controller_trips_the_plants_watchdog_for_the_whole_sample():
    cfg = load_scenario_config("large-scale-are")
    plant, K, L = decentralized_gains(cfg, "are")
    # a short lockstep timeout makes the outage quick; hold 20 ms = 20 periods, ramp 50 ms (dt = 1 ms)
    opts = DecentralizedOptions(seconds=0.5, dt=float(cfg["sim"]["dt"]), x0=5.0, xhat0=0.0, lockstep_timeout_s=0.01)
    with DecentralizedLoop(plant, K, L, opts) as loop:
        loop.wait_matched()
        loop._transition("activate")
        pl = loop.plant
        loop.spin_until(lambda: pl.loop.ticks >= 50, 30.0, "50 samples")
        loop.executor.remove_node(loop.controllers[1])  # controller_2 stops answering
        gone = pl.loop.ticks
        loop.spin_until(lambda: pl.loop.ticks >= gone + 100, 60.0, "100 samples without controller_2")
        assert pl.loop.policy.watchdog_active and pl.loop.lockstep_timeouts >= 99
        # a loaded machine may let the 10-ms timeout expire once with both controllers there: the outage is
        # judged from the first run of 20 holds after the removal (as in the Megatorque watchdog test)
        kinds = pl.loop.log.kind[gone - 12:gone + 100]
        u = pl.loop.log.commanded[gone - 12:gone + 100]
        n_fresh_1 = loop.controllers[0].published
        assert n_fresh_1 >= gone + 99  # controller_1 kept answering: its inputs alone never complete a sample
        assert pl.drops.counts.get("stale", 0) == 0
    i0 = next(i for i in range(1, len(kinds)) if kinds[i:i + 20] == ["hold"] * 20)
    assert kinds[i0:i0 + 20] == ["hold"] * 20 and kinds[i0 + 20:i0 + 69] == ["ramp"] * 49
    assert np.all(u[i0:i0 + 20] == u[i0 - 1]) and np.all(u[i0 + 70:] == 0.0)  # both inputs held, then zero
