"""The recorder in its own process (``LoopOptions(recorder="process")``, ``lipschitz-ctl run --recorder process``).

A 1-s lockstep Megatorque run recorded by the colcon ``recorder`` executable beside the in-process
loop must give the bag the in-process recorder gives: every per-tick message, in order, with the
same CDR bytes (lockstep is deterministic and the nodes' CDR has zeroed padding), the recorder's
exit status 0, and the replay of that bag equal to the live estimates.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from bag_checks import assert_same_tick_messages

from lipschitz_ctl.config import load_scenario_config
from lipschitz_ctl.harness import HarnessError, Loop, LoopOptions
from lipschitz_ctl.harness.processes import EXE_DIR
from msg_utils import bags

pytestmark = pytest.mark.skipif(not (EXE_DIR / "recorder").exists(), reason="colcon install missing: make setup")


def _run(tmp: Path, name: str, recorder: str) -> tuple[Path, dict[str, int], dict[str, int]]:
    cfg = load_scenario_config("megatorque", overrides=["sim.t_final=1.0"])
    opts = LoopOptions(mode="lockstep", seconds=1.0, bag_dir=tmp, bag_name=name, recorder=recorder)
    with Loop("megatorque", cfg, opts) as loop:
        loop.run()
        published = loop.published_counts()
        loop.nodes["recorder"].close()
        counts = loop.nodes["recorder"].counts
        assert loop.bag is not None
        return loop.bag, published, counts


def test_process_recorder_bag_equals_the_in_process_bag(tmp_path):
    from lipschitz_ctl.replay import replay_offline

    bag_p, pub_p, counts_p = _run(tmp_path, "proc", "process")
    bag_i, _pub_i, _ = _run(tmp_path, "inproc", "inprocess")
    # per-tick topics exactly; /diagnostics (1-s wall-clock timers) from about when the process matched
    assert all(counts_p[t] == n for t, n in pub_p.items() if t != "/diagnostics"), (counts_p, pub_p)
    assert counts_p["/diagnostics"] >= pub_p["/diagnostics"]
    assert pub_p["/joint_states"] == 500
    assert_same_tick_messages(bag_p, bag_i, pub_p)
    # the origin carries a random epoch id: count only
    assert bags.topic_counts(bags.read_raw(bag_p, ["/plant/origin"]).messages) == {"/plant/origin": 1}
    r = replay_offline(bag_p)
    assert r["estimate_vs_live"]["identical"] and r["observer_vs_live"]["identical"]


def test_unknown_recorder_choice_is_refused():
    cfg = load_scenario_config("megatorque")
    with pytest.raises(HarnessError, match=r"recorder must be one of \['inprocess', 'dds', 'process'\], got 'thread'"):
        Loop("megatorque", cfg, LoopOptions(recorder="thread"))
